//! Pictures a person can check by looking.
pub mod canvas;
pub mod font;
pub mod heatmap;
pub mod learning_curve;
pub mod level_plot;
pub mod pfr_png;
pub mod roc_plot;
