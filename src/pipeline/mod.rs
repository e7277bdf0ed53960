//! The training pipeline: tasks as the learner sees them, the worker pool and the learner loop,
//! evaluation, and what a run writes (logs, checkpoints, the policy).
pub mod atomic_file;
pub mod batch;
pub mod best_policy;
pub mod evaluate;
pub mod parallel;
pub mod policy_file;
pub mod progress_bar;
pub mod run_dir;
pub mod run_log;
pub mod settings;
pub mod stats;
pub mod learner_task;
pub mod tensorboard;
pub mod trainer;
pub mod workers;
