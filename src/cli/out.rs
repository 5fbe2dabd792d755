//! Fallible printing for the binary. `outln!` writes one line to stdout and returns a
//! [`FneError::Write`] naming `<stdout>` instead of panicking as `println!` does; `main`
//! ends quietly (exit 0) when the reader closed the pipe and reports any other write error
//! (e.g. a full disk) with exit 2. `note!` writes to stderr on a best-effort basis: a
//! failure to write a note or an error message cannot be reported anywhere, so it is
//! ignored rather than turned into a panic.

use fne::error::FneError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The path that [`FneError::Write`] names for the standard output.
pub(crate) const STDOUT: &str = "<stdout>";

/// Write `args` to stdout and flush, so that a closed or full stdout is seen here.
pub(crate) fn stdout(args: std::fmt::Arguments) -> fne::Result<()> {
    let mut o = std::io::stdout().lock();
    o.write_fmt(args)
        .and_then(|()| o.flush())
        .map_err(|source| FneError::Write {
            path: PathBuf::from(STDOUT),
            source,
        })
}

/// Write raw bytes to stdout and flush (e.g. a file written to `--out -`).
pub(crate) fn stdout_bytes(bytes: &[u8]) -> fne::Result<()> {
    let mut o = std::io::stdout().lock();
    o.write_all(bytes)
        .and_then(|()| o.flush())
        .map_err(|source| FneError::Write {
            path: PathBuf::from(STDOUT),
            source,
        })
}

/// Best-effort write to stderr (notes, progress, error messages).
pub(crate) fn stderr(args: std::fmt::Arguments) {
    let mut e = std::io::stderr().lock();
    let _ = e.write_fmt(args).and_then(|()| e.flush());
}

/// True if `e` says that stdout's reader went away (`fne info … | head -1`): the output is
/// no longer wanted, which is not a failure.
pub(crate) fn is_closed_stdout(e: &FneError) -> bool {
    matches!(e, FneError::Write { path, source }
        if path == Path::new(STDOUT) && source.kind() == std::io::ErrorKind::BrokenPipe)
}

/// `println!` that returns the write error (`?` in a function returning `fne::Result`).
macro_rules! outln {
    () => {
        $crate::cli::out::stdout(format_args!("\n"))?
    };
    ($($a:tt)*) => {
        $crate::cli::out::stdout(format_args!("{}\n", format_args!($($a)*)))?
    };
}

/// `print!` that returns the write error.
macro_rules! out {
    ($($a:tt)*) => {
        $crate::cli::out::stdout(format_args!($($a)*))?
    };
}

/// `eprintln!` that never panics (best effort).
macro_rules! note {
    ($($a:tt)*) => {
        $crate::cli::out::stderr(format_args!("{}\n", format_args!($($a)*)))
    };
}

pub(crate) use {note, out, outln};
