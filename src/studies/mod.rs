//! Studies built on the pipeline: exact biaxial failure thresholds ([`threshold`]), the scan
//! of the ensemble over the anisotropy ([`scan`]) and random constraint matrices ([`random`]).

pub mod random;
pub mod scan;
pub mod threshold;
