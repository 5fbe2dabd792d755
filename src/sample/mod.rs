//! The repulsive force polytope and the hit-and-run chains on it ([`chain`], re-exported
//! here), and rounding of thin polytopes ([`rounding`]).

#![warn(missing_docs)]

mod chain;
pub use chain::*;
mod chord;

pub mod rounding;
