//! The best validated policy of a run, kept beside the final one: after every evaluation on the
//! validation scenes, a success rate at least the best so far (ties go to the later policy)
//! makes the current actor and critic the best. They are written to `policy_best.safetensors`
//! and `critic_best.safetensors` with `best.json` (step, success), and carried in the
//! checkpoint, so a resumed run keeps the best of its own past, not of a crashed future.
//! The choice reads validation scenes only; test scenes are read by `eval` afterwards.
use super::policy_file::{save_net, json_tensor, tensor_json};
use super::run_log::{EVAL, EvalRow, read_csv};
use crate::learning::agent::Agent;
use crate::learning::params::Weights;
use anyhow::{Context, Result};
use candle_core::Tensor;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub const BEST_POLICY: &str = "policy_best.safetensors";
pub const BEST_CRITIC: &str = "critic_best.safetensors";
pub const BEST_RECORD: &str = "best.json";

/// Which of a run's policies a command reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PolicyChoice {
    /// The best validated policy (the final one for runs made before best policies were kept).
    #[default]
    Best,
    /// The policy at the run's last step.
    Final,
}

/// Where the best policy came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BestRecord {
    pub step: u64,
    /// Success on the validation scenes.
    pub success_rate: f64,
    pub episodes: usize,
}

/// The best policy so far, in memory.
#[derive(Default)]
pub struct BestPolicy {
    pub record: Option<BestRecord>,
    actor: Weights,
    critic: Weights,
}

impl BestPolicy {
    /// Takes the agent's current networks as the best if `success_rate` is at least the best
    /// so far; says whether it did.
    pub fn offer(&mut self, agent: &Agent, record: BestRecord) -> Result<bool> {
        if self.record.is_some_and(|b| record.success_rate < b.success_rate) {
            return Ok(false);
        }
        *self = Self { record: Some(record), actor: agent.actor_p.snapshot()?, critic: agent.critic_p.snapshot()? };
        Ok(true)
    }

    /// Writes the best policy, critic and record into a run folder (or removes stale ones
    /// when there is no best yet).
    pub fn write(&self, agent: &Agent, dir: &Path) -> Result<()> {
        let Some(record) = self.record else {
            for f in [BEST_POLICY, BEST_CRITIC, BEST_RECORD] {
                let p = dir.join(f);
                if p.exists() {
                    std::fs::remove_file(&p).with_context(|| format!("cannot remove {}", p.display()))?;
                }
            }
            return Ok(());
        };
        save_net(&agent.actor_p.names, &self.actor, &agent.spec, &dir.join(BEST_POLICY))?;
        save_net(&agent.critic_p.names, &self.critic, &agent.spec, &dir.join(BEST_CRITIC))?;
        let text = serde_json::to_string_pretty(&record)? + "\n";
        super::atomic_file::replace_atomically(&dir.join(BEST_RECORD), |tmp| Ok(std::fs::write(tmp, &text)?))
    }

    /// The best's tensors and record under `best.` names, for a checkpoint.
    pub fn insert_into(&self, agent: &Agent, map: &mut HashMap<String, Tensor>) -> Result<()> {
        let Some(record) = self.record else { return Ok(()) };
        for (name, t) in agent.actor_p.names.iter().zip(&self.actor).chain(agent.critic_p.names.iter().zip(&self.critic)) {
            map.insert(format!("best.{name}"), t.clone());
        }
        map.insert("best.record".into(), json_tensor(&record)?);
        Ok(())
    }

    /// The best a checkpoint carries (none for checkpoints from before best policies).
    pub fn from_checkpoint(agent: &Agent, map: &HashMap<String, Tensor>) -> Result<Self> {
        let Some(record) = map.get("best.record") else { return Ok(Self::default()) };
        Ok(Self {
            record: Some(tensor_json(record)?),
            actor: agent.actor_p.take_like(map, "best.")?.into(),
            critic: agent.critic_p.take_like(map, "best.")?.into(),
        })
    }
}

/// The policy (and critic) files a command reads from run folder `dir`, and which it was: the
/// best validated one when asked and kept, else the final one (runs from before best policies
/// were kept have only that).
pub fn chosen_files(dir: &Path, choice: PolicyChoice) -> (PathBuf, PathBuf, PolicyChoice) {
    let final_files = (dir.join(super::trainer::POLICY), dir.join(super::trainer::CRITIC), PolicyChoice::Final);
    if choice == PolicyChoice::Best && dir.join(BEST_POLICY).exists() {
        return (dir.join(BEST_POLICY), dir.join(BEST_CRITIC), PolicyChoice::Best);
    }
    final_files
}

/// The record of a run's best policy, if it kept one.
pub fn read_record(dir: &Path) -> Result<Option<BestRecord>> {
    let path = dir.join(BEST_RECORD);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(Some(crate::config::parse_json(&text, format_args!("{} is corrupt", path.display()))?))
}

/// For a run that kept no best policy: whether its final policy is the one the rule would have
/// kept (its last validation is its best, ties going to the later), from its eval.csv (a run
/// that never validated has only its final policy to offer).
pub fn final_is_best(dir: &Path) -> Result<bool> {
    if !dir.join(EVAL).exists() {
        return Ok(true);
    }
    let rows: Vec<EvalRow> = read_csv(&dir.join(EVAL))?;
    let Some(last) = rows.last() else { return Ok(true) };
    Ok(rows.iter().all(|r| r.success_rate <= last.success_rate))
}
