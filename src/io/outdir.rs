//! Output directories and files: the one place that decides whether fne may write there.
//!
//! Every command that writes a directory (`fne sample`, `merge`, `scan`, `threshold`,
//! `random`) opens it with [`OutputDir::create`] (a new run or result: the directory is
//! missing, empty, or holds no file fne writes) or [`OutputDir::resume`] (a run to continue),
//! and holds the returned guard for as long as it writes. The guard holds an exclusive lock
//! ([`std::fs::File::try_lock`]) on [`LOCK_FILE`] in the directory, which names the holder
//! (process id, host, start time); a second fne on the same directory is refused at once with
//! that name. The lock file is removed when the guard is dropped (a killed process leaves it
//! unlocked behind; the next claim takes it over), and so is a directory the guard created
//! if nothing was written into it.
//!
//! Commands that write one file (`export`, `generate`, `plot`) check the path with
//! [`check_output_file`]: not a directory, not a file of a run or result directory, not one
//! of the command's inputs. What [`crate::io::write_atomic`] does with symbolic links, FIFOs
//! and devices is in the table of [`crate::io`].
use crate::error::{FneError, Result};
use std::path::{Path, PathBuf};

/// Name of the lock file in an output directory (while a process writes it).
pub const LOCK_FILE: &str = ".fne.lock";

/// What kind of output a directory holds or is opened for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// A sampling run (`fne sample`, or shards combined by `fne merge`).
    Run,
    /// A biaxial scan (`fne scan`).
    Scan,
    /// Failure thresholds (`fne threshold --out`).
    Threshold,
    /// A random-matrix study (`fne random`).
    Random,
    /// A stitched tail of P(f) (`fne tail`).
    Tail,
    /// A yield surface or an ensemble of them (`fne yield --out`).
    Yield,
}

impl OutputKind {
    /// Every kind, in the order [`inspect`] names them.
    pub const ALL: [OutputKind; 6] = [
        OutputKind::Run,
        OutputKind::Scan,
        OutputKind::Threshold,
        OutputKind::Random,
        OutputKind::Tail,
        OutputKind::Yield,
    ];

    /// The files this kind of output writes (docs/formats.md).
    pub fn files(self) -> &'static [&'static str] {
        match self {
            OutputKind::Run => &[
                "checkpoint.bin",
                "checkpoint.json",
                "histograms.csv",
                "summary.json",
                "last-sample.csv",
                "timing.json",
                "trace.npy",
                "trace.json",
            ],
            OutputKind::Scan => &["scan.csv", "omega.csv", "windows.csv", "scan.json"],
            OutputKind::Threshold => &["extremal-max.csv", "extremal-min.csv", "threshold.json"],
            OutputKind::Random => &[
                "histograms.csv",
                "realizations.csv",
                "comparison.json",
                "timing.json",
            ],
            OutputKind::Tail => &["tail.csv", "summary.json", "timing.json"],
            OutputKind::Yield => &[
                "yield.csv",
                "polygon.csv",
                "summary.json",
                "extremal-weakest.csv",
                "extremal-strongest.csv",
                "ensemble.csv",
                "yield-mean.csv",
            ],
        }
    }

    /// Files that only this kind writes (they identify it).
    fn markers(self) -> &'static [&'static str] {
        match self {
            OutputKind::Run => &[
                "checkpoint.bin",
                "checkpoint.json",
                "summary.json",
                "last-sample.csv",
            ],
            OutputKind::Scan => &["scan.csv", "omega.csv", "windows.csv", "scan.json"],
            OutputKind::Threshold => &["extremal-max.csv", "extremal-min.csv", "threshold.json"],
            OutputKind::Random => &["realizations.csv", "comparison.json"],
            OutputKind::Tail => &["tail.csv"],
            OutputKind::Yield => &[
                "yield.csv",
                "polygon.csv",
                "extremal-weakest.csv",
                "extremal-strongest.csv",
                "ensemble.csv",
                "yield-mean.csv",
            ],
        }
    }

    /// In words, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            OutputKind::Run => "a run",
            OutputKind::Scan => "a scan",
            OutputKind::Threshold => "a threshold result",
            OutputKind::Random => "a random-matrix study",
            OutputKind::Tail => "a stitched tail (fne tail)",
            OutputKind::Yield => "a yield surface (fne yield)",
        }
    }
}

/// Whether `name` is a file that some fne command writes into an output directory.
pub fn is_output_name(name: &str) -> bool {
    OutputKind::ALL.iter().any(|k| k.files().contains(&name))
}

/// What an output directory holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Contents {
    /// The path does not exist.
    Missing,
    /// A directory without any file fne writes (other files, the lock file and temporary
    /// files are allowed).
    Empty,
    /// A directory with files fne writes: the kind they identify (None when only files that
    /// several kinds write are there), and the files, sorted.
    Holds {
        /// The kind the files identify.
        kind: Option<OutputKind>,
        /// The fne files present.
        files: Vec<String>,
    },
}

/// What `dir` holds (see [`Contents`]); a path that is not a directory is an
/// [`FneError::Output`].
pub fn inspect(dir: &Path) -> Result<Contents> {
    let meta = match std::fs::metadata(dir) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return match std::fs::symlink_metadata(dir) {
                Ok(m) if m.file_type().is_symlink() => Err(FneError::output(
                    dir,
                    "is a symbolic link that points nowhere: give a directory",
                )),
                // created by another process since the first look (two runs started
                // together): look again
                Ok(_) => inspect(dir),
                Err(_) => Ok(Contents::Missing),
            };
        }
        Err(source) => {
            return Err(FneError::Write {
                path: dir.to_path_buf(),
                source,
            })
        }
    };
    if !meta.is_dir() {
        return Err(FneError::output(
            dir,
            "is a file, not a directory: give the name of a new or empty directory",
        ));
    }
    let read = std::fs::read_dir(dir).map_err(|source| FneError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files: Vec<String> = read
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| is_output_name(n))
        .collect();
    if files.is_empty() {
        return Ok(Contents::Empty);
    }
    files.sort();
    let kind = OutputKind::ALL
        .into_iter()
        .find(|k| k.markers().iter().any(|m| files.iter().any(|f| f == m)));
    Ok(Contents::Holds { kind, files })
}

/// The refusal for a directory that holds `files` of `kind`.
fn holds_error(
    dir: &Path,
    new: OutputKind,
    kind: Option<OutputKind>,
    files: &[String],
) -> FneError {
    let what = kind.map_or("output files of fne", OutputKind::describe);
    let resume = if kind == Some(OutputKind::Run) {
        format!(
            "; to continue or extend that run use `fne sample --resume {}`",
            dir.display()
        )
    } else {
        String::new()
    };
    FneError::output(
        dir,
        format!(
            "already holds {what} ({}); fne never writes {} over a run or result: choose another --out, or delete the directory first{resume}",
            files.join(", "),
            new.describe()
        ),
    )
}

/// An output directory opened for writing, locked for the guard's lifetime.
#[derive(Debug)]
pub struct OutputDir {
    path: PathBuf,
    lock_path: PathBuf,
    lock: Option<std::fs::File>,
    created: bool,
}

impl OutputDir {
    /// Open `dir` for a new output of `kind`: create it if missing; it must not hold any file
    /// that fne writes (of any kind: stale files of an old run never sit beside new results),
    /// and no other fne may be writing it. Refusals are [`FneError::Output`] naming the
    /// directory, what is there and what to do.
    pub fn create(dir: &Path, kind: OutputKind) -> Result<OutputDir> {
        let created = match inspect(dir)? {
            Contents::Missing => {
                std::fs::create_dir_all(dir).map_err(|source| FneError::Write {
                    path: dir.to_path_buf(),
                    source,
                })?;
                true
            }
            Contents::Empty => false,
            Contents::Holds { kind: k, files } => return Err(holds_error(dir, kind, k, &files)),
        };
        let mut guard = Self::lock(dir, created)?;
        // under the lock: another process may have finished a run here meanwhile
        match inspect(dir) {
            Ok(Contents::Empty) => {}
            Ok(Contents::Holds { kind: k, files }) => {
                guard.created = false;
                return Err(holds_error(dir, kind, k, &files));
            }
            Ok(Contents::Missing) => {
                return Err(FneError::output(dir, "was removed while fne opened it"))
            }
            Err(e) => return Err(e),
        }
        guard.remove_stale_temporaries();
        Ok(guard)
    }

    /// Open the existing run directory `dir` to continue it: it must be a directory and no
    /// other fne may be writing it (the caller reads and checks its checkpoint).
    pub fn resume(dir: &Path) -> Result<OutputDir> {
        if inspect(dir)? == Contents::Missing {
            return Err(FneError::Resume {
                path: dir.to_path_buf(),
                problem: "there is no such directory".into(),
            });
        }
        let guard = Self::lock(dir, false)?;
        guard.remove_stale_temporaries();
        Ok(guard)
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn release(&mut self) {
        if let Some(f) = self.lock.take() {
            // remove the name while the lock is held; a process that opened the old file
            // meanwhile sees it is gone (see `lock`) and takes a new one
            let _ = std::fs::remove_file(&self.lock_path);
            drop(f);
        }
    }

    /// Take the exclusive lock on `dir/LOCK_FILE` and write the holder into it.
    fn lock(dir: &Path, created: bool) -> Result<OutputDir> {
        let lock_path = dir.join(LOCK_FILE);
        let werr = |source| FneError::Write {
            path: lock_path.clone(),
            source,
        };
        for _ in 0..64 {
            let mut f = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&lock_path)
                .map_err(werr)?;
            match f.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    use std::io::Read;
                    let mut holder = String::new();
                    let _ = f.read_to_string(&mut holder);
                    let holder = holder.trim();
                    let holder = if holder.is_empty() {
                        "another fne process (it has not written its details yet)".to_string()
                    } else {
                        holder.to_string()
                    };
                    return Err(FneError::output(
                        dir,
                        format!(
                            "is in use: {holder} is writing it (lock file {}); wait for it to finish, or choose another --out",
                            lock_path.display()
                        ),
                    ));
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(werr(e)),
            }
            if !same_file(&f, &lock_path) {
                continue; // the previous holder removed it between our open and lock
            }
            let info = holder_line();
            let written = (|| {
                use std::io::Write;
                f.set_len(0)?;
                f.write_all(info.as_bytes())?;
                f.flush()
            })();
            written.map_err(werr)?;
            return Ok(OutputDir {
                path: dir.to_path_buf(),
                lock_path,
                lock: Some(f),
                created,
            });
        }
        Err(FneError::output(
            dir,
            "its lock file keeps being replaced by other processes; try again",
        ))
    }

    /// Remove temporary files of fne's outputs left by a killed process (under the lock, no
    /// other fne writes here).
    fn remove_stale_temporaries(&self) {
        let Ok(read) = std::fs::read_dir(&self.path) else {
            return;
        };
        for e in read.filter_map(|e| e.ok()) {
            let name = e.file_name();
            let Some(name) = name.to_str() else { continue };
            let stale = crate::io::is_temp_name(name)
                && OutputKind::ALL
                    .iter()
                    .flat_map(|k| k.files())
                    .any(|f| name.starts_with(&format!("{f}.")));
            if stale {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

impl Drop for OutputDir {
    /// Unlock and remove the lock file; a directory this guard created is removed too when
    /// nothing was written into it (a command that failed leaves no empty directory).
    fn drop(&mut self) {
        self.release();
        if self.created {
            let _ = std::fs::remove_dir(&self.path);
        }
    }
}

#[cfg(unix)]
fn same_file(f: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (f.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_f: &std::fs::File, path: &Path) -> bool {
    path.exists()
}

/// The holder line of a lock file: process id, host and start time (UTC).
fn holder_line() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "an unknown host".into());
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!(
        "fne process {} on {host}, started {} UTC\n",
        std::process::id(),
        utc(secs)
    )
}

/// `YYYY-MM-DD HH:MM:SS` of seconds since 1970-01-01 UTC (civil calendar).
fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // days to civil date (Howard Hinnant's algorithm)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Check a path that one command writes as a single file (`fne export --out`, `generate
/// --out`, `plot --out`): it must not be a directory, not one of the files of a run or
/// result directory (a file fne writes, in a directory that holds such an output), and not
/// one of the command's `inputs`. [`crate::io::write_atomic`] then handles links, FIFOs and
/// devices. Refusals are [`FneError::Output`].
pub fn check_output_file(path: &Path, inputs: &[&Path]) -> Result<()> {
    if path.as_os_str().is_empty() {
        return Err(FneError::output(path, "is empty: give a file name"));
    }
    if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
        return Err(FneError::output(
            path,
            "is a directory, not a file: give a file name",
        ));
    }
    let real = std::fs::canonicalize(path).ok();
    if let Some(real) = &real {
        for i in inputs {
            if std::fs::canonicalize(i).is_ok_and(|r| r == *real) {
                return Err(FneError::output(
                    path,
                    format!(
                        "is also an input of this command ({}): write the output to another file",
                        i.display()
                    ),
                ));
            }
        }
    }
    // the file as it will be replaced (through links), and the directory it sits in
    let file = real.unwrap_or_else(|| path.to_path_buf());
    let name = file.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if is_output_name(name) {
        let parent = match file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if let Ok(Contents::Holds {
            kind: Some(kind),
            files,
        }) = inspect(&parent)
        {
            return Err(FneError::output(
                path,
                format!(
                    "would replace {name} of {} in {} ({}): write it elsewhere",
                    kind.describe(),
                    parent.display(),
                    files.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00:00");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00");
        assert_eq!(utc(1_765_843_200 + 3661), "2025-12-16 01:01:01");
    }

    #[test]
    fn kinds_are_told_apart() {
        let d = std::env::temp_dir().join(format!("fne-outdir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        assert_eq!(inspect(&d).unwrap(), Contents::Missing);
        let g = OutputDir::create(&d, OutputKind::Scan).unwrap();
        assert!(d.join(LOCK_FILE).exists());
        // a second claim in the same process is refused too (flock is per open file)
        let e = OutputDir::create(&d, OutputKind::Scan)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is in use") && e.contains("fne process"), "{e}");
        std::fs::write(d.join("notes.txt"), "mine").unwrap();
        std::fs::write(d.join("scan.csv.7-0.tmp"), "stale").unwrap();
        drop(g);
        assert!(!d.join(LOCK_FILE).exists());
        assert_eq!(inspect(&d).unwrap(), Contents::Empty);
        let g = OutputDir::create(&d, OutputKind::Scan).unwrap();
        assert!(!d.join("scan.csv.7-0.tmp").exists() && d.join("notes.txt").exists());
        std::fs::write(d.join("timing.json"), "{}").unwrap();
        drop(g);
        assert_eq!(
            inspect(&d).unwrap(),
            Contents::Holds {
                kind: None,
                files: vec!["timing.json".into()]
            }
        );
        std::fs::write(d.join("scan.json"), "{}").unwrap();
        let e = OutputDir::create(&d, OutputKind::Run)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("already holds a scan (scan.json, timing.json)"),
            "{e}"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }
}
