//! Training rates for the sweep plan's wall-time estimate. A cell takes the rate its own kind
//! (algorithm, representation, grid) has shown in started cells (progress logs after step 1000).
//! A PFR kind that has not run yet borrows the measured PFR kind whose update does the closest
//! amount of arithmetic, scaled by the ratio of the two updates' FLOPs: a PFR run is bound by its
//! learner, and its update time follows its products (`bench floor`). The scaled rate is capped at
//! the EPR rate, where the simulator and fixed costs bind. With nothing measured, the defaults.
use super::spec::{Cell, SweepSpec};
use crate::experiments::bench_floor::products_of_one_update;
use crate::learning::hyperparams::Algo;
use crate::pipeline::run_log::{PROGRESS, ProgressRow, read_csv};
use crate::pipeline::settings::Repr;
use crate::pipeline::learner_task::input_spec;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Measured or assumed speeds for the plan's wall-time estimate (environment steps per second
/// with one worker; evaluation throws per second on both cores).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Rates {
    pub epr_steps_per_s: f64,
    pub pfr_steps_per_s: f64,
    pub eval_throws_per_s: f64,
}

impl Default for Rates {
    /// Measured on the 2-core machine: EPR runs 101–112 steps/s (results/runs/*_epr_*), the
    /// SAC-PFR15 run 10 steps/s, evaluation ~260 throws/s on two workers (`bench env`).
    fn default() -> Self {
        Self { epr_steps_per_s: 105.0, pfr_steps_per_s: 10.0, eval_throws_per_s: 260.0 }
    }
}

/// What decides a cell's training speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Kind {
    pub algo: Algo,
    pub pfr: bool,
    pub grid: Option<usize>,
}

impl Kind {
    pub fn of(cell: &Cell) -> Self {
        Self { algo: cell.algo, pfr: cell.repr == Repr::Pfr, grid: cell.grid }
    }
}

/// A cell's training rate and where it came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rate {
    pub steps_per_s: f64,
    pub source: RateSource,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RateSource {
    /// Started cells of the same kind.
    Measured,
    /// A measured PFR kind (this algorithm and grid), scaled by the FLOP ratio.
    Scaled { algo: Algo, grid: Option<usize> },
    /// The defaults (nothing comparable has run).
    Assumed,
}

impl std::fmt::Display for RateSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RateSource::Measured => write!(f, "measured"),
            RateSource::Scaled { algo, grid } => write!(f, "scaled from {}-pfr{}", algo.name(), grid.unwrap_or(0)),
            RateSource::Assumed => write!(f, "assumed"),
        }
    }
}

/// Each kind's training rate (steps/s), and where it came from.
pub struct KindRates {
    measured: BTreeMap<Kind, f64>,
    /// GFLOP of one learner update per PFR kind in the sweep (computed once, when needed).
    gflop: BTreeMap<Kind, f64>,
    assumed: Rates,
}

impl KindRates {
    /// Reads the started cells' progress logs under `out`.
    pub fn measure(cells: &[Cell], out: &Path, assumed: Rates) -> Self {
        let mut sums: BTreeMap<Kind, (f64, usize)> = BTreeMap::new();
        for c in cells {
            let Ok(rows) = read_csv::<ProgressRow>(&out.join(&c.id).join(PROGRESS)) else { continue };
            for r in rows.iter().filter(|r| r.step > 1000 && r.throws_per_s.is_finite()) {
                let e = sums.entry(Kind::of(c)).or_default();
                e.0 += r.throws_per_s;
                e.1 += 1;
            }
        }
        let measured = sums.into_iter().map(|(k, (sum, n))| (k, sum / n as f64)).collect();
        Self { measured, gflop: BTreeMap::new(), assumed }
    }

    /// The cell's rate: its kind's measurement, a FLOP-scaled PFR measurement, or the default.
    pub fn rate(&mut self, spec: &SweepSpec, cell: &Cell) -> Result<Rate> {
        let kind = Kind::of(cell);
        let assumed = |steps_per_s| Rate { steps_per_s, source: RateSource::Assumed };
        if let Some(&r) = self.measured.get(&kind) {
            return Ok(Rate { steps_per_s: r, source: RateSource::Measured });
        }
        if !kind.pfr {
            return Ok(assumed(self.assumed.epr_steps_per_s));
        }
        let references: Vec<(Kind, f64)> = self.measured.iter().filter(|(k, _)| k.pfr).map(|(&k, &r)| (k, r)).collect();
        if references.is_empty() {
            return Ok(assumed(self.assumed.pfr_steps_per_s));
        }
        let own = self.gflop_of(spec, cell)?;
        let mut best: Option<(f64, f64, Kind)> = None; // (|log FLOP ratio|, scaled rate, reference)
        for (k, r) in references {
            let reference_cell = Cell { algo: k.algo, grid: k.grid, ..cell.clone() };
            let theirs = self.gflop_of(spec, &reference_cell)?;
            let distance = (own / theirs).ln().abs();
            if best.is_none_or(|(d, _, _)| distance < d) {
                best = Some((distance, r * theirs / own, k));
            }
        }
        let cap = self.measured.get(&Kind { pfr: false, grid: None, ..kind }).copied().unwrap_or(self.assumed.epr_steps_per_s);
        Ok(best.map_or(assumed(self.assumed.pfr_steps_per_s), |(_, r, k)| Rate {
            steps_per_s: r.min(cap),
            source: RateSource::Scaled { algo: k.algo, grid: k.grid },
        }))
    }

    fn gflop_of(&mut self, spec: &SweepSpec, cell: &Cell) -> Result<f64> {
        let kind = Kind::of(cell);
        if let Some(&g) = self.gflop.get(&kind) {
            return Ok(g);
        }
        let cfg = spec.cell_config(cell)?;
        let input = input_spec(&cfg, cell.repr, cell.train_obstacles)?;
        let g = products_of_one_update(&cfg, input)?.iter().map(|s| s.flops()).sum::<f64>() / 2.0 / 1e9;
        self.gflop.insert(kind, g);
        Ok(g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = r#"{"name": "t", "out": "OUT", "algorithms": ["sac", "td3"], "objects": ["milk"],
        "epr": {"train_obstacles": ["3"], "steps": 200, "seeds": [0]},
        "pfr": {"grids": [10, 15], "train_obstacles": ["mixed"], "steps": 300, "seeds": [0]},
        "evaluation": {"objects": ["milk"], "obstacles": [3], "episodes": 20},
        "validation_seed": 900000000, "test_seed": 800000000}"#;

    #[test]
    fn an_unmeasured_pfr_kind_scales_the_nearest_measured_one_by_flops() {
        let dir = std::env::temp_dir().join(format!("safethrow-rates-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let spec: SweepSpec = serde_json::from_str(&SPEC.replace("OUT", dir.to_str().unwrap())).unwrap();
        let cells = spec.cells();
        let find = |id: &str| cells.iter().find(|c| c.id.starts_with(id)).unwrap().clone();
        let measured = find("sac-pfr10");
        std::fs::create_dir_all(dir.join(&measured.id)).unwrap();
        std::fs::write(
            dir.join(&measured.id).join(PROGRESS),
            "step,wall_s,episodes,invalid,updates,success_rate,collision_rate,mean_reward,critic_loss,actor_loss,ent_coef,throws_per_s,updates_per_s\n500,5,500,0,400,0,0,0,0,0,0,99,90\n1500,15,1500,0,1400,0,0,0,0,0,0,20,19\n",
        )
        .unwrap();
        let mut rates = KindRates::measure(&cells, &dir, Rates::default());
        // Its own kind: the log after step 1000.
        assert_eq!(rates.rate(&spec, &measured).unwrap(), Rate { steps_per_s: 20.0, source: RateSource::Measured });
        let g = |r: &mut KindRates, id: &str| r.gflop_of(&spec, &find(id)).unwrap();
        let (sac10, sac15, td3_10) = (g(&mut rates, "sac-pfr10"), g(&mut rates, "sac-pfr15"), g(&mut rates, "td3-pfr10"));
        assert!(sac15 > 1.5 * sac10 && td3_10 < sac10, "{sac10} {sac15} {td3_10}");
        // A bigger grid is slower, a cheaper algorithm faster, each by its share of arithmetic.
        let r15 = rates.rate(&spec, &find("sac-pfr15")).unwrap();
        assert_eq!(r15.source, RateSource::Scaled { algo: Algo::Sac, grid: Some(10) });
        let r15 = r15.steps_per_s;
        assert!((r15 - 20.0 * sac10 / sac15).abs() < 1e-9, "{r15}");
        let td3 = rates.rate(&spec, &find("td3-pfr10")).unwrap().steps_per_s;
        assert!((td3 - (20.0 * sac10 / td3_10).min(105.0)).abs() < 1e-9 && td3 > 20.0, "{td3}");
        // EPR has no FLOP model: unmeasured, it takes the default.
        assert_eq!(rates.rate(&spec, &find("sac-epr")).unwrap(), Rate { steps_per_s: 105.0, source: RateSource::Assumed });
        let _ = std::fs::remove_dir_all(&dir);
    }
}
