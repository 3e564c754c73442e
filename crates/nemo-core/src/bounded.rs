//! Reading outside files in bounded memory: every reader of `nemo-core` refuses a file larger
//! than its format could sensibly be, before reading it, so no input can make nemo allocate
//! without bound. The limits themselves live with each reader (`MAX_LOG_BYTES`,
//! `MAX_BVH_BYTES`, `MAX_CHECKPOINT_BYTES`).

use std::io::Read;
use std::path::Path;

/// The whole file, or why not: unreadable, or more than `max_bytes` long. The length is
/// checked twice — in the directory entry first (a clear error before any allocation), then
/// while reading (a file that grows, or a device such as `/dev/zero` whose length reads 0).
pub(crate) fn read_bounded(path: &Path, max_bytes: u64) -> Result<Vec<u8>, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read file: {e}"))?;
    let too_big = |n: u64| format!("the file is {n} bytes, more than the {max_bytes} this reader accepts");
    let declared = file.metadata().map_err(|e| format!("cannot read file: {e}"))?.len();
    if declared > max_bytes {
        return Err(too_big(declared));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(declared).unwrap_or(0));
    file.take(max_bytes + 1).read_to_end(&mut bytes).map_err(|e| format!("cannot read file: {e}"))?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Why a bounded text file could not be read: the line the problem is on (0: the whole file)
/// and what it is.
pub(crate) struct TextError {
    pub(crate) line: usize,
    pub(crate) message: String,
}

/// [`read_bounded`], then UTF-8: an invalid byte is reported on its line, with its offset.
pub(crate) fn read_bounded_text(path: &Path, max_bytes: u64) -> Result<String, TextError> {
    let bytes = read_bounded(path, max_bytes).map_err(|message| TextError { line: 0, message })?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|b| **b == b'\n').count() + 1;
        TextError { line, message: format!("not UTF-8 text (invalid byte at offset {at})") }
    })
}
