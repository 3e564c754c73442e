//! Writing binary glTF (GLB) containers: the viewer generates its default avatar this way, and
//! the tests generate rigs.

/// A GLB file: header, the JSON chunk (padded with spaces) and the binary chunk (padded with
/// zeros), each to a multiple of 4 bytes as the container requires.
pub fn write_glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |v: &mut Vec<u8>, byte: u8| {
        while v.len() % 4 != 0 {
            v.push(byte);
        }
    };
    let mut json_chunk = json.to_vec();
    pad(&mut json_chunk, b' ');
    let mut bin_chunk = bin.to_vec();
    pad(&mut bin_chunk, 0);
    let total = 12 + 8 + json_chunk.len() + 8 + bin_chunk.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_chunk.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_chunk);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin_chunk.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin_chunk);
    } else {
        // No binary chunk at all: the header's length must then not count one.
        let len = out.len() as u32;
        out[8..12].copy_from_slice(&len.to_le_bytes());
    }
    out
}
