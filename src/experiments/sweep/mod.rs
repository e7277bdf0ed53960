//! Sweeps: a JSON file under `configs/sweeps/` names the axes (algorithm, representation with its
//! grids and training obstacle settings, training object, seed), the training budget per
//! representation, the evaluation grid (objects × obstacle counts × episodes) and the output
//! folder. It expands into cells, each with a stable id derived from its settings (adding a seed
//! adds cells and renumbers none), a resolved config and a hash of everything that decides the
//! cell's result, so a cell folder whose hash no longer matches is stale rather than reused.
//! `safethrow sweep plan` shows the cells, their status and an estimated wall time.
//!
//! Files: `spec` (the file and its cells), `rates` (training rates for the plan), `status` (a
//! cell's status and the plan), `run` (`sweep run`), `collect` (`sweep collect`).
mod collect;
mod rates;
mod run;
mod spec;
mod status;
#[cfg(test)]
mod tests;

pub use collect::*;
pub use rates::{Rate, Rates};
pub use run::*;
pub use spec::*;
pub use status::*;
