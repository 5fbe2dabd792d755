//! Files: atomic writes (temporary file, fsync, rename), the content hash of inputs, and the
//! output directories of runs and studies ([`outdir`]: what a directory holds, and its lock).
//! Every file fne writes goes through [`write_atomic`] or [`write_atomic_with`], so a crash
//! never leaves a half-written result.
//!
//! What [`write_atomic_with`] does with what is already at the path:
//!
//! | at the path | what happens |
//! |---|---|
//! | nothing, or a regular file | a temporary file `NAME.PID-N.tmp` beside it (unique: process id and a counter, created exclusively), fsync, rename over it |
//! | a symbolic link to a regular file (or a chain of links) | the link is kept and its final target is replaced atomically (the temporary file is made in the target's directory) |
//! | a symbolic link that points nowhere | refused ([`FneError::Output`]) |
//! | a FIFO or a character device (`/dev/stdout`, `/dev/null`, a named pipe) | written through: opened for writing without creating or truncating, streamed, flushed (not atomic: a reader sees the bytes as they come); the node itself is never replaced |
//! | a directory, a block device, a socket | refused ([`FneError::Output`]) |
#![warn(missing_docs)]

pub mod bits;
pub mod outdir;

use crate::error::{FneError, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Write `bytes` to `path` atomically (temporary file, fsync, rename); see the table in the
/// module documentation for paths that are not regular files.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Where a write to a path goes.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Target {
    /// A regular file (or none yet): replace it atomically.
    Replace(PathBuf),
    /// A FIFO or character device: write through it.
    Stream(PathBuf),
}

/// Decide where a write to `path` goes (see the module documentation).
fn target_of(path: &Path) -> Result<Target> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(Target::Replace(path.to_path_buf()))
        }
        Err(source) => {
            return Err(FneError::Write {
                path: path.to_path_buf(),
                source,
            })
        }
    };
    if meta.file_type().is_symlink() {
        let real = std::fs::canonicalize(path).map_err(|e| {
            FneError::output(
                path,
                format!("is a symbolic link that cannot be followed ({e}); fne writes through links to existing files only: remove the link or point it at a file"),
            )
        })?;
        let m = std::fs::metadata(&real).map_err(|source| FneError::Write {
            path: real.clone(),
            source,
        })?;
        return classify(&real, &m, Some(path));
    }
    classify(path, &meta, None)
}

fn classify(path: &Path, meta: &std::fs::Metadata, link: Option<&Path>) -> Result<Target> {
    let ft = meta.file_type();
    let via = link.map_or(String::new(), |l| {
        format!(" (the target of the link {})", l.display())
    });
    if ft.is_file() {
        return Ok(Target::Replace(path.to_path_buf()));
    }
    if ft.is_dir() {
        return Err(FneError::output(
            path,
            format!("is a directory{via}, not a file: give a file name"),
        ));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() || ft.is_char_device() {
            return Ok(Target::Stream(path.to_path_buf()));
        }
        if ft.is_block_device() {
            return Err(FneError::output(
                path,
                format!("is a block device{via}: fne does not write to devices; give a file name"),
            ));
        }
        if ft.is_socket() {
            return Err(FneError::output(
                path,
                format!("is a socket{via}: give a file name"),
            ));
        }
    }
    Err(FneError::output(
        path,
        format!("is not a regular file{via}: give a file name"),
    ))
}

/// Counter of the temporary names of this process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Create a temporary file beside `path`, `NAME.PID-N.tmp`, exclusively (never shared with
/// another writer, in this process or another).
fn create_temp(path: &Path) -> std::io::Result<(PathBuf, std::fs::File)> {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let pid = std::process::id();
    loop {
        let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = path.with_file_name(format!("{name}.{pid}-{n}.tmp"));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => return Ok((tmp, f)),
            // a leftover of an earlier process with the same id: take the next number
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < u64::MAX => continue,
            Err(e) => return Err(e),
        }
    }
}

/// Whether `name` is one of fne's temporary file names (`NAME.PID-N.tmp`, or the
/// `NAME.tmp` of earlier versions).
pub fn is_temp_name(name: &str) -> bool {
    name.ends_with(".tmp")
}

/// Write `path` with `fill`, which streams the content into a buffered writer: atomically
/// for a regular file (a unique temporary file beside it, fsync, rename; the temporary file
/// is removed on failure), through the node for a FIFO or character device, refused for
/// what cannot be replaced safely (module documentation).
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let werr = |source| FneError::Write {
        path: path.to_path_buf(),
        source,
    };
    let target = match target_of(path)? {
        Target::Stream(p) => {
            let result = (|| {
                let f = std::fs::OpenOptions::new().write(true).open(&p)?;
                let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
                fill(&mut w)?;
                w.flush()
            })();
            return result.map_err(werr);
        }
        Target::Replace(p) => p,
    };
    let (tmp, f) = create_temp(&target).map_err(werr)?;
    let result = (|| {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        fill(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(werr(e));
    }
    std::fs::rename(&tmp, &target).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        werr(e)
    })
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
