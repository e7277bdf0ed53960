//! Runs keep their best validated policy: the rule (best validation success, ties to the later),
//! that the kept policy is the run's policy at that step, that a resumed run keeps the same one,
//! that `eval` uses it unless told `--policy final`, and that choosing it reads validation scenes
//! only.
use safethrow::config::Config;
use safethrow::learning::net_spec::InputSpec;
use safethrow::pipeline::learner_task::{QuadraticBandit, StepResult, Task};
use safethrow::pipeline::trainer::Trainer;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};

fn ok(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_safethrow")).args(args).output().expect("binary runs");
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("safethrow-best-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A tiny EPR TD3 run validated every 20 steps (TD3's deterministic actor moves its validation
/// success about from one check to the next).
fn run(out: &Path, steps: u64, resume: bool) {
    let cfg = out.with_extension("json");
    std::fs::write(
        &cfg,
        r#"{"learner": {"algo": "td3", "hidden": [32, 32], "batch_size": 32, "learning_rate": 0.003}, "train": {"eval_episodes": 20, "eval_every": 20, "checkpoint_every": 70, "log_every": 50}}"#,
    )
    .unwrap();
    let o = out.to_str().unwrap();
    let s = steps.to_string();
    if resume {
        ok(&["train", "--resume", o, "--steps", &s]);
    } else {
        ok(&["--config", cfg.to_str().unwrap(), "train", "--steps", &s, "--sync", "--seed", "5", "--out", o]);
    }
}

fn best_json(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("best.json")).unwrap()).unwrap()
}

/// (step, success) of every validation in eval.csv.
fn validations(out: &Path) -> Vec<(u64, f64)> {
    let mut r = csv::Reader::from_path(out.join("eval.csv")).unwrap();
    r.records().map(|rec| rec.unwrap()).map(|rec| (rec[0].parse().unwrap(), rec[3].parse().unwrap())).collect()
}

#[test]
fn the_kept_policy_is_the_runs_policy_at_its_best_validation() {
    let out = dir("rule");
    run(&out, 200, false);
    let v = validations(&out);
    assert_eq!(v.len(), 10, "a validation every 20 steps: {v:?}");
    let top = v.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
    let expected = v.iter().rev().find(|x| x.1 == top).unwrap().0;
    let best = best_json(&out);
    assert_eq!(best["step"].as_u64().unwrap(), expected, "best validation, ties to the later: {v:?}");
    assert_eq!(best["success_rate"].as_f64().unwrap(), top);
    // The same --sync run stopped at that step ends with that policy, bit for bit.
    let short = dir("rule-short");
    run(&short, expected, false);
    let kept = std::fs::read(out.join("policy_best.safetensors")).unwrap();
    assert_eq!(kept, std::fs::read(short.join("policy.safetensors")).unwrap(), "policy_best is not the policy of step {expected}");
    assert_eq!(std::fs::read(out.join("critic_best.safetensors")).unwrap(), std::fs::read(short.join("critic.safetensors")).unwrap());

    // eval reads the best unless told otherwise, and says which.
    let o = out.to_str().unwrap();
    let best_eval: serde_json::Value = serde_json::from_str(&ok(&["eval", "--run", o, "--obstacles", "0", "--objects", "milk", "--episodes", "20", "--json"])).unwrap();
    assert_eq!(best_eval["policy"], "best");
    assert_eq!(best_eval["best"]["step"].as_u64().unwrap(), expected);
    let final_eval: serde_json::Value = serde_json::from_str(&ok(&["eval", "--run", o, "--obstacles", "0", "--objects", "milk", "--episodes", "20", "--policy", "final", "--json"])).unwrap();
    assert_eq!(final_eval["policy"], "final");
    // Evaluated on the validation scenes, the kept policy scores what it scored when kept.
    assert_eq!(best_eval["cells"][0]["success_rate"].as_f64().unwrap(), top);
    std::fs::remove_dir_all(&out).ok();
    std::fs::remove_dir_all(&short).ok();
}

#[test]
fn a_resumed_run_keeps_the_same_best_policy() {
    let (whole, split) = (dir("whole"), dir("split"));
    run(&whole, 200, false);
    // Stopped at 140, which is both a validation and a checkpoint step, so the split run
    // validates at the same steps as the whole one; this run's validation peaks at 140 and
    // later validations score lower, so only a restored best gives the same answer.
    run(&split, 140, false);
    // A best written after the checkpoint (a crash) is replaced by the checkpoint's on resume.
    std::fs::write(split.join("best.json"), r#"{"step": 999, "success_rate": 1.0, "episodes": 20}"#).unwrap();
    run(&split, 200, true);
    assert_eq!(best_json(&whole)["step"], 140, "the premise: this run's best is at 140");
    assert_eq!(best_json(&whole), best_json(&split));
    assert_eq!(std::fs::read(whole.join("policy_best.safetensors")).unwrap(), std::fs::read(split.join("policy_best.safetensors")).unwrap());
    std::fs::remove_dir_all(&whole).ok();
    std::fs::remove_dir_all(&split).ok();
}

/// The bandit, recording every scene it is reset to.
struct Recording {
    inner: QuadraticBandit,
    seen: Arc<Mutex<Vec<u64>>>,
}

impl Task for Recording {
    fn input(&self) -> InputSpec {
        self.inner.input()
    }
    fn act_dim(&self) -> usize {
        self.inner.act_dim()
    }
    fn reset(&mut self, scene_seed: u64, obs: &mut Vec<f32>) -> anyhow::Result<()> {
        self.seen.lock().unwrap().push(scene_seed);
        self.inner.reset(scene_seed, obs)
    }
    fn step(&mut self, action: &[f32]) -> anyhow::Result<StepResult> {
        self.inner.step(action)
    }
}

#[test]
fn choosing_the_best_policy_reads_no_test_scene() {
    // A sweep's scenes: validation from 900,000,000, test from 700,000,000 (500 of them).
    let (validation, test, test_episodes) = (900_000_000u64, 700_000_000u64, 500u64);
    let mut cfg = Config::default();
    cfg.learner.hidden = vec![16, 16];
    cfg.learner.batch_size = Some(16);
    cfg.train.steps = 300;
    cfg.train.eval_every = 50;
    cfg.train.eval_episodes = 30;
    cfg.train.eval_seed = validation;
    cfg.train.sync = true;
    let out = dir("held-out");
    std::fs::create_dir_all(&out).unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let make = || -> anyhow::Result<Box<dyn Task + Send>> { Ok(Box::new(Recording { inner: QuadraticBandit::new(3, 2), seen: seen.clone() })) };
    let mut t = Trainer::new(&cfg, InputSpec::Flat { dim: 3 }, 2, Some(&out)).unwrap();
    t.run_sync(&make, &std::sync::atomic::AtomicBool::new(false)).unwrap();
    let record = t.best.record.expect("a best policy was kept");
    assert!(record.step > 0 && record.step <= 300);
    let seen = seen.lock().unwrap();
    let evaluated: Vec<u64> = seen.iter().copied().filter(|s| (validation..validation + 30).contains(s)).collect();
    assert_eq!(evaluated.len(), 6 * 30, "six validations of 30 scenes");
    assert!(seen.iter().all(|s| !(test..test + test_episodes).contains(s)), "a test scene was read while training and choosing");
    std::fs::remove_dir_all(&out).ok();
}
