//! Studies built on the pipeline: exact biaxial failure thresholds ([`threshold`]), the yield surface over all loading
//! angles ([`yield_surface`]), the scan
//! of the ensemble over the anisotropy ([`scan`]) and random constraint matrices ([`random`]).

#![warn(missing_docs)]

pub mod random;
pub mod scan;
pub mod threshold;
pub mod yield_surface;
