//! Throw or hand over (the paper's framing): the robot throws when its critic values the policy's
//! action at least a threshold, and hands the object over otherwise. How well the value
//! separates succeeding from failing throws is an ROC over the threshold; the threshold is chosen
//! on validation scenes for a stated recall of the throws that would succeed, and applied to test
//! scenes; the CEM oracle says, scene by scene, whether any safe throw existed.
use super::oracle::{OracleSettings, solve};
use crate::pipeline::parallel::map_with_envs;
use crate::pipeline::evaluate::Episode;
use crate::pipeline::best_policy::PolicyChoice;
use crate::pipeline::run_dir::{Conditions, evaluate_grid, read_run_config};
use crate::task::objects::ObjectKind;
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::Path;

/// One judged throw: the critic's value of the chosen action and whether the throw succeeded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Judged {
    pub value: f32,
    pub success: bool,
}

pub fn judged(throws: &[Episode]) -> Result<Vec<Judged>> {
    throws
        .iter()
        .map(|e| Ok(Judged { value: e.value.context("a throw without the critic's value")?, success: e.result.valid && e.result.success }))
        .collect()
}

/// One point of the ROC: throwing whenever the value is ≥ `threshold` keeps `tpr` of the
/// succeeding throws and lets through `fpr` of the failing ones.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RocPoint {
    pub threshold: f32,
    pub tpr: f64,
    pub fpr: f64,
}

/// The ROC from "throw nothing" (first point, threshold +∞) to "throw everything", one point per
/// distinct value.
pub fn roc(j: &[Judged]) -> Vec<RocPoint> {
    let mut sorted = j.to_vec();
    sorted.sort_by(|a, b| b.value.total_cmp(&a.value));
    let pos = j.iter().filter(|x| x.success).count().max(1) as f64;
    let neg = j.iter().filter(|x| !x.success).count().max(1) as f64;
    let mut out = vec![RocPoint { threshold: f32::INFINITY, tpr: 0.0, fpr: 0.0 }];
    let (mut tp, mut fp) = (0usize, 0usize);
    for (i, x) in sorted.iter().enumerate() {
        if x.success { tp += 1 } else { fp += 1 }
        // Ties cross the threshold together: one point after the last of them.
        if sorted.get(i + 1).is_none_or(|next| next.value != x.value) {
            out.push(RocPoint { threshold: x.value, tpr: tp as f64 / pos, fpr: fp as f64 / neg });
        }
    }
    out
}

/// The area under the ROC: the chance that a succeeding throw is valued above a failing one
/// (ties count half); None without both kinds.
pub fn auc(j: &[Judged]) -> Option<f64> {
    let (p, n) = (j.iter().filter(|x| x.success).count(), j.iter().filter(|x| !x.success).count());
    if p == 0 || n == 0 {
        return None;
    }
    let pts = roc(j);
    Some(pts.windows(2).map(|w| (w[1].fpr - w[0].fpr) * (w[1].tpr + w[0].tpr) / 2.0).sum())
}

/// The highest threshold that still throws at least `recall` of the succeeding throws.
pub fn threshold_for_recall(j: &[Judged], recall: f64) -> Result<f32> {
    if !(0.0..=1.0).contains(&recall) {
        bail!("--recall must lie in [0, 1], got {recall}");
    }
    if !j.iter().any(|x| x.success) {
        bail!("no validation throw succeeded, so no threshold has a recall");
    }
    Ok(roc(j).into_iter().find(|p| p.tpr >= recall).map_or(f32::NEG_INFINITY, |p| p.threshold))
}

/// What a threshold does to a set of throws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Decision {
    pub episodes: usize,
    pub handover_rate: f64,
    /// Success among the throws made.
    pub success_when_thrown: f64,
    /// Successful throws over all scenes (a hand-over is not a throw).
    pub success_overall: f64,
    /// Share of the throws that would have succeeded which were made.
    pub recall: f64,
    /// Share of all scenes where a throw was made and failed.
    pub failed_throws: f64,
}

pub fn decide(j: &[Judged], threshold: f32) -> Decision {
    let n = j.len().max(1) as f64;
    let thrown: Vec<&Judged> = j.iter().filter(|x| x.value >= threshold).collect();
    let ok = thrown.iter().filter(|x| x.success).count();
    let would = j.iter().filter(|x| x.success).count();
    Decision {
        episodes: j.len(),
        handover_rate: 1.0 - thrown.len() as f64 / n,
        success_when_thrown: if thrown.is_empty() { 0.0 } else { ok as f64 / thrown.len() as f64 },
        success_overall: ok as f64 / n,
        recall: if would == 0 { 0.0 } else { ok as f64 / would as f64 },
        failed_throws: (thrown.len() - ok) as f64 / n,
    }
}

/// The oracle beside the decision, on the first test scenes: whether any safe throw existed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OracleCheck {
    pub scenes: usize,
    pub budget: usize,
    /// Share of scenes the oracle solved; 1 − this is the hand-over rate of a perfect judge.
    pub solvable: f64,
    /// Of the scenes handed over, the share the oracle could not solve either.
    pub handed_over_unsolvable: Option<f64>,
    /// Of the failed throws made, the share the oracle could solve (a better throw existed).
    pub failed_throws_solvable: Option<f64>,
}

fn share(of: impl Iterator<Item = bool>) -> Option<f64> {
    let v: Vec<bool> = of.collect();
    (!v.is_empty()).then(|| v.iter().filter(|b| **b).count() as f64 / v.len() as f64)
}

pub fn oracle_check(j: &[Judged], threshold: f32, solvable: &[bool], budget: usize) -> OracleCheck {
    let pairs: Vec<(&Judged, bool)> = j.iter().zip(solvable.iter().copied()).collect();
    OracleCheck {
        scenes: pairs.len(),
        budget,
        solvable: share(pairs.iter().map(|(_, s)| *s)).unwrap_or(0.0),
        handed_over_unsolvable: share(pairs.iter().filter(|(x, _)| x.value < threshold).map(|(_, s)| !*s)),
        failed_throws_solvable: share(pairs.iter().filter(|(x, _)| x.value >= threshold && !x.success).map(|(_, s)| *s)),
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct HandoverCell {
    pub object: ObjectKind,
    pub obstacles: usize,
    pub recall_target: f64,
    pub threshold: f32,
    pub validation_seed: u64,
    pub validation_auc: Option<f64>,
    pub validation: Decision,
    pub test_seed: u64,
    pub test_auc: Option<f64>,
    pub test: Decision,
    pub oracle: Option<OracleCheck>,
    /// The validation ROC (what the threshold was read from).
    #[serde(skip)]
    pub validation_roc: Vec<RocPoint>,
}

pub struct HandoverPlan<'a> {
    pub run: &'a Path,
    pub cells: Vec<(ObjectKind, usize)>,
    pub validation_episodes: usize,
    pub validation_seed: u64,
    pub test_episodes: usize,
    pub test_seed: u64,
    pub recall: f64,
    pub workers: usize,
    /// Oracle scenes (the first test scenes) and search budget; 0 scenes skips the oracle.
    pub oracle_scenes: usize,
    pub oracle_budget: usize,
}

pub fn run_handover(plan: &HandoverPlan) -> Result<Vec<HandoverCell>> {
    let cfg = read_run_config(plan.run)?;
    let mut out = Vec::new();
    for &(object, k) in &plan.cells {
        let cell = [(object, k)];
        let eval = |episodes, seed| -> Result<Vec<Judged>> {
            let grid = evaluate_grid(plan.run, &cell, episodes, seed, plan.workers, false, &Conditions::default(), true, PolicyChoice::Best)?;
            judged(&grid[0].throws)
        };
        let val = eval(plan.validation_episodes, plan.validation_seed)?;
        let test = eval(plan.test_episodes, plan.test_seed)?;
        let threshold = threshold_for_recall(&val, plan.recall).with_context(|| format!("{} with {k} obstacles", object.name()))?;
        let oracle = if plan.oracle_scenes > 0 {
            let settings = OracleSettings { budget: plan.oracle_budget, ..OracleSettings::default() };
            let n = plan.oracle_scenes.min(plan.test_episodes);
            let solvable = map_with_envs(&cfg, plan.workers, n, |env, i| {
                let seed = plan.test_seed + i as u64;
                env.reset(seed, object, k)?;
                let scene = env.scene()?.clone();
                Ok(solve(env, object, &scene, settings, seed)?.solvable)
            })?;
            Some(oracle_check(&test[..n], threshold, &solvable, plan.oracle_budget))
        } else {
            None
        };
        out.push(HandoverCell {
            object,
            obstacles: k,
            recall_target: plan.recall,
            threshold,
            validation_seed: plan.validation_seed,
            validation_auc: auc(&val),
            validation: decide(&val, threshold),
            test_seed: plan.test_seed,
            test_auc: auc(&test),
            test: decide(&test, threshold),
            oracle,
            validation_roc: roc(&val),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn j(pairs: &[(f32, bool)]) -> Vec<Judged> {
        pairs.iter().map(|&(value, success)| Judged { value, success }).collect()
    }

    #[test]
    fn a_separating_value_has_auc_one_and_a_clean_threshold() {
        let x = j(&[(0.9, true), (0.8, true), (0.7, true), (0.3, false), (0.1, false)]);
        assert_eq!(auc(&x), Some(1.0));
        let t = threshold_for_recall(&x, 1.0).unwrap();
        assert_eq!(t, 0.7);
        let d = decide(&x, t);
        assert_eq!((d.handover_rate, d.success_when_thrown, d.recall, d.failed_throws), (0.4, 1.0, 1.0, 0.0));
    }

    #[test]
    fn ranking_counts_pairs_and_ties_half() {
        // Successes 0.6, 0.4; failures 0.5, 0.4: pairs (0.6>0.5, 0.6>0.4, 0.4<0.5, 0.4=0.4) → 2.5/4.
        let x = j(&[(0.6, true), (0.4, true), (0.5, false), (0.4, false)]);
        assert!((auc(&x).unwrap() - 0.625).abs() < 1e-12);
        // Recall ½ needs only the top throw; recall 1 needs the tie at 0.4 thrown as well.
        assert_eq!(threshold_for_recall(&x, 0.5).unwrap(), 0.6);
        assert_eq!(threshold_for_recall(&x, 1.0).unwrap(), 0.4);
        let pts = roc(&x);
        assert_eq!(pts.first().map(|p| (p.tpr, p.fpr)), Some((0.0, 0.0)));
        assert_eq!(pts.last().map(|p| (p.tpr, p.fpr)), Some((1.0, 1.0)));
    }

    #[test]
    fn the_oracle_check_reads_the_right_scenes() {
        let x = j(&[(0.9, true), (0.8, false), (0.2, false), (0.1, true)]);
        let c = oracle_check(&x, 0.5, &[true, true, false, true], 100);
        assert_eq!(c.solvable, 0.75);
        // Handed over: scenes 3 (unsolvable) and 4 (solvable) → ½; failed throw: scene 2 (solvable).
        assert_eq!((c.handed_over_unsolvable, c.failed_throws_solvable), (Some(0.5), Some(1.0)));
    }

    #[test]
    fn bad_recalls_and_hopeless_validation_are_refused() {
        assert!(threshold_for_recall(&j(&[(0.1, true)]), 1.5).unwrap_err().to_string().contains("--recall"));
        assert!(threshold_for_recall(&j(&[(0.1, false)]), 0.9).unwrap_err().to_string().contains("no validation throw"));
    }
}
