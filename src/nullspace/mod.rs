//! The solution space of the equality rows: a basis of null(A) and a particular solution.
//! Routes: [`dense`] (SVD, small scenes), [`wheels`] (local self-stress basis of triangulated
//! packings) with [`multiscale`] coarse directions, and [`projector`] (sparse Cholesky of
//! A Aᵀ: no stored basis, or a dense orthonormal one built from it).

#![warn(missing_docs)]

mod dense;
pub use dense::*;

pub mod basis;
pub mod multiscale;
pub mod projector;
pub mod wheels;

/// Transitional: the message of an error as text, for callers that still keep the errors of
/// [`wheels::endpoints`] and [`crate::lp::centre::analytic_centre`] as strings
/// (src/run/pipeline.rs: `FneError::setting("basis", e)` and `?` into a `String` error).
/// The text is the error's `Display`, so those messages are unchanged. Remove once the
/// callers format the typed error themselves (`e.to_string()`).
impl From<crate::error::FneError> for String {
    fn from(e: crate::error::FneError) -> String {
        e.to_string()
    }
}
