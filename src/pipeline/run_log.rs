//! What a training run writes as it goes: progress.csv, eval.csv and TensorBoard events in tb/.
//! On resume, rows past the checkpoint are dropped first, so the curve continues where the
//! checkpointed run stood.
use super::atomic_file::replace_atomically;
use super::evaluate::EvalSummary;
use crate::pipeline::tensorboard::EventWriter;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ProgressRow {
    pub step: u64,
    pub wall_s: f64,
    pub episodes: u64,
    /// Episodes so far that MuJoCo could not score (warned); the rates below leave them out.
    /// (Absent from logs written before it existed.)
    #[serde(default)]
    pub invalid: u64,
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

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    pub step: u64,
    pub wall_s: f64,
    pub episodes: usize,
    pub success_rate: f64,
    pub ci95_lo: f64,
    pub ci95_hi: f64,
    pub collision_rate: f64,
    pub mean_reward: f64,
    /// Share of throws with an action component at |a| ≥ 0.999, and the mean |pre-tanh| (rows
    /// written before these columns existed read as NaN).
    #[serde(default = "nan")]
    pub at_edge: f64,
    #[serde(default = "nan")]
    pub mean_abs_pre_tanh: f64,
}

fn nan() -> f64 {
    f64::NAN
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
            at_edge: e.at_edge,
            mean_abs_pre_tanh: e.mean_abs_pre_tanh,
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
        self.tb.scalars(r.step, &[("eval/success_rate", r.success_rate), ("eval/collision_rate", r.collision_rate), ("eval/mean_reward", r.mean_reward), ("eval/at_edge", r.at_edge), ("eval/mean_abs_pre_tanh", r.mean_abs_pre_tanh)])?;
        self.tb.flush()
    }
}

pub fn read_csv<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Vec<T>> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    r.deserialize().map(|row| row.with_context(|| format!("malformed row in {}", path.display()))).collect()
}

/// Keeps the rows up to `keep_until` (rewritten, with the header, through a temporary file),
/// then appends. The header is written even with no row yet, so the file always parses.
fn append_csv<T: Serialize + Default + for<'de> Deserialize<'de>>(path: &PathBuf, keep_until: u64, step: impl Fn(&T) -> u64) -> Result<csv::Writer<File>> {
    let kept: Vec<T> = if path.exists() { read_csv::<T>(path)?.into_iter().filter(|r| step(r) <= keep_until).collect() } else { Vec::new() };
    replace_atomically(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp)?;
        if kept.is_empty() {
            w.write_record(header_of::<T>()?)?;
        }
        for r in &kept {
            w.serialize(r)?;
        }
        Ok(w.flush()?)
    })?;
    let file = OpenOptions::new().append(true).open(path)?;
    Ok(csv::WriterBuilder::new().has_headers(false).from_writer(file))
}

/// The CSV header serde writes for `T`, taken from a serialized default row.
fn header_of<T: Serialize + Default>() -> Result<Vec<String>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(T::default())?;
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("CSV header: {e}"))?;
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    Ok(r.headers()?.iter().map(str::to_string).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresh_logs_have_their_headers_before_any_row() {
        let dir = std::env::temp_dir().join(format!("safethrow-runlog-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let log = RunLog::open(&dir, 0).unwrap();
        let eval = std::fs::read_to_string(dir.join(EVAL)).unwrap();
        assert_eq!(eval, "step,wall_s,episodes,success_rate,ci95_lo,ci95_hi,collision_rate,mean_reward,at_edge,mean_abs_pre_tanh\n");
        let progress = std::fs::read_to_string(dir.join(PROGRESS)).unwrap();
        assert!(progress.starts_with("step,wall_s,episodes,invalid,updates,"), "{progress}");
        assert!(read_csv::<EvalRow>(&dir.join(EVAL)).unwrap().is_empty());
        drop(log);
        // Reopened (a resume), the header is not written twice and rows append under it.
        let mut log = RunLog::open(&dir, 0).unwrap();
        log.eval(&EvalRow { step: 5, ..Default::default() }).unwrap();
        let rows = read_csv::<EvalRow>(&dir.join(EVAL)).unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].step, 5);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
