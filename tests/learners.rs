//! The learners on a task with a known optimum, and the properties of their updates.
use safethrow::config::Config;
use safethrow::learning::agent::Agent;
use safethrow::learning::buffer::{ReplayBuffer, Transition};
use safethrow::learning::hyperparams::{Algo, LearnerConfig};
use safethrow::learning::net_spec::InputSpec;
use safethrow::learning::params::polyak;
use safethrow::pipeline::learner_task::{QuadraticBandit, Task};
use safethrow::pipeline::trainer::Trainer;
use std::sync::atomic::AtomicBool;

const OBS: usize = 3;
const ACT: usize = 2;

fn bandit() -> anyhow::Result<Box<dyn Task + Send>> {
    Ok(Box::new(QuadraticBandit::new(OBS, ACT)))
}

fn bandit_config(algo: Algo, steps: u64) -> Config {
    let mut cfg = Config {
        learner: LearnerConfig { algo, hidden: vec![64, 64], learning_rate: 1e-3, batch_size: Some(64), ..Default::default() },
        ..Default::default()
    };
    cfg.train.steps = steps;
    cfg.train.eval_every = 0;
    cfg.train.eval_episodes = 300;
    cfg.train.seed = 5;
    cfg
}

fn train(algo: Algo, steps: u64) -> Trainer {
    let cfg = bandit_config(algo, steps);
    let mut t = Trainer::new(&cfg, InputSpec::Flat { dim: OBS }, ACT, None).unwrap();
    t.run_sync(&bandit, &AtomicBool::new(false)).unwrap();
    t
}

/// What acting with a = 0 (the untrained actor's mean) earns on the evaluation scenes.
fn zero_action_reward() -> f64 {
    let mut task = QuadraticBandit::new(OBS, ACT);
    let mut obs = Vec::new();
    let cfg = Config::default();
    (0..300).map(|j| {
        task.reset(cfg.train.eval_seed + j, &mut obs).unwrap();
        task.step(&[0.0; ACT]).unwrap().reward
    }).sum::<f64>() / 300.0
}

fn assert_solves(algo: Algo) {
    let t = train(algo, 2500);
    let e = t.last_eval.expect("final evaluation");
    let base = zero_action_reward();
    // Optimum 1.0; the untrained policy earns `base` (≈ 0.8). Near-optimal: within 0.02.
    assert!(e.mean_reward > 0.98, "{algo:?}: evaluation reward {} (zero action {base})", e.mean_reward);
    assert!(base < 0.9, "the bandit must not be solved by the zero action ({base})");
}

#[test]
fn sac_solves_the_quadratic_bandit() {
    assert_solves(Algo::Sac);
}

#[test]
fn td3_solves_the_quadratic_bandit() {
    assert_solves(Algo::Td3);
}

#[test]
fn ddpg_solves_the_quadratic_bandit() {
    assert_solves(Algo::Ddpg);
}

fn weights(a: &Agent) -> Vec<f32> {
    a.actor_p.vars.iter().chain(&a.critic_p.vars).flat_map(|v| v.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap()).collect()
}

/// Bitwise equality, reporting the first difference rather than both vectors.
fn assert_same(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    if let Some(i) = (0..a.len()).find(|&i| a[i].to_bits() != b[i].to_bits()) {
        panic!("{what}: first difference at {i}: {} vs {}", a[i], b[i]);
    }
}

#[test]
fn sync_runs_are_bit_for_bit_reproducible() {
    for algo in [Algo::Sac, Algo::Td3] {
        let (a, b) = (train(algo, 300), train(algo, 300));
        assert_same(&weights(&a.agent), &weights(&b.agent), &format!("{algo:?}"));
        assert!(a.agent.updates == 200);
        let c = { let mut cfg = bandit_config(algo, 300); cfg.train.seed = 6; let mut t = Trainer::new(&cfg, InputSpec::Flat { dim: OBS }, ACT, None).unwrap(); t.run_sync(&bandit, &AtomicBool::new(false)).unwrap(); t };
        assert_ne!(weights(&a.agent), weights(&c.agent), "another seed must give other weights");
    }
}

/// A buffer of one-step transitions with varied rewards.
fn terminal_buffer(n: usize) -> ReplayBuffer {
    let mut b = ReplayBuffer::new(n, OBS, ACT).unwrap();
    for i in 0..n {
        let x = i as f32 / n as f32;
        let o = [x, 1.0 - x, 0.5 * x];
        b.push(&Transition { obs: &o, act: &[x - 0.5, 0.3], reward: x * x, next_obs: &o, done: true }).unwrap();
    }
    b
}

#[test]
fn terminal_shortcut_gives_the_same_update_as_the_general_path() {
    for algo in [Algo::Sac, Algo::Td3, Algo::Ddpg] {
        let hp = LearnerConfig { algo, hidden: vec![32, 32], batch_size: Some(16), ..Default::default() };
        let general = LearnerConfig { skip_terminal_targets: false, ..hp.clone() };
        let mut fast = Agent::new(&hp, InputSpec::Flat { dim: OBS }, ACT, 9).unwrap();
        let mut full = Agent::new(&general, InputSpec::Flat { dim: OBS }, ACT, 9).unwrap();
        let batch = terminal_buffer(16).gather(&(0..16).collect::<Vec<_>>()).unwrap();
        assert!(batch.all_terminal);
        for _ in 0..3 {
            let (s1, s2) = (fast.update(&batch).unwrap(), full.update(&batch).unwrap());
            assert_eq!(s1.critic_loss, s2.critic_loss, "{algo:?}");
        }
        assert_same(&weights(&fast), &weights(&full), &format!("{algo:?}"));
    }
}

#[test]
fn polyak_moves_targets_by_tau() {
    let hp = LearnerConfig { algo: Algo::Td3, hidden: vec![8], ..Default::default() };
    let mut a = Agent::new(&hp, InputSpec::Flat { dim: OBS }, ACT, 1).unwrap();
    let before: Vec<f32> = a.critic_target[0].flatten_all().unwrap().to_vec1().unwrap();
    // Move the online weights by +1 everywhere, then average once.
    let shifted = (a.critic_p.vars[0].as_tensor() + 1.0).unwrap();
    a.critic_p.vars[0].set(&shifted).unwrap();
    polyak(&mut a.critic_target, &a.critic_p.live(), a.hp.tau).unwrap();
    let after: Vec<f32> = a.critic_target[0].flatten_all().unwrap().to_vec1().unwrap();
    for (b, t) in before.iter().zip(&after) {
        // target ← (1 − τ)·target + τ·(target + 1) = target + τ.
        assert!((t - b - 0.005).abs() < 1e-6, "{b} → {t}");
    }
}

#[test]
fn entropy_coefficient_falls_when_entropy_is_above_target_and_rises_below() {
    let batch = terminal_buffer(32).gather(&(0..32).collect::<Vec<_>>()).unwrap();
    // A target far below any reachable entropy → α must shrink; far above → α must grow.
    for (target, shrinks) in [(-50.0, true), (50.0, false)] {
        let hp = LearnerConfig { algo: Algo::Sac, hidden: vec![16], target_entropy: Some(target), ..Default::default() };
        let mut a = Agent::new(&hp, InputSpec::Flat { dim: OBS }, ACT, 2).unwrap();
        let before = a.entropy.as_ref().unwrap().alpha().unwrap();
        a.update(&batch).unwrap();
        let after = a.entropy.as_ref().unwrap().alpha().unwrap();
        assert_eq!(after < before, shrinks, "target {target}: α {before} → {after}");
    }
}

#[test]
fn checkpoint_state_round_trips() {
    let batch = terminal_buffer(16).gather(&(0..16).collect::<Vec<_>>()).unwrap();
    let hp = LearnerConfig { algo: Algo::Sac, hidden: vec![16, 16], batch_size: Some(16), ..Default::default() };
    let mut a = Agent::new(&hp, InputSpec::Flat { dim: OBS }, ACT, 3).unwrap();
    a.update(&batch).unwrap();
    let path = std::env::temp_dir().join(format!("safethrow-agent-{}.safetensors", std::process::id()));
    candle_core::safetensors::save(&a.state_tensors().unwrap(), &path).unwrap();
    let mut b = Agent::new(&hp, InputSpec::Flat { dim: OBS }, ACT, 99).unwrap();
    b.load_state(&candle_core::safetensors::load(&path, &candle_core::Device::Cpu).unwrap()).unwrap();
    assert_same(&weights(&a), &weights(&b), "after loading");
    // The next update is identical too: optimizer moments, α and the noise stream came along.
    a.update(&batch).unwrap();
    b.update(&batch).unwrap();
    assert_same(&weights(&a), &weights(&b), "one update later");
    std::fs::remove_file(&path).ok();
}

/// Targets and snapshots stay outside the autograd graph, so nothing from earlier updates is
/// kept alive (a chained graph here once grew a run to 24 GB).
#[test]
fn targets_and_snapshots_hold_no_graph() {
    let batch = terminal_buffer(16).gather(&(0..16).collect::<Vec<_>>()).unwrap();
    for algo in [Algo::Sac, Algo::Td3] {
        let hp = LearnerConfig { algo, hidden: vec![8], batch_size: Some(16), skip_terminal_targets: false, ..Default::default() };
        let mut a = Agent::new(&hp, InputSpec::Flat { dim: OBS }, ACT, 4).unwrap();
        for _ in 0..3 {
            a.update(&batch).unwrap();
        }
        assert!(a.critic_target.iter().all(|t| !t.track_op()), "{algo:?} critic target");
        assert!(a.actor_target.iter().flatten().all(|t| !t.track_op()), "{algo:?} actor target");
        assert!(a.policy().unwrap().params.iter().all(|t| !t.track_op()), "{algo:?} snapshot");
    }
}

#[test]
fn target_smoothing_noise_is_clipped() {
    let hp = LearnerConfig { algo: Algo::Td3, hidden: vec![8], ..Default::default() };
    let mut a = Agent::new(&hp, InputSpec::Flat { dim: OBS }, ACT, 5).unwrap();
    let noise = safethrow::learning::td3::smoothing_noise(&mut a, 5000, 0.2, 0.5).unwrap();
    let v = noise.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    assert!(v.iter().all(|x| x.abs() <= 0.5), "noise beyond the clip");
    // N(0, 0.2²) exceeds 0.5 in 1.2 % of draws: the clip must actually bite, and only there.
    let clipped = v.iter().filter(|x| x.abs() == 0.5).count();
    assert!((40..250).contains(&clipped), "{clipped} of {} draws at the clip", v.len());
}

#[test]
fn the_untrained_actor_starts_near_the_demonstration() {
    // a = 0 is the demonstration kernel; PyTorch-style initialisation keeps the first actions near it.
    let mut task = QuadraticBandit::new(13, 4);
    for algo in [Algo::Sac, Algo::Td3] {
        let hp = LearnerConfig { algo, ..Default::default() };
        let a = Agent::new(&hp, InputSpec::Flat { dim: 13 }, 4, 0).unwrap();
        let policy = a.policy().unwrap();
        let mut obs = Vec::new();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        for s in 0..20 {
            task.reset(s, &mut obs).unwrap();
            let act = policy.act(&obs, 1, safethrow::learning::policy::Explore::Deterministic, &mut rng).unwrap();
            assert!(act.iter().all(|x| x.abs() < 0.25), "{algo:?}: initial action {act:?}");
        }
    }
}

#[test]
fn the_cnn_encoder_runs_for_the_papers_grid_sizes() {
    for side in [10, 15, 20, 30] {
        let input = InputSpec::Grid { side, extra: 7 };
        let hp = LearnerConfig { algo: Algo::Sac, batch_size: Some(4), ..Default::default() };
        let mut a = Agent::new(&hp, input, 4, 1).unwrap();
        let mut b = ReplayBuffer::new(8, input.dim(), 4).unwrap();
        for i in 0..8 {
            let o: Vec<f32> = (0..input.dim()).map(|k| ((k * 7 + i) % 13) as f32 / 13.0 - 0.5).collect();
            b.push(&Transition { obs: &o, act: &[0.1, -0.2, 0.0, 0.3], reward: 0.5, next_obs: &o, done: true }).unwrap();
        }
        let s = a.update(&b.gather(&[0, 1, 2, 3]).unwrap()).unwrap();
        assert!(s.critic_loss.is_finite() && s.actor_loss.unwrap().is_finite(), "grid {side}");
        // conv 3×3 twice: (M − 4)² · 32 features into the 256-unit layer.
        let dense = a.critic_p.names.iter().position(|n| n == "critic.encoder.dense.weight").unwrap();
        assert_eq!(a.critic_p.vars[dense].dims(), &[(side - 4) * (side - 4) * 32, 256]);
    }
}
