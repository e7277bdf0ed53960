//! The learning-curve PNG of a run: recent training success, held-out evaluation success (with
//! its 95 % interval) and recent mean reward against environment steps.
use super::canvas::{Canvas, Rgb};
use crate::pipeline::run_log::{EvalRow, ProgressRow};
use anyhow::{Result, bail};
use std::path::Path;

const W: usize = 900;
const H: usize = 520;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 30.0;
const TOP: f64 = 64.0;
const BOTTOM: f64 = 60.0;
const TRAIN: Rgb = [40, 110, 200];
const EVAL: Rgb = [210, 50, 40];
const REWARD: Rgb = [60, 160, 80];
const GRID: Rgb = [225, 225, 225];
const INK: Rgb = [30, 30, 30];

pub fn plot_learning_curve(progress: &[ProgressRow], eval: &[EvalRow], title: &str, path: &Path) -> Result<()> {
    if progress.is_empty() && eval.is_empty() {
        bail!("nothing to plot: the run has no progress or evaluation rows yet");
    }
    let max_step = progress.iter().map(|r| r.step).chain(eval.iter().map(|r| r.step)).max().unwrap_or(1).max(1) as f64;
    let mut c = Canvas::new(W, H, [255, 255, 255]);
    let (pw, ph) = (W as f64 - LEFT - RIGHT, H as f64 - TOP - BOTTOM);
    let x_of = |s: f64| LEFT + pw * s / max_step;
    let y_of = |v: f64| TOP + ph * (1.0 - v.clamp(0.0, 1.0));

    for k in 0..=4 {
        let v = k as f64 / 4.0;
        c.line((LEFT, y_of(v)), (LEFT + pw, y_of(v)), 1, GRID);
        let label = format!("{v:.2}");
        c.text(LEFT as i64 - Canvas::text_width(&label, 2) - 8, y_of(v) as i64 - 7, &label, 2, INK);
    }
    let tick = nice_step(max_step / 5.0);
    let mut s = 0.0;
    while s <= max_step + 1e-9 {
        c.line((x_of(s), TOP), (x_of(s), TOP + ph), 1, GRID);
        let label = if tick >= 1000.0 { format!("{}k", (s / 1000.0).round()) } else { format!("{s}") };
        c.text(x_of(s) as i64 - Canvas::text_width(&label, 2) / 2, (TOP + ph) as i64 + 10, &label, 2, INK);
        s += tick;
    }
    c.line((LEFT, TOP), (LEFT, TOP + ph), 2, INK);
    c.line((LEFT, TOP + ph), (LEFT + pw, TOP + ph), 2, INK);
    c.text(LEFT as i64 + pw as i64 / 2 - 60, H as i64 - 24, "env steps", 2, INK);
    c.text(LEFT as i64, 8, title, 2, INK);

    let curve = |c: &mut Canvas, pts: Vec<(f64, f64)>, colour: Rgb| {
        for w in pts.windows(2) {
            c.line((x_of(w[0].0), y_of(w[0].1)), (x_of(w[1].0), y_of(w[1].1)), 2, colour);
        }
    };
    curve(&mut c, progress.iter().map(|r| (r.step as f64, r.mean_reward)).collect(), REWARD);
    curve(&mut c, progress.iter().map(|r| (r.step as f64, r.success_rate)).collect(), TRAIN);
    curve(&mut c, eval.iter().map(|r| (r.step as f64, r.success_rate)).collect(), EVAL);
    for r in eval {
        let x = x_of(r.step as f64) as i64;
        c.line((x as f64, y_of(r.ci95_lo)), (x as f64, y_of(r.ci95_hi)), 2, EVAL);
        c.fill_rect(x - 3, y_of(r.success_rate) as i64 - 3, x + 3, y_of(r.success_rate) as i64 + 3, EVAL);
    }

    let mut lx = LEFT as i64;
    for (name, colour) in [("train success", TRAIN), ("eval success 95 ci", EVAL), ("mean reward", REWARD)] {
        c.fill_rect(lx, 36, lx + 16, 44, colour);
        c.text(lx + 22, 32, name, 2, INK);
        lx += 24 + Canvas::text_width(name, 2) + 20;
    }
    c.save_png(path)
}

/// 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.max(1.0).log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * p).find(|&s| s >= raw).unwrap_or(10.0 * p)
}
