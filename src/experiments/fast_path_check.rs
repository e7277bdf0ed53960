//! Does the fast path (`sim.fast_path`) give the full simulation's outcomes? Throws the same
//! seeded (scene, action) pairs both ways, per object and obstacle count, and compares the
//! verdicts (success, collision, landed) and, where they agree, the final positions; lists every
//! disagreement with what each side saw.
use crate::config::Config;
use crate::pipeline::parallel::on_workers;
use crate::pipeline::stats::percentiles;
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use crate::task::outcome::ThrowOutcome;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::fmt::Write;

/// One pair: its scene seed, action, and the throw in the full model and on the fast path.
type Pair = (u64, [f64; 4], ThrowOutcome, ThrowOutcome);

#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    pub success: bool,
    pub collision: bool,
    pub landed: bool,
    pub end: &'static str,
}

impl Verdict {
    fn of(o: &ThrowOutcome) -> Self {
        Verdict { success: o.success, collision: o.collision, landed: o.landed, end: o.end }
    }

    fn same(&self, o: &Verdict) -> bool {
        (self.success, self.collision, self.landed) == (o.success, o.collision, o.landed)
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Disagreement {
    pub scene_seed: u64,
    pub action: [f64; 4],
    pub full: Verdict,
    pub fast: Verdict,
    /// When the fast throw left the full model, and whether it came back.
    pub handoff_t: Option<f64>,
    pub fell_back: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct FastPathCell {
    pub object: ObjectKind,
    pub obstacles: usize,
    pub pairs: usize,
    pub verdict_agreement: f64,
    /// Final positions of agreeing throws, fast against full (m).
    pub median_final_difference: f64,
    pub p99_final_difference: f64,
    pub max_final_difference: f64,
    /// Throws that went on with the object alone, and those that came back.
    pub handoff_rate: f64,
    pub fallback_rate: f64,
    /// Mean steps per throw in the full model, fast path and full simulation.
    pub full_model_steps_fast: f64,
    pub full_model_steps_full: f64,
    /// Largest gap between commanded and actual joint angle seen by the full simulation (rad).
    pub max_tracking_error: f64,
    pub disagreements: Vec<Disagreement>,
}

/// The two sides `compare` throws: the full simulation of `cfg`, and `cfg` on the fast path.
pub fn fast_against_full(cfg: &Config) -> (Config, Config) {
    let mut full = cfg.clone();
    full.sim.fast_path = false;
    full.sim.swing_timestep_factor = 1;
    let mut fast = cfg.clone();
    fast.sim.fast_path = true;
    (full, fast)
}

/// The full simulation against itself with the timestep scaled by 1 + `nudge`: a difference
/// far below anything physical, so what it leaves in the final positions is the floor that any
/// change to a throw's arithmetic meets (bounces and rolling amplify the smallest difference).
pub fn full_against_nudged(cfg: &Config, nudge: f64) -> (Config, Config) {
    let (full, _) = fast_against_full(cfg);
    let mut nudged = full.clone();
    nudged.sim.timestep *= 1.0 + nudge;
    (full, nudged)
}

/// `pairs` seeded pairs for each object and count, on `workers` threads (each pair's scene and
/// action follow from `seed`, the object, the count and its index alone), thrown with
/// `full_cfg` and with `fast_cfg` (`fast_against_full`, `full_against_nudged`).
pub fn compare((full_cfg, fast_cfg): &(Config, Config), objects: &[ObjectKind], counts: &[usize], pairs: usize, seed: u64, workers: usize) -> Result<Vec<FastPathCell>> {
    let mut cells = Vec::new();
    for &object in objects {
        for &count in counts {
            let workers = workers.max(1);
            let per = on_workers(workers, |w| -> Result<Vec<Pair>> {
                let (mut full, mut fast) = (ThrowEnv::new(full_cfg)?, ThrowEnv::new(fast_cfg)?);
                let mut out = Vec::new();
                for i in (w..pairs).step_by(workers) {
                    let scene_seed = seed ^ ((object.index() as u64) << 40) ^ ((count as u64) << 32) ^ i as u64;
                    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scene_seed);
                    let a: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-1.0..=1.0));
                    full.reset(scene_seed, object, count)?;
                    fast.reset(scene_seed, object, count)?;
                    out.push((scene_seed, a, full.step(&a, false)?, fast.step(&a, false)?));
                }
                Ok(out)
            })?;
            let rows: Vec<_> = per.into_iter().flatten().collect();
            let n = rows.len().max(1) as f64;
            let mut diffs = Vec::new();
            let mut disagreements = Vec::new();
            for (scene_seed, action, full, fast) in &rows {
                let (v_full, v_fast) = (Verdict::of(full), Verdict::of(fast));
                if v_full.same(&v_fast) {
                    let d: f64 = (0..3).map(|k| (full.final_pos[k] - fast.final_pos[k]).powi(2)).sum::<f64>().sqrt();
                    diffs.push(d);
                } else {
                    disagreements.push(Disagreement { scene_seed: *scene_seed, action: *action, full: v_full, fast: v_fast, handoff_t: fast.handoff_t, fell_back: fast.fell_back });
                }
            }
            let [median, p99, max] = if diffs.is_empty() { [f64::NAN; 3] } else { percentiles(&diffs, [0.5, 0.99, 1.0]) };
            let mean = |f: &dyn Fn(&Pair) -> f64| rows.iter().map(f).sum::<f64>() / n;
            cells.push(FastPathCell {
                object,
                obstacles: count,
                pairs: rows.len(),
                verdict_agreement: diffs.len() as f64 / n,
                median_final_difference: median,
                p99_final_difference: p99,
                max_final_difference: max,
                handoff_rate: mean(&|r| r.3.handoff_t.is_some() as u8 as f64),
                fallback_rate: mean(&|r| r.3.fell_back as u8 as f64),
                full_model_steps_fast: mean(&|r| r.3.full_steps as f64),
                full_model_steps_full: mean(&|r| r.2.full_steps as f64),
                max_tracking_error: rows.iter().map(|r| r.2.max_tracking_error).fold(0.0, f64::max),
                disagreements,
            });
        }
    }
    Ok(cells)
}

/// The cells as a markdown table, then every disagreement.
pub fn markdown(cells: &[FastPathCell]) -> String {
    let mut s = String::from("| object | obstacles | pairs | verdicts agree | final Δ median (mm) | p99 (mm) | max (mm) | left the full model | came back | full-model steps, fast / full |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for c in cells {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.4} | {:.3} | {:.3} | {:.1} | {:.3} | {:.3} | {:.0} / {:.0} |",
            c.object, c.obstacles, c.pairs, c.verdict_agreement, c.median_final_difference * 1e3, c.p99_final_difference * 1e3, c.max_final_difference * 1e3, c.handoff_rate, c.fallback_rate, c.full_model_steps_fast, c.full_model_steps_full
        );
    }
    let all: Vec<_> = cells.iter().flat_map(|c| c.disagreements.iter().map(move |d| (c, d))).collect();
    let _ = writeln!(s, "\n{} disagreements{}", all.len(), if all.is_empty() { "." } else { ":" });
    for (c, d) in all {
        let v = |v: &Verdict| format!("success {} collision {} landed {} ({})", v.success, v.collision, v.landed, v.end);
        let _ = writeln!(
            s,
            "- {} at {} obstacles, scene {}, action {:?}: full {}; fast {}; left the full model at {}{}",
            c.object,
            c.obstacles,
            d.scene_seed,
            d.action.map(|x| (x * 1e3).round() / 1e3),
            v(&d.full),
            v(&d.fast),
            d.handoff_t.map_or("never".to_string(), |t| format!("{t:.3} s")),
            if d.fell_back { ", came back" } else { "" }
        );
    }
    s
}
