//! fne: the force network ensemble of static granular packings.
//!
//! A static packing of frictionless hard disks or spheres fixes the contact directions; the
//! repulsive contact forces `f >= 0` that balance every particle (`A f = 0`) and carry the
//! imposed stress (or wall load) form a convex polytope, and the force network ensemble gives
//! each of its points equal weight (Snoeijer, van Hecke et al.). fne samples that polytope
//! with hit-and-run Markov chains and reports P(f) per force class with error bars, R-hat
//! and ESS; it finds the exact biaxial failure thresholds by LP, scans the ensemble against
//! the anisotropy, and compares packings with random constraint matrices.
//!
//! Pipeline, one folder per stage (docs/architecture.md): [`geometry`] (packing files and
//! generators) → [`constraints`] (balance and stress rows) → [`nullspace`] (basis of the
//! solution space) → [`lp`] (interior point, implicit equalities, analytic centre) →
//! [`sample`] (hit-and-run on the repulsive polytope) → [`analysis`] (P(f) per force class,
//! R-hat, ESS); [`run`] drives them (settings, setup, run state, checkpoints, reports, the
//! resumable [`RunDriver`]); [`studies`] (thresholds, scans, random matrices), [`export`] and
//! [`plot`] build on a run. Forces are in the packing's force unit (the target's scale); a
//! class is a set of contacts with the same label, and `all` pools them.
//!
//! # Example
//!
//! Sample the 3-disk snooker triangle and read the mean interparticle force, with its
//! batch-means standard error (the exact value is 1/√3 of the wall force):
//!
//! ```
//! use fne::{ForceNetwork, Packing, SampleSettings};
//!
//! let file = fne::geometry::generate::snooker(2)?; // 2 rows: 3 disks
//! let packing = Packing::from_file(file, std::path::Path::new("snooker-3"))?;
//! let network = ForceNetwork::from_packing(&packing)?;
//! let settings = SampleSettings {
//!     samples_per_chain: 2000,
//!     chains: 2,
//!     ..Default::default()
//! };
//! let (_setup, _run, results) = fne::sample(network, &settings)?;
//! let inter = results
//!     .classes
//!     .iter()
//!     .find(|c| c.name == "interparticle")
//!     .expect("the triangle has interparticle contacts");
//! let wall = results.classes.iter().find(|c| c.name == "wall").expect("walls");
//! assert!((inter.mean / wall.mean - 1.0 / 3f64.sqrt()).abs() < 1e-9);
//! # Ok::<(), fne::FneError>(())
//! ```
//!
//! A resumable run in a directory (checkpoints, `--resume`, shards and `merge`) is
//! [`RunDriver`]; `examples/quickstart.rs` shows the whole library: sampling, checkpoint and
//! resume, shards and merge, thresholds and a scan.

#![warn(missing_docs)]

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

pub use constraints::ForceNetwork;
pub use error::{FneError, Result};
pub use geometry::Packing;
pub use run::driver::{merge, DriverSettings, RunDriver, RunObserver};
pub use run::{prepare, sample, RunResults, RunState, SampleSettings, Setup};
pub use studies::threshold::{threshold, Threshold, ThresholdSettings};
