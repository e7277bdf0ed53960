//! ROC curves (share of succeeding throws made against share of failing throws made), one
//! colour per cell, with the chance diagonal. A cell with no failing throw is a vertical line at 0.
use super::learning_curve::Axes;
use anyhow::Result;
use std::path::Path;

pub fn plot_roc(curves: &[(String, Vec<(f64, f64)>)], title: &str, path: &Path) -> Result<()> {
    let mut axes = Axes::with_x_label(1.0, title, "share of failing throws made", "share of succeeding throws made");
    axes.curve(&[(0.0, 0.0), (1.0, 1.0)], 1, [180, 180, 180]);
    axes.named_curves(curves);
    axes.canvas.save_png(path)
}
