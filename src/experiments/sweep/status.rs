//! A cell's status from its folder (pending, training, done, stale) and the sweep's plan with
//! estimated wall times.
use super::rates::{KindRates, Rate, Rates};
use super::spec::*;
use crate::config::Config;
use anyhow::{Context, Result, ensure};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a cell's folder shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "status")]
pub enum CellStatus {
    Pending,
    /// Started, with a checkpoint at this step.
    Training { step: u64 },
    Done,
    /// Its folder was made with other settings (hash recorded, hash now).
    Stale { recorded: String, now: String },
    /// Done before runs kept their best validated policy, and its validation success peaked
    /// before its last evaluation: what it reports is not the best policy's, so it is refused
    /// like a stale cell.
    BestNotKept,
}

/// The record a cell folder keeps of how it was started.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellRecord {
    pub id: String,
    pub hash: String,
    pub commit: String,
}

pub fn cell_status(spec: &SweepSpec, cell: &Cell, dir: &Path) -> Result<CellStatus> {
    let record = dir.join(CELL_FILE);
    if !record.exists() {
        return Ok(CellStatus::Pending);
    }
    let text = std::fs::read_to_string(&record).with_context(|| format!("cannot read {}", record.display()))?;
    let r: CellRecord = crate::config::parse_json(&text, format_args!("{} is corrupt", record.display()))?;
    ensure!(r.id == cell.id, "{} belongs to cell '{}', not '{}': a foreign folder", record.display(), r.id, cell.id);
    let now = spec.cell_hash(cell)?;
    if r.hash != now {
        return Ok(CellStatus::Stale { recorded: r.hash, now });
    }
    if dir.join(EVALUATION_FILE).exists() {
        use crate::pipeline::best_policy::{BEST_POLICY, final_is_best};
        if !dir.join(BEST_POLICY).exists() && !final_is_best(dir)? {
            return Ok(CellStatus::BestNotKept);
        }
        return Ok(CellStatus::Done);
    }
    if dir.join(crate::pipeline::trainer::CHECKPOINT).exists() {
        let rows: Vec<crate::pipeline::run_log::ProgressRow> = crate::pipeline::run_log::read_csv(&dir.join(crate::pipeline::run_log::PROGRESS))?;
        return Ok(CellStatus::Training { step: rows.last().map_or(0, |r| r.step) });
    }
    Ok(CellStatus::Pending)
}

#[derive(Debug, Clone, Serialize)]
pub struct PlannedCell {
    pub cell: Cell,
    pub folder: PathBuf,
    pub status: CellStatus,
    pub estimated_s: f64,
    /// The training rate behind `estimated_s` (None for a done cell).
    pub rate: Option<Rate>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    pub name: String,
    pub out: PathBuf,
    pub validation_seed: u64,
    pub test_seed: u64,
    pub cells: Vec<PlannedCell>,
    pub rates: Rates,
    /// Estimated wall time of what is left (s).
    pub remaining_s: f64,
}

/// The plan; a cell's training time uses the rate of its kind (`rates`: measured where a
/// cell of that kind has run, else scaled from a measured PFR kind, else `rates`).
pub fn plan(spec: &SweepSpec, rates: Rates) -> Result<Plan> {
    let out = Config::locate(&spec.out);
    let all = spec.cells();
    let mut kind_rates = KindRates::measure(&all, &out, rates);
    let mut cells = Vec::new();
    for cell in all {
        let folder = out.join(&cell.id);
        let status = cell_status(spec, &cell, &folder)?;
        let rate = if status == CellStatus::Done { None } else { Some(kind_rates.rate(spec, &cell)?) };
        let done_steps = match status {
            CellStatus::Training { step } => step,
            CellStatus::Done => cell.steps,
            _ => 0,
        };
        let eval_s = if status == CellStatus::Done { 0.0 } else { (cell.evaluation.len() * spec.evaluation.episodes) as f64 / rates.eval_throws_per_s };
        let estimated_s = rate.map_or(0.0, |r| cell.steps.saturating_sub(done_steps) as f64 / r.steps_per_s) + eval_s;
        cells.push(PlannedCell { cell, folder, status, estimated_s, rate });
    }
    // An empty f64 sum is −0.0, which prints as "-0.0 h"; adding 0.0 makes it 0.0.
    let remaining_s = cells.iter().filter(|c| !matches!(c.status, CellStatus::Stale { .. })).map(|c| c.estimated_s).sum::<f64>() + 0.0;
    Ok(Plan { name: spec.name.clone(), out, validation_seed: spec.validation_seed, test_seed: spec.test_seed, cells, rates, remaining_s })
}
