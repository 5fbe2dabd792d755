//! A sampling run: [`settings`], the [`setup`] of the pipeline (route, null space, interior
//! point, polytope), the run [`state`] of all chains and its [`control`] (stopping rule),
//! [`results`], [`reflect`]ions of coordinate moves, [`checkpoint`]s and [`report`]s; the [`driver`] runs a run directory from start
//! (or resume) to results, and merges shards.

pub mod burn_in;
pub mod checkpoint;
pub mod control;
pub mod driver;
pub mod reflect;
pub mod report;
pub mod results;
pub mod resume;
pub mod settings;
pub mod setup;
pub mod state;
pub mod trace;

pub use burn_in::{BurnInRecord, BurnInReport, BurnInRule, DEFAULT_MAX_BURN_IN_SWEEPS};
pub use control::{EssCheck, EssReached, RunControl, StopReason, Stopping};
pub use reflect::{Reflect, AUTO_REFLECT, DEFAULT_SAMPLE_REFLECT};
pub use results::{sample, ChainReport, RunResults};
pub use resume::Extension;
pub use settings::*;
pub use setup::{prepare, BasisRoute, InteriorSummary, NullSpaceSummary, Setup, SvdFacts};
pub use state::{pilot_rng, shard_range, RunMismatch, RunState};
