//! The throwing task: the demonstration and the kernel it gives, the safe action box, random
//! scenes, observations (EPR and PFR), the paper's reward, and the one-step environment.
pub mod action_box;
pub mod demo;
pub mod demo_format;
pub mod env;
pub mod execution;
pub mod failure;
pub mod fast_path;
pub mod impact;
pub mod kernel;
pub mod objects;
pub mod observation;
pub mod outcome;
pub mod perturb;
pub mod reward;
pub mod scene;
pub mod throw;
