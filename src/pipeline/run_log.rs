//! What a training run writes as it goes: progress.csv, eval.csv and TensorBoard events in tb/.
//! On resume, rows past the checkpoint are dropped first, so the curve continues where the
//! checkpointed run stood.
use super::atomic_file::replace_atomically;
use super::evaluate::EvalSummary;
use crate::report::tensorboard::EventWriter;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressRow {
    pub step: u64,
    pub wall_s: f64,
    pub episodes: u64,
    pub updates: u64,
    pub success_rate: f64,
    pub collision_rate: f64,
    pub mean_reward: f64,
    pub critic_loss: f64,
    pub actor_loss: f64,
    pub ent_coef: f64,
    pub throws_per_s: f64,
    pub updates_per_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    pub step: u64,
    pub wall_s: f64,
    pub episodes: usize,
    pub success_rate: f64,
    pub ci95_lo: f64,
    pub ci95_hi: f64,
    pub collision_rate: f64,
    pub mean_reward: f64,
}

impl EvalRow {
    pub fn new(step: u64, wall_s: f64, e: &EvalSummary) -> Self {
        Self {
            step,
            wall_s,
            episodes: e.episodes,
            success_rate: e.success_rate,
            ci95_lo: e.ci95[0],
            ci95_hi: e.ci95[1],
            collision_rate: e.collision_rate,
            mean_reward: e.mean_reward,
        }
    }
}

pub struct RunLog {
    progress: csv::Writer<File>,
    eval: csv::Writer<File>,
    tb: EventWriter,
}

pub const PROGRESS: &str = "progress.csv";
pub const EVAL: &str = "eval.csv";

impl RunLog {
    /// Opens the logs of `dir` for appending, first keeping only rows with step ≤ `keep_until`.
    pub fn open(dir: &Path, keep_until: u64) -> Result<Self> {
        let progress = append_csv::<ProgressRow>(&dir.join(PROGRESS), keep_until, |r| r.step)?;
        let eval = append_csv::<EvalRow>(&dir.join(EVAL), keep_until, |r| r.step)?;
        Ok(Self { progress, eval, tb: EventWriter::create(&dir.join("tb"))? })
    }

    pub fn progress(&mut self, r: &ProgressRow) -> Result<()> {
        self.progress.serialize(r)?;
        self.progress.flush()?;
        let mut scalars = vec![
            ("train/success_rate", r.success_rate),
            ("train/collision_rate", r.collision_rate),
            ("train/mean_reward", r.mean_reward),
            ("train/critic_loss", r.critic_loss),
            ("train/actor_loss", r.actor_loss),
            ("perf/throws_per_s", r.throws_per_s),
            ("perf/updates_per_s", r.updates_per_s),
        ];
        if r.ent_coef.is_finite() {
            scalars.push(("train/ent_coef", r.ent_coef));
        }
        self.tb.scalars(r.step, &scalars)?;
        self.tb.flush()
    }

    pub fn eval(&mut self, r: &EvalRow) -> Result<()> {
        self.eval.serialize(r)?;
        self.eval.flush()?;
        self.tb.scalars(r.step, &[("eval/success_rate", r.success_rate), ("eval/collision_rate", r.collision_rate), ("eval/mean_reward", r.mean_reward)])?;
        self.tb.flush()
    }
}

pub fn read_csv<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Vec<T>> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    r.deserialize().map(|row| row.with_context(|| format!("malformed row in {}", path.display()))).collect()
}

/// Keeps the rows up to `keep_until` (rewritten through a temporary file), then appends.
fn append_csv<T: Serialize + for<'de> Deserialize<'de>>(path: &PathBuf, keep_until: u64, step: impl Fn(&T) -> u64) -> Result<csv::Writer<File>> {
    let kept: Vec<T> = if path.exists() { read_csv::<T>(path)?.into_iter().filter(|r| step(r) <= keep_until).collect() } else { Vec::new() };
    replace_atomically(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp)?;
        for r in &kept {
            w.serialize(r)?;
        }
        Ok(w.flush()?)
    })?;
    let file = OpenOptions::new().append(true).open(path)?;
    // The header goes with the first row written to an empty file.
    Ok(csv::WriterBuilder::new().has_headers(kept.is_empty()).from_writer(file))
}
