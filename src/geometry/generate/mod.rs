//! Packing generators: lattices and snooker triangles ([`lattice`], re-exported here),
//! bond-diluted lattices ([`diluted`]) and disordered jammed packings ([`jammed`]).

mod lattice;
pub use lattice::*;

pub mod diluted;
pub mod jammed;
