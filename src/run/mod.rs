//! A sampling run: settings, the setup of the pipeline (route, null space, interior point,
//! polytope), the run state of all chains and its control, checkpoints and reports.

mod pipeline;
pub use pipeline::*;

pub mod checkpoint;
pub mod report;
