//! Observables of the chains: P(f) per force class with batch-means errors ([`observe`]) and
//! convergence diagnostics, R-hat and ESS ([`diagnostics`]).

#![warn(missing_docs)]

pub mod diagnostics;
pub mod observe;
