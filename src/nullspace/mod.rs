//! The solution space of the equality rows: a basis of null(A) and a particular solution.
//! Routes: [`dense`] (SVD, small scenes), [`wheels`] (local self-stress basis of triangulated
//! packings) with [`multiscale`] coarse directions and
//! [`rows`] (load transfers between parallel rows), and [`projector`] (sparse Cholesky of
//! A Aᵀ: no stored basis, or a dense orthonormal one built from it).

#![warn(missing_docs)]

mod dense;
pub use dense::*;

pub mod basis;
pub mod localize;
pub mod mixed;
pub mod multiscale;
pub mod patches;
pub mod projector;
pub mod rows;
pub mod svd;
pub mod wheels;
