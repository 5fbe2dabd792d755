//! Studies built on the pipeline: exact biaxial failure thresholds ([`threshold`]), the yield
//! surface over all loading angles ([`yield_surface`]), the scan of the ensemble over the
//! anisotropy ([`scan`]), random constraint matrices ([`random`]) and the deep tail of P(f) by
//! umbrella sampling on one force ([`tail`]).

#![warn(missing_docs)]

pub mod random;
pub mod scan;
pub mod tail;
pub mod threshold;
pub mod yield_surface;
