//! `sweep collect`: one tidy row per done cell × evaluation cell, with the paper's number.
use super::spec::*;
use super::status::*;
use crate::config::Config;
use crate::pipeline::settings::{Obstacles, Repr};
use crate::task::failure::Failure;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One row of `sweep collect`: a done cell × one of its evaluation cells (test scenes).
#[derive(Debug, Clone, Serialize)]
pub struct CollectRow {
    pub cell: String,
    /// The policy evaluated: "best" (validated best, at `policy_step`) or "final".
    pub policy: &'static str,
    pub policy_step: u64,
    pub algorithm: &'static str,
    pub representation: &'static str,
    /// Empty for EPR.
    pub grid: Option<usize>,
    pub train_obstacles: String,
    pub train_object: &'static str,
    pub object: &'static str,
    pub obstacles: usize,
    pub seed: u64,
    pub steps: u64,
    pub episodes: usize,
    pub success_rate: f64,
    pub ci95_lo: f64,
    pub ci95_hi: f64,
    pub collision_rate: f64,
    pub mean_reward: f64,
    /// The share of test throws with an action component at the box's edge (empty for cells
    /// evaluated before the column).
    pub at_edge: Option<f64>,
    pub train_wall_s: f64,
    /// First step whose validation success reached 90 % of the last validation success.
    pub steps_to_90pct_of_final: Option<u64>,
    /// The paper's Table I success for this algorithm, representation and evaluation cell (milk
    /// and the unseen objects alike), and the first step whose validation success (training
    /// object and count) reached the paper's milk number for the training count (None for
    /// `mixed`, which the paper's table has no single number for, or if never reached).
    pub paper_success: Option<f64>,
    pub steps_to_paper_milk: Option<u64>,
    pub validation_seed: u64,
    pub test_seed: u64,
    /// Failed test throws per cause (`task::failure`, in its order).
    pub failed_invalid: usize,
    pub failed_arm_hit_obstacle: usize,
    pub failed_hit_obstacle_in_flight: usize,
    pub failed_hit_obstacle_near_basket: usize,
    pub failed_clipped_by_gripper: usize,
    pub failed_bounced_or_rolled_out: usize,
    pub failed_short: usize,
    pub failed_long: usize,
    pub failed_wide: usize,
}

#[derive(Debug, Clone, Deserialize)]
struct PaperRow {
    algorithm: String,
    obstacles: usize,
    object: String,
    representation: String,
    success: f64,
}

/// The paper's Table I (configs/paper/table1.csv): (algorithm, obstacles, object, repr) → success.
pub fn paper_table(path: &Path) -> Result<BTreeMap<(String, usize, String, String), f64>> {
    let mut r = csv::ReaderBuilder::new().comment(Some(b'#')).from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    r.deserialize::<PaperRow>()
        .map(|row| {
            let row = row.with_context(|| format!("malformed row in {}", path.display()))?;
            Ok(((row.algorithm, row.obstacles, row.object, row.representation), row.success))
        })
        .collect()
}

/// One tidy table of every done cell's evaluation, with its training time and learning speed.
pub fn collect(spec: &SweepSpec, paper: &BTreeMap<(String, usize, String, String), f64>) -> Result<Vec<CollectRow>> {
    use crate::pipeline::run_log::{EVAL, EvalRow, PROGRESS, ProgressRow, read_csv};
    let out = Config::locate(&spec.out);
    let mut rows = Vec::new();
    for cell in spec.cells() {
        let dir = out.join(&cell.id);
        if cell_status(spec, &cell, &dir)? != CellStatus::Done {
            continue;
        }
        let repr = if cell.repr == Repr::Pfr { "pfr" } else { "epr" };
        let progress: Vec<ProgressRow> = read_csv(&dir.join(PROGRESS))?;
        let validation: Vec<EvalRow> = read_csv(&dir.join(EVAL))?;
        let last = validation.last().map_or(f64::NAN, |e| e.success_rate);
        let first_reaching = |target: f64| validation.iter().find(|e| e.success_rate >= target).map(|e| e.step);
        let paper_milk = match cell.train_obstacles {
            Obstacles::Fixed(k) => paper.get(&(cell.algo.name().to_string(), k, "milk".to_string(), repr.to_string())).copied(),
            Obstacles::Mixed => None,
        };
        let (policy, policy_step) = match crate::pipeline::best_policy::read_record(&dir)? {
            Some(b) => ("best", b.step),
            None => ("final", validation.last().map_or(cell.steps, |e| e.step)),
        };
        for g in crate::pipeline::run_dir::read_grid_csv(&dir.join(EVALUATION_FILE))? {
            let object = g.object;
            let failed = |cause: Failure| g.failures.get(cause.name()).copied().unwrap_or(0);
            rows.push(CollectRow {
                cell: cell.id.clone(),
                policy,
                policy_step,
                algorithm: cell.algo.name(),
                representation: repr,
                grid: cell.grid,
                train_obstacles: String::from(cell.train_obstacles),
                train_object: cell.object.name(),
                object: object.name(),
                obstacles: g.obstacles,
                seed: cell.seed,
                steps: cell.steps,
                episodes: g.episodes,
                success_rate: g.success_rate,
                ci95_lo: g.ci95[0],
                ci95_hi: g.ci95[1],
                collision_rate: g.collision_rate,
                mean_reward: g.mean_reward,
                at_edge: g.at_edge,
                train_wall_s: progress.last().map_or(f64::NAN, |p| p.wall_s),
                steps_to_90pct_of_final: first_reaching(0.9 * last),
                paper_success: paper.get(&(cell.algo.name().to_string(), g.obstacles, object.name().to_string(), repr.to_string())).copied(),
                steps_to_paper_milk: paper_milk.and_then(first_reaching),
                validation_seed: spec.validation_seed,
                test_seed: spec.test_seed,
                failed_invalid: failed(Failure::Invalid),
                failed_arm_hit_obstacle: failed(Failure::ArmHitObstacle),
                failed_hit_obstacle_in_flight: failed(Failure::HitObstacleInFlight),
                failed_hit_obstacle_near_basket: failed(Failure::HitObstacleNearBasket),
                failed_clipped_by_gripper: failed(Failure::ClippedByGripper),
                failed_bounced_or_rolled_out: failed(Failure::BouncedOrRolledOut),
                failed_short: failed(Failure::Short),
                failed_long: failed(Failure::Long),
                failed_wide: failed(Failure::Wide),
            });
        }
    }
    Ok(rows)
}
