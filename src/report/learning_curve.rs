//! The learning-curve PNG of a run: recent training success, held-out evaluation success (with
//! its 95 % interval) and recent mean reward against environment steps.
use super::canvas::{Canvas, Rgb};
use crate::pipeline::run_log::{EvalRow, ProgressRow};
use anyhow::{Result, bail};
use std::path::Path;

const W: usize = 900;
const H: usize = 520;
const LEFT: f64 = 92.0;
const RIGHT: f64 = 30.0;
const TOP: f64 = 64.0;
const BOTTOM: f64 = 60.0;
const TRAIN: Rgb = [40, 110, 200];
const EVAL: Rgb = [210, 50, 40];
const REWARD: Rgb = [60, 160, 80];
const GRID: Rgb = [225, 225, 225];
const BAND: Rgb = [245, 190, 180];
const INK: Rgb = [30, 30, 30];

/// A success-against-steps plot area: the canvas with its grid, ticks, axes and title drawn,
/// and the mapping from (steps, value in [0, 1]) to pixels.
pub struct Axes {
    pub canvas: Canvas,
    /// x runs min_x..max_step, y runs min_y..1.
    min_x: f64,
    max_step: f64,
    min_y: f64,
    pw: f64,
    ph: f64,
}

impl Axes {
    /// Axes over environment steps, y from 0 to 1 under `y_label`.
    pub fn new(max_step: f64, title: &str, y_label: &str) -> Self {
        Self::with_x_label(max_step, title, "environment steps", y_label)
    }

    /// Axes whose x runs 0..max_step under `x_label` (a share when max_step is 1, in quarters).
    pub fn with_x_label(max_step: f64, title: &str, x_label: &str, y_label: &str) -> Self {
        Self::framed((0.0, max_step), 0.0, title, x_label, y_label)
    }

    /// Axes whose x runs over `x` (from 0 to 1 in quarters when the top is at most 1) and whose
    /// y runs from `min_y` to 1 in quarters; the title on top, each axis with its label.
    pub fn framed(x: (f64, f64), min_y: f64, title: &str, x_label: &str, y_label: &str) -> Self {
        let mut c = Canvas::new(W, H, [255, 255, 255]);
        let (pw, ph) = (W as f64 - LEFT - RIGHT, H as f64 - TOP - BOTTOM);
        let max_step = if x.1 <= 1.0 { 1.0 } else { x.1 };
        let min_x = if x.0 < max_step { x.0 } else { 0.0 };
        let a = Axes { canvas: Canvas::new(1, 1, [0; 3]), min_x, max_step, min_y: min_y.clamp(0.0, 0.75), pw, ph };
        for k in 0..=4 {
            let v = a.min_y + (1.0 - a.min_y) * k as f64 / 4.0;
            c.line((LEFT, a.y(v)), (LEFT + pw, a.y(v)), 1, GRID);
            let label = format!("{v:.2}");
            c.text(LEFT as i64 - Canvas::text_width(&label, 2) - 8, a.y(v) as i64 - 7, &label, 2, INK);
        }
        let tick = if a.max_step <= 1.0 { 0.25 } else { nice_step((a.max_step - a.min_x) / 5.0) };
        let mut s = (a.min_x / tick).ceil() * tick;
        while s <= a.max_step + 1e-9 {
            c.line((a.x(s), TOP), (a.x(s), TOP + ph), 1, GRID);
            let label = if tick >= 1000.0 { format!("{}k", (s / 1000.0).round()) } else if tick < 1.0 { format!("{s:.2}") } else { format!("{s}") };
            c.text(a.x(s) as i64 - Canvas::text_width(&label, 2) / 2, (TOP + ph) as i64 + 10, &label, 2, INK);
            s += tick;
        }
        c.line((LEFT, TOP), (LEFT, TOP + ph), 2, INK);
        c.line((LEFT, TOP + ph), (LEFT + pw, TOP + ph), 2, INK);
        c.text(LEFT as i64 + pw as i64 / 2 - Canvas::text_width(x_label, 2) / 2, H as i64 - 24, x_label, 2, INK);
        c.text_up(10, (TOP + ph / 2.0) as i64 + Canvas::text_width(y_label, 2) / 2, y_label, 2, INK);
        c.text(LEFT as i64, 8, title, 2, INK);
        Axes { canvas: c, ..a }
    }

    pub fn x(&self, step: f64) -> f64 {
        LEFT + self.pw * (step - self.min_x) / (self.max_step - self.min_x)
    }

    pub fn y(&self, v: f64) -> f64 {
        TOP + self.ph * (1.0 - (v.clamp(self.min_y, 1.0) - self.min_y) / (1.0 - self.min_y))
    }

    /// A polyline through (step, value) points.
    pub fn curve(&mut self, pts: &[(f64, f64)], width: i64, colour: Rgb) {
        for w in pts.windows(2) {
            let (a, b) = ((self.x(w[0].0), self.y(w[0].1)), (self.x(w[1].0), self.y(w[1].1)));
            self.canvas.line(a, b, width, colour);
        }
    }

    /// Named polylines in the palette's colours, with their legend.
    pub fn named_curves(&mut self, curves: &[(String, Vec<(f64, f64)>)]) {
        use super::canvas::PALETTE;
        for (i, (_, pts)) in curves.iter().enumerate() {
            self.curve(pts, 2, PALETTE[i % PALETTE.len()]);
        }
        let legend: Vec<(&str, Rgb)> = curves.iter().enumerate().map(|(i, (name, _))| (name.as_str(), PALETTE[i % PALETTE.len()])).collect();
        self.legend(&legend);
    }

    /// Colour swatches with their names along the top.
    pub fn legend(&mut self, items: &[(&str, Rgb)]) {
        let mut lx = LEFT as i64;
        for (name, colour) in items {
            self.canvas.fill_rect(lx, 36, lx + 16, 44, *colour);
            self.canvas.text(lx + 22, 32, name, 2, INK);
            lx += 24 + Canvas::text_width(name, 2) + 20;
        }
    }
}

pub fn plot_learning_curve(progress: &[ProgressRow], eval: &[EvalRow], title: &str, path: &Path) -> Result<()> {
    if progress.is_empty() && eval.is_empty() {
        bail!("nothing to plot: the run has no progress or evaluation rows yet");
    }
    let max_step = progress.iter().map(|r| r.step).chain(eval.iter().map(|r| r.step)).max().unwrap_or(1).max(1) as f64;
    let mut a = Axes::new(max_step, title, "success rate, mean reward");
    a.curve(&progress.iter().map(|r| (r.step as f64, r.mean_reward)).collect::<Vec<_>>(), 2, REWARD);
    a.curve(&progress.iter().map(|r| (r.step as f64, r.success_rate)).collect::<Vec<_>>(), 2, TRAIN);
    a.curve(&eval.iter().map(|r| (r.step as f64, r.success_rate)).collect::<Vec<_>>(), 2, EVAL);
    for r in eval {
        let x = a.x(r.step as f64);
        let (lo, hi, mid) = (a.y(r.ci95_lo), a.y(r.ci95_hi), a.y(r.success_rate) as i64);
        a.canvas.line((x, lo), (x, hi), 2, EVAL);
        a.canvas.fill_rect(x as i64 - 3, mid - 3, x as i64 + 3, mid + 3, EVAL);
    }
    a.legend(&[("training success", TRAIN), ("evaluation success (95% CI)", EVAL), ("mean reward", REWARD)]);
    a.canvas.save_png(path)
}

/// Validation success of several seeds of one configuration: the mean over seeds at each
/// evaluation step they share, and the band between the lowest and the highest seed.
pub fn plot_seed_band(seeds: &[Vec<EvalRow>], title: &str, path: &Path) -> Result<()> {
    let Some(first) = seeds.first() else { bail!("no seeds to plot") };
    let steps: Vec<u64> = first.iter().map(|r| r.step).filter(|s| seeds.iter().all(|rows| rows.iter().any(|r| r.step == *s))).collect();
    if steps.is_empty() {
        bail!("the seeds share no evaluation step");
    }
    let at = |rows: &Vec<EvalRow>, s: u64| rows.iter().find(|r| r.step == s).map_or(f64::NAN, |r| r.success_rate);
    let band: Vec<(f64, f64, f64, f64)> = steps
        .iter()
        .map(|&s| {
            let v: Vec<f64> = seeds.iter().map(|rows| at(rows, s)).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            (s as f64, mean, v.iter().cloned().fold(f64::INFINITY, f64::min), v.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
        })
        .collect();
    let mut a = Axes::new(band.last().map_or(1.0, |b| b.0), title, "validation success rate");
    // The band: a vertical stroke per pixel column, interpolated between evaluation steps.
    for w in band.windows(2) {
        let (x0, x1) = (a.x(w[0].0), a.x(w[1].0));
        let mut x = x0;
        while x <= x1 {
            let t = if x1 > x0 { (x - x0) / (x1 - x0) } else { 0.0 };
            let (lo, hi) = (w[0].2 + t * (w[1].2 - w[0].2), w[0].3 + t * (w[1].3 - w[0].3));
            a.canvas.line((x, a.y(lo)), (x, a.y(hi)), 1, BAND);
            x += 1.0;
        }
    }
    a.curve(&band.iter().map(|b| (b.0, b.1)).collect::<Vec<_>>(), 3, EVAL);
    a.legend(&[(&format!("mean of {} seeds", seeds.len()), EVAL), ("lowest to highest seed", BAND)]);
    a.canvas.save_png(path)
}

/// Validation success against environment steps, one named curve per run.
pub fn plot_validation_curves(curves: &[(String, Vec<(f64, f64)>)], title: &str, path: &Path) -> Result<()> {
    let max_step = curves.iter().flat_map(|(_, pts)| pts.iter().map(|p| p.0)).fold(1.0, f64::max);
    let mut axes = Axes::new(max_step, title, "validation success rate");
    axes.named_curves(curves);
    axes.canvas.save_png(path)
}

/// 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.max(1.0).log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * p).find(|&s| s >= raw).unwrap_or(10.0 * p)
}

#[cfg(test)]
mod seed_band_tests {
    use super::*;

    fn rows(steps: &[u64], v: f64) -> Vec<EvalRow> {
        steps.iter().map(|&step| EvalRow { step, wall_s: 0.0, episodes: 10, success_rate: v, ci95_lo: 0.0, ci95_hi: 1.0, collision_rate: 0.0, mean_reward: v, ..Default::default() }).collect()
    }

    #[test]
    fn framed_axes_map_their_ranges_onto_the_plot_area() {
        let a = Axes::framed((10.0, 30.0), 0.5, "t", "grid side M", "y");
        let (left, right, top, bottom) = (a.x(10.0), a.x(30.0), a.y(1.0), a.y(0.5));
        assert!((left - LEFT).abs() < 1e-9 && (right - left - a.pw).abs() < 1e-9, "{left} {right}");
        assert!((a.x(20.0) - (left + right) / 2.0).abs() < 1e-9);
        assert!((top - TOP).abs() < 1e-9 && (bottom - top - a.ph).abs() < 1e-9, "{top} {bottom}");
        assert!((a.y(0.75) - (top + bottom) / 2.0).abs() < 1e-9);
        // Below the range clamps to the floor; the default frame still starts at 0.
        assert_eq!(a.y(0.2), bottom);
        let d = Axes::with_x_label(4.0, "t", "x", "y");
        assert!((d.x(0.0) - LEFT).abs() < 1e-9 && (d.y(0.0) - TOP - d.ph).abs() < 1e-9);
    }

    #[test]
    fn seeds_are_drawn_over_the_steps_they_share() {
        let path = std::env::temp_dir().join(format!("safethrow-band-{}.png", std::process::id()));
        plot_seed_band(&[rows(&[100, 200], 0.2), rows(&[100, 200, 300], 0.6)], "t", &path).unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 0);
        let err = plot_seed_band(&[rows(&[100], 0.2), rows(&[200], 0.6)], "t", &path).unwrap_err().to_string();
        assert!(err.contains("share no evaluation step"), "{err}");
        std::fs::remove_file(&path).ok();
    }
}
