//! fne: the force network ensemble of static granular packings.
//!
//! Pipeline, one module per stage: [`geometry`] (packing files) → [`constraints`] (balance and
//! stress rows) → [`nullspace`] (basis of the solution space) → [`interior`] (LP interior point,
//! implicit equalities; [`centre`]: the analytic centre without an LP) → [`sampler`] (hit-and-run on the repulsive polytope) → [`observe`]
//! (P(f) per force class, with errors) and [`diagnostics`] (R-hat, ESS); [`pipeline`] runs
//! them in order.

pub mod bits;
pub mod centre;
pub mod checkpoint;
pub mod constraints;
pub mod diagnostics;
pub mod disorder;
pub mod error;
pub mod export;
pub mod figures;
pub mod generate;
pub mod geometry;
pub mod interior;
pub mod jammed;
pub mod local;
pub mod lp;
pub mod multiscale;
pub mod nullspace;
pub mod observe;
pub mod output;
pub mod pipeline;
pub mod plot;
pub mod projected;
pub mod random;
pub mod rounding;
pub mod sampler;
pub mod scan;
pub mod threshold;
pub mod vertex;

pub use error::{FneError, Result};
