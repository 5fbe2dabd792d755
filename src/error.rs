//! Typed errors of the library. The binary formats them for people; every variant says
//! what is wrong and, where a user file is involved, where.

use std::path::PathBuf;

/// Everything that can go wrong in fne. Variants carry enough context to tell a person what
/// to change.
#[derive(Debug, thiserror::Error)]
pub enum FneError {
    /// A packing file could not be read from disk.
    #[error("{path}: cannot read the file: {source}")]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        #[source]
        /// What the operating system said.
        source: std::io::Error,
    },

    /// A packing file is not valid JSON or does not have the documented fields.
    /// `place` is "line L, column C" or a field path such as `particles[3].radius`.
    #[error("{path}: {place}: {problem}")]
    Geometry {
        /// The packing file.
        path: PathBuf,
        /// Where in it: "line L, column C" or a field path.
        place: String,
        /// What is wrong, and what to change.
        problem: String,
    },

    /// The constraint system is inconsistent: A f = b has no solution at all (not even with
    /// attractive forces), e.g. a stress target that the balance rows contradict.
    #[error("the constraints are inconsistent: {0}")]
    Inconsistent(String),

    /// No repulsive (f >= 0) force network satisfies the constraints.
    #[error("no repulsive force network exists for this target: {0}")]
    Infeasible(String),

    /// The set of repulsive force networks is unbounded: the force scale is not fixed.
    #[error("the force network ensemble is unbounded: {0}")]
    Unbounded(String),

    /// A linear program (clarabel) did not end in a usable state.
    #[error("linear program '{problem}' failed: solver status {status}")]
    Solver {
        /// Which LP.
        problem: String,
        /// clarabel's final status.
        status: String,
    },

    /// A numerical factorisation failed.
    #[error("numerical failure in {stage}: {detail}")]
    Numerical {
        /// The step that failed.
        stage: String,
        /// What happened, with the numbers.
        detail: String,
    },

    /// The adaptive umbrella windows of a biaxial scan (`fne scan`) cannot cover the range:
    /// near `tau` the density of tau changes faster than the samples resolve within one bin,
    /// or the window budget ran out there. `problem` says which and what to change.
    #[error("ln Omega umbrella windows stuck at tau = {tau:.6}: {problem}")]
    ScanWindows {
        /// The anisotropy where the placement stopped.
        tau: f64,
        /// Which limit was hit and what to change.
        problem: String,
    },

    /// Settings or command-line values that do not make sense.
    #[error("invalid setting '{name}': {problem}")]
    Setting {
        /// The setting (its command-line flag name).
        name: String,
        /// What is wrong and the valid range.
        problem: String,
    },

    /// Writing results failed.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file or directory that could not be written.
        path: PathBuf,
        #[source]
        /// What the operating system said.
        source: std::io::Error,
    },

    /// One of fne's own output files (summary.json, histograms.csv, a forces CSV, a scan's
    /// omega.csv) read back as input is not what fne writes. `place` is a line, column or
    /// field path.
    #[error("{path}: {place}: {problem}")]
    Parse {
        /// The output file read back.
        path: PathBuf,
        /// Where in it: a line, column or field path.
        place: String,
        /// What is wrong.
        problem: String,
    },

    /// A library call made out of order (e.g. sampling a run that was not burnt in): a bug
    /// in the caller, not in the input.
    #[error("{0}")]
    State(String),

    /// A checkpoint could not be used to resume.
    #[error("cannot resume from {path}: {problem}")]
    Resume {
        /// The checkpoint (or geometry) file.
        path: PathBuf,
        /// What does not fit.
        problem: String,
    },

    /// A method that is only attempted does not apply to this input or gave up, e.g. the
    /// local (wheel) basis of a packing that is not a triangulation, or the analytic-centre
    /// start where the Newton iteration stalls; the caller falls back to another method.
    /// It proves nothing about the input. `reason` is the whole message.
    #[error("{reason}")]
    Unavailable {
        /// The method that was attempted, e.g. "local (wheel) basis", "analytic centre".
        method: String,
        /// Why it does not apply or gave up (the whole message).
        reason: String,
    },

    /// An output path that fne refuses to write: it holds another run or result, is in use
    /// by another fne process, is a directory where a file is wanted (or the reverse), is an
    /// input of the same command, or is a special file that cannot be replaced safely.
    /// `problem` says what is there and what to do.
    #[error("{path}: {problem}")]
    Output {
        /// The output file or directory.
        path: PathBuf,
        /// What is there and what to do instead.
        problem: String,
    },
}

/// Result alias used throughout the library.
pub type Result<T> = std::result::Result<T, FneError>;

impl FneError {
    /// Shorthand for a geometry error at a field path.
    pub fn geometry(
        path: &std::path::Path,
        place: impl Into<String>,
        problem: impl Into<String>,
    ) -> Self {
        FneError::Geometry {
            path: path.to_path_buf(),
            place: place.into(),
            problem: problem.into(),
        }
    }

    /// Shorthand for a parse error of one of fne's own output files.
    pub fn parse(
        path: &std::path::Path,
        place: impl Into<String>,
        problem: impl Into<String>,
    ) -> Self {
        FneError::Parse {
            path: path.to_path_buf(),
            place: place.into(),
            problem: problem.into(),
        }
    }

    /// Shorthand for a refused output path.
    pub fn output(path: &std::path::Path, problem: impl Into<String>) -> Self {
        FneError::Output {
            path: path.to_path_buf(),
            problem: problem.into(),
        }
    }

    /// Shorthand for a settings error.
    pub fn setting(name: impl Into<String>, problem: impl Into<String>) -> Self {
        FneError::Setting {
            name: name.into(),
            problem: problem.into(),
        }
    }
}
