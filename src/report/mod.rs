//! Pictures a person can check by looking.
pub mod pfr_png;
pub mod tensorboard;
