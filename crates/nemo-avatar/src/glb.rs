//! Writing binary glTF (GLB) containers: the viewer generates its default avatar this way, and
//! the tests generate rigs.

/// A GLB file: header, the JSON chunk (padded with spaces) and, when `bin` is not empty, the
/// binary chunk (padded with zeros), each to a multiple of 4 bytes as the container requires.
pub fn write_glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let mut chunks = Vec::new();
    let mut chunk = |kind: &[u8; 4], data: &[u8], pad: u8| {
        let padded = data.len().next_multiple_of(4);
        chunks.extend_from_slice(&(padded as u32).to_le_bytes());
        chunks.extend_from_slice(kind);
        chunks.extend_from_slice(data);
        chunks.resize(chunks.len() + padded - data.len(), pad);
    };
    chunk(b"JSON", json, b' ');
    if !bin.is_empty() {
        chunk(b"BIN\0", bin, 0);
    }
    let mut out = Vec::with_capacity(12 + chunks.len());
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + chunks.len()) as u32).to_le_bytes());
    out.extend_from_slice(&chunks);
    out
}

#[cfg(test)]
mod tests {
    use super::write_glb;

    #[test]
    fn chunks_are_padded_and_the_header_counts_them() {
        let glb = write_glb(b"{}", &[1, 2, 3, 4, 5]);
        assert_eq!(glb.len(), 12 + 8 + 4 + 8 + 8);
        assert_eq!(&glb[8..12], &(glb.len() as u32).to_le_bytes());
        assert_eq!(&glb[20..24], b"{}  ");
        assert_eq!(&glb[32..40], &[1, 2, 3, 4, 5, 0, 0, 0]);
        let json_only = write_glb(b"{}", &[]);
        assert_eq!(json_only.len(), 12 + 8 + 4);
        assert_eq!(&json_only[8..12], &24u32.to_le_bytes());
    }
}
