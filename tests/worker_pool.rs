//! The worker pool's update-to-data bookkeeping: every setting of `max_lead` and
//! `updates_per_step` finishes (a deadlock fails on a timeout rather than hanging CI), and
//! invalid throws owe no update, are never stored and stay out of the training statistics, in
//! the pool and in the one-thread loop alike. One run, through the CLI, makes MuJoCo warn for real.
use safethrow::config::Config;
use safethrow::learning::hyperparams::{Algo, LearnerConfig};
use safethrow::learning::net_spec::InputSpec;
use safethrow::pipeline::learner_task::{QuadraticBandit, StepResult, Task};
use safethrow::pipeline::trainer::Trainer;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

const OBS: usize = 3;
const ACT: usize = 2;

/// The bandit, with every episode whose scene seed is divisible by `invalid_every` scored
/// invalid (as a throw MuJoCo warned on is), if `invalid_every` is non-zero.
struct Flaky {
    bandit: QuadraticBandit,
    invalid_every: u64,
    scene: u64,
}

impl Task for Flaky {
    fn input(&self) -> InputSpec {
        self.bandit.input()
    }
    fn act_dim(&self) -> usize {
        self.bandit.act_dim()
    }
    fn reset(&mut self, scene_seed: u64, obs: &mut Vec<f32>) -> anyhow::Result<()> {
        self.scene = scene_seed;
        self.bandit.reset(scene_seed, obs)
    }
    fn step(&mut self, action: &[f32]) -> anyhow::Result<StepResult> {
        let mut r = self.bandit.step(action)?;
        if self.invalid_every > 0 && self.scene.is_multiple_of(self.invalid_every) {
            // An invalid throw's score means nothing: make it one that would show if counted.
            r = StepResult { reward: 1.0, success: true, collision: true, valid: false, failure: None };
        }
        Ok(r)
    }
}

fn config(steps: u64, updates_per_step: f64, max_lead: u64) -> Config {
    let mut cfg = Config {
        learner: LearnerConfig { algo: Algo::Td3, hidden: vec![16, 16], batch_size: Some(16), updates_per_step, ..Default::default() },
        ..Default::default()
    };
    cfg.train.steps = steps;
    cfg.train.max_lead = max_lead;
    cfg.train.eval_every = 0;
    cfg.train.eval_episodes = 10;
    cfg.train.seed = 3;
    cfg
}

/// Runs the pool (2 workers) or the one-thread loop; fails, instead of hanging, after 60 s.
fn run(cfg: Config, invalid_every: u64, pool: bool) -> Trainer {
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::channel();
    let flag = stop.clone();
    std::thread::spawn(move || {
        let make = move || -> anyhow::Result<Box<dyn Task + Send>> {
            Ok(Box::new(Flaky { bandit: QuadraticBandit::new(OBS, ACT), invalid_every, scene: 0 }))
        };
        let mut t = Trainer::new(&cfg, InputSpec::Flat { dim: OBS }, ACT, None).unwrap();
        if pool { t.run_workers(&make, 2, &flag).unwrap() } else { t.run_sync(&make, &flag).unwrap() }
        let _ = tx.send(t);
    });
    match rx.recv_timeout(Duration::from_secs(60)) {
        Ok(t) => t,
        Err(_) => {
            stop.store(true, Ordering::Relaxed);
            panic!("the run did not finish within 60 s: the pool deadlocked");
        }
    }
}

fn assert_finished(t: &Trainer, what: &str) {
    assert_eq!(t.env_steps, t.cfg.train.steps, "{what}: steps");
    let valid = t.env_steps - t.invalid;
    assert_eq!(t.agent.updates, t.target_updates(valid), "{what}: the update-to-data ratio holds");
    assert_eq!(t.buffer.added, valid, "{what}: only valid throws are stored");
}

#[test]
fn a_pool_with_no_lead_finishes() {
    let t = run(config(300, 1.0, 0), 0, true);
    assert_finished(&t, "max_lead 0");
    assert_eq!(t.agent.updates, 200);
}

#[test]
fn a_pool_with_half_an_update_per_step_and_a_lead_of_one_finishes() {
    let t = run(config(300, 0.5, 1), 0, true);
    assert_finished(&t, "UTD 0.5, max_lead 1");
    assert_eq!(t.agent.updates, 100);
}

#[test]
fn a_pool_with_several_updates_per_step_finishes() {
    let t = run(config(200, 3.0, 0), 0, true);
    assert_finished(&t, "UTD 3, max_lead 0");
    assert_eq!(t.agent.updates, 300);
}

#[test]
fn invalid_throws_owe_no_update_and_are_never_stored() {
    for pool in [false, true] {
        for lead in [0, 8] {
            let what = format!("pool {pool}, max_lead {lead}");
            let t = run(config(400, 1.0, lead), 3, pool);
            assert!(t.invalid > 50 && t.invalid < 250, "{what}: {} invalid of 400", t.invalid);
            assert_finished(&t, &what);
            assert!(t.agent.updates < 300, "{what}: {} updates: invalid throws owed some", t.agent.updates);
        }
    }
}

/// Through the CLI, on a scene whose actuators diverge (a copy of mjcf/ with enormous, unlimited
/// gains: every throw makes MuJoCo warn): no update, no stored throw, and progress.csv says so.
#[test]
fn a_run_where_mujoco_warns_counts_the_throws_apart() {
    let root = std::env::temp_dir().join(format!("safethrow-warn-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let mjcf = root.join("mjcf");
    copy_dir(&Config::locate(std::path::Path::new("mjcf")), &mjcf);
    let robot = mjcf.join("dual_ur5e.xml");
    let xml = std::fs::read_to_string(&robot).unwrap();
    let diverging = xml.replace(r#"actuatorfrcrange="-150 150""#, r#"actuatorfrcrange="-1e12 1e12""#).replace(r#"kp="5000""#, r#"kp="1e11""#);
    assert_ne!(xml, diverging, "the robot's gains were not found");
    std::fs::write(&robot, diverging).unwrap();
    let cfg = root.join("config.json");
    let demo = Config::locate(std::path::Path::new("configs/demos/throw_demo.csv"));
    let text = serde_json::json!({"mjcf_dir": mjcf, "demo_file": demo, "learner": {"hidden": [16, 16], "batch_size": 16},
        "train": {"eval_episodes": 4, "eval_every": 0, "log_every": 60}});
    std::fs::write(&cfg, text.to_string()).unwrap();
    let run = root.join("run");
    for mode in ["--sync", "--workers=1"] {
        let _ = std::fs::remove_dir_all(&run);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_safethrow"))
            .args(["--config", cfg.to_str().unwrap(), "train", "--steps", "120", "--out", run.to_str().unwrap(), mode])
            .output()
            .unwrap();
        assert!(out.status.success(), "{mode}: {}", String::from_utf8_lossy(&out.stderr));
        let mut r = csv::Reader::from_path(run.join("progress.csv")).unwrap();
        let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
        let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no {name} column in {header:?}"));
        let last = r.records().last().unwrap().unwrap();
        assert_eq!(&last[col("step")], "120", "{mode}");
        assert_eq!(&last[col("invalid")], "120", "{mode}: every throw warned");
        assert_eq!(&last[col("updates")], "0", "{mode}: invalid throws owe no update");
        assert_eq!(&last[col("success_rate")], "NaN", "{mode}: no valid throw to take a rate over");
    }
    let _ = std::fs::remove_dir_all(&root);
}

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() { copy_dir(&e.path(), &target) } else { std::fs::copy(e.path(), target).unwrap(); }
    }
}
