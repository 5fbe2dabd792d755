//! Files: atomic writes (temporary file, fsync, rename) and the content hash of inputs.
//! Every file fne writes goes through [`write_atomic`] or [`write_atomic_with`], so a crash
//! never leaves a half-written result.
#![warn(missing_docs)]

pub mod bits;

use crate::error::{FneError, Result};
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically (temporary file, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Write `path` atomically with `fill`, which streams the content into a buffered writer
/// (temporary file `NAME.tmp`, fsync, rename; the temporary file is removed on failure).
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let tmp = path.with_extension(match path.extension() {
        Some(e) => format!("{}.tmp", e.to_string_lossy()),
        None => "tmp".into(),
    });
    let werr = |source| FneError::Write {
        path: path.to_path_buf(),
        source,
    };
    let result = (|| {
        let f = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        fill(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(werr(e));
    }
    std::fs::rename(&tmp, path).map_err(werr)
}

/// FNV-1a 64-bit hash, hex: identifies the input a checkpoint belongs to.
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}
