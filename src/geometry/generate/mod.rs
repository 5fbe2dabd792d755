//! Packing generators: lattices and snooker triangles (`lattice.rs`, re-exported here:
//! [`snooker`], [`hexagonal`], [`tetrahedral_frame`], [`fcc`], [`shipped_geometries`]),
//! bond-diluted lattices ([`diluted`]) and disordered jammed packings ([`jammed`]).

mod lattice;
pub use lattice::*;

pub mod diluted;
pub mod jammed;
