//! Success against the level of each error source (Table II in simulation), the level given as a
//! multiple of its cited value so every source shares one axis; 95 % intervals as whiskers.
use super::canvas::{PALETTE as COLOURS, Rgb};
use super::learning_curve::Axes;
use crate::experiments::levels::LevelRow;
use anyhow::Result;
use std::collections::BTreeMap;
use std::path::Path;

pub fn plot_levels(series: &BTreeMap<String, Vec<LevelRow>>, title: &str, path: &Path) -> Result<()> {
    plot_series(series, title, "level / cited level", path)
}

/// Success with its interval against any x (`level`, from its lowest to its highest value):
/// one line per series.
pub fn plot_series(series: &BTreeMap<String, Vec<LevelRow>>, title: &str, x_label: &str, path: &Path) -> Result<()> {
    let rows = || series.values().flatten();
    let max_level = rows().map(|r| r.level).fold(0.0, f64::max).max(2.0);
    let min_level = rows().map(|r| r.level).fold(f64::INFINITY, f64::min).min(max_level);
    // Success from the quarter below the lowest whisker: points near 1 stay apart.
    let lowest = rows().map(|r| r.ci95_lo.min(r.success)).fold(1.0, f64::min);
    // A margin keeps the end points' whiskers off the frame (none below a level of 0).
    let pad = 0.05 * (max_level - min_level);
    let mut axes = Axes::framed(((min_level - pad).max(0.0), max_level + pad), (lowest * 4.0).floor() / 4.0, title, x_label, "success rate (95% CI)");
    for (i, rows) in series.values().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.level, r.success)).collect();
        axes.curve(&pts, 2, colour);
        for r in rows {
            let x = axes.x(r.level);
            axes.canvas.line((x, axes.y(r.ci95_lo)), (x, axes.y(r.ci95_hi)), 1, colour);
            axes.canvas.line((x - 4.0, axes.y(r.success)), (x + 4.0, axes.y(r.success)), 2, colour);
        }
    }
    let legend: Vec<(&str, Rgb)> = series.keys().enumerate().map(|(i, name)| (name.as_str(), COLOURS[i % COLOURS.len()])).collect();
    axes.legend(&legend);
    axes.canvas.save_png(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::levels::read_levels;

    #[test]
    fn levels_group_per_source_in_order_and_bad_rows_are_named() {
        let dir = std::env::temp_dir().join(format!("safethrow_levels_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("levels.csv");
        std::fs::write(&csv, "source,level,success,ci95_lo,ci95_hi\nlatency,2,0.5,0.45,0.55\nlatency,0,0.9,0.87,0.93\ncamera,1,0.9,0.87,0.93\n").unwrap();
        let s = read_levels(&csv).unwrap();
        assert_eq!(s.keys().collect::<Vec<_>>(), ["camera", "latency"]);
        assert_eq!(s["latency"].iter().map(|r| r.level).collect::<Vec<_>>(), [0.0, 2.0]);
        plot_levels(&s, "t", &dir.join("levels.png")).unwrap();
        assert!(std::fs::metadata(dir.join("levels.png")).unwrap().len() > 1000);
        std::fs::write(&csv, "source,level,success,ci95_lo,ci95_hi\nlatency,-1,0.5,0.45,0.55\n").unwrap();
        let err = read_levels(&csv).unwrap_err().to_string();
        assert!(err.contains("source latency has level -1"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
