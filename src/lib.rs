//! fne: the force network ensemble of static granular packings.
//!
//! Pipeline, one folder per stage: [`geometry`] (packing files and generators) →
//! [`constraints`] (balance and stress rows) → [`nullspace`] (basis of the solution space) →
//! [`lp`] (interior point, implicit equalities, analytic centre) → [`sample`] (hit-and-run on
//! the repulsive polytope) → [`analysis`] (P(f) per force class, R-hat, ESS); [`run`] drives
//! them; [`studies`] (thresholds, scans, random matrices), [`export`] and [`plot`] build on a
//! run.

pub mod analysis;
pub mod constraints;
pub mod error;
pub mod export;
pub mod geometry;
pub mod io;
pub mod lp;
pub mod nullspace;
pub mod plot;
pub mod run;
pub mod sample;
pub mod studies;

pub use error::{FneError, Result};
