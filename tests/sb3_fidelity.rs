//! Our SAC and TD3 updates against Stable-Baselines3's, update by update: the fixture
//! (`scripts/sb3_reference.py`, SB3 2.9.2 + torch from PyPI) holds consecutive SB3 updates of a
//! small MLP and of the paper's CNN on a 6×6 grid, on varied batches with non-terminal rows, SAC
//! starting from α = 0.5. Before each update our agent takes SB3's weights and targets (so
//! rounding never compounds; our Adam keeps its own moments, from the same gradients), replays
//! SB3's noise, and then must give SB3's losses, the gradient each optimizer stepped on (compared
//! before Adam's step, which would otherwise reduce a first step to the gradient's sign), the
//! weight changes, the target changes (target − before) and log α. The update runs the path
//! training runs: Adam steps the dense weights inside the backward, piece by piece, and averages
//! the targets in that same pass; recording the gradients (`Adam::last_grads`) copies them out
//! and changes no step. `scripts/mutation_check.sh` shows that each of a list of deliberate bugs,
//! in the losses and in that path, makes this file fail.
use candle_core::{DType, Device, Tensor};
use safethrow::learning::agent::Agent;
use safethrow::learning::buffer::Batch;
use safethrow::learning::hyperparams::{Algo, LearnerConfig};
use safethrow::learning::net_spec::InputSpec;
use std::collections::HashMap;

/// Relative L2 error allowed on losses and gradients. Two libraries' f32 arithmetic (summation
/// order, an ulp of tanh inside SAC's 1 − tanh² + ε) differ by 1e-6 typically and by 1.14e-5 at
/// worst here (SAC's actor bias); every bug in `scripts/mutation_check.sh` moves them by > 1e-3.
const TOL: f64 = 2e-5;
/// Weight and target changes: Adam's first step is lr·g/(|g| + ε), which amplifies the
/// rounding of gradients near zero; measured worst 5e-5.
const TOL_CHANGE: f64 = 1e-3;

struct Fixture(HashMap<String, Tensor>);

impl Fixture {
    fn load() -> Self {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/sb3_reference.safetensors");
        Self(candle_core::safetensors::load(path, &Device::Cpu).expect("fixture"))
    }

    fn get(&self, key: &str) -> Option<&Tensor> {
        self.0.get(key)
    }

    fn tensor(&self, key: &str) -> &Tensor {
        self.get(key).unwrap_or_else(|| panic!("fixture lacks {key}"))
    }

    fn scalar(&self, key: &str) -> Option<f64> {
        self.get(key).map(|t| t.to_dtype(DType::F64).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap()[0])
    }

    /// `prefix` + name → tensor, for every key under `prefix`.
    fn under(&self, prefix: &str) -> HashMap<String, Tensor> {
        self.0.iter().filter_map(|(k, v)| k.strip_prefix(prefix).map(|n| (n.to_string(), v.clone()))).collect()
    }

    fn updates(&self, case: &str) -> usize {
        (0..).take_while(|k| self.get(&format!("{case}/{k}/batch/obs")).is_some()).count()
    }
}

fn values(t: &Tensor) -> Vec<f64> {
    t.to_dtype(DType::F64).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap()
}

/// ‖ours − theirs‖ / ‖theirs‖ (absolute where theirs is ~0).
fn rel(ours: &[f64], theirs: &[f64]) -> f64 {
    assert_eq!(ours.len(), theirs.len(), "sizes differ");
    let diff = ours.iter().zip(theirs).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    let norm = theirs.iter().map(|b| b * b).sum::<f64>().sqrt();
    diff / norm.max(1e-12)
}

fn check(what: &str, err: f64, tol: f64) {
    assert!(err <= tol, "{what}: relative error {err:.3e} > {tol:.0e}");
}

fn learner(algo: Algo, reuse_critic_features: bool) -> LearnerConfig {
    LearnerConfig {
        algo,
        hidden: vec![8, 8],
        learning_rate: 3e-3,
        batch_size: Some(8),
        tau: 0.25,
        gamma: 0.9,
        init_ent_coef: 0.5,
        policy_delay: (algo == Algo::Td3).then_some(2),
        target_policy_noise: (algo == Algo::Td3).then_some(0.2),
        target_noise_clip: (algo == Algo::Td3).then_some(0.15),
        reuse_critic_features,
        // SB3's loss: no pre-tanh penalty (our default for TD3 and DDPG on the potential field).
        actor_preact_penalty: Some(0.0),
        ..Default::default()
    }
}

fn input(case: &str) -> InputSpec {
    if case.ends_with("pfr") { InputSpec::Grid { side: 6, extra: 3 } } else { InputSpec::Flat { dim: 3 } }
}

/// Overwrites the agent's weights, targets and log α with SB3's state `k` of `case`.
fn take_state(agent: &mut Agent, f: &Fixture, case: &str, k: usize) {
    let state = f.under(&format!("{case}/state/{k}/"));
    let mut map = agent.state_tensors().unwrap();
    for (name, t) in &state {
        if name != "updates" {
            assert!(map.contains_key(name), "fixture parameter {name} is not one of ours");
            map.insert(name.clone(), t.clone());
        }
    }
    agent.load_state(&map).unwrap();
    assert_eq!(agent.updates as f64, f.scalar(&format!("{case}/state/{k}/updates")).unwrap(), "update counter");
}

fn batch(f: &Fixture, case: &str, k: usize) -> Batch {
    let b = |n: &str| f.tensor(&format!("{case}/{k}/batch/{n}")).clone();
    let done = b("done");
    let all_terminal = values(&done).iter().all(|&d| d == 1.0);
    Batch { obs: b("obs"), act: b("act"), rew: b("rew"), next_obs: b("next_obs"), done, all_terminal }
}

/// Per update, the relative difference of the actor's loss and the largest of its gradients'
/// from SB3's when `reuse_critic_features` is on (what it changes; zeros when off, and then
/// every quantity is asserted within tolerance).
fn replay(case: &str, algo: Algo, reuse_critic_features: bool) -> Vec<(f64, f64)> {
    let f = Fixture::load();
    let mut agent = Agent::new(&learner(algo, reuse_critic_features), input(case), 2, 0).unwrap();
    for opt in [&mut agent.actor_opt, &mut agent.critic_opt] {
        opt.last_grads = Some(HashMap::new());
    }
    if let Some(e) = agent.entropy.as_mut() {
        e.opt.last_grads = Some(HashMap::new());
    }
    let n = f.updates(case);
    assert!(n >= 2, "{case}: the fixture has {n} updates");
    let mut actor_errors = Vec::new();
    for k in 0..n {
        take_state(&mut agent, &f, case, k);
        let batch = batch(&f, case, k);
        assert!(!batch.all_terminal, "{case} batch {k} must include non-terminal rows");
        for i in 0.. {
            let Some(t) = f.get(&format!("{case}/{k}/noise/{i}")) else { break };
            agent.noise_queue.push_back(t.clone());
        }
        // Deep copies: the agent's tensors share storage with its vars, which the update overwrites.
        let before: HashMap<_, _> = agent.state_tensors().unwrap().into_iter().map(|(k, t)| (k, t.copy().unwrap())).collect();
        let stats = agent.update(&batch).unwrap();
        assert!(agent.noise_queue.is_empty(), "{case} update {k}: {} of SB3's noise draws unused", agent.noise_queue.len());
        let at = |what: &str| format!("{case} update {k}: {what}");

        // Losses.
        let loss = |name: &str| f.scalar(&format!("{case}/{k}/loss/{name}"));
        check(&at("critic loss"), rel(&[stats.critic_loss], &[loss("critic_loss").unwrap()]), TOL);
        assert_eq!(stats.actor_loss.is_some(), loss("actor_loss").is_some(), "{}", at("actor updated on the same updates as SB3"));
        let (mut actor_loss_err, mut actor_grad_err) = (0.0f64, 0.0f64);
        if let (Some(ours), Some(theirs)) = (stats.actor_loss, loss("actor_loss")) {
            if reuse_critic_features {
                actor_loss_err = rel(&[ours], &[theirs]);
            } else {
                check(&at("actor loss"), rel(&[ours], &[theirs]), TOL);
            }
        }
        if algo == Algo::Sac {
            check(&at("entropy coefficient"), rel(&[stats.ent_coef.unwrap()], &[loss("ent_coef").unwrap()]), TOL);
            check(&at("entropy coefficient loss"), rel(&[stats.ent_coef_loss.unwrap()], &[loss("ent_coef_loss").unwrap()]), TOL);
        }

        // Gradients, before each optimizer's step.
        let mut opts = vec![("critic", &agent.critic_opt), ("actor", &agent.actor_opt)];
        if let Some(e) = &agent.entropy {
            opts.push(("ent", &e.opt));
        }
        for (label, opt) in opts {
            let theirs = f.under(&format!("{case}/{k}/grad/{label}/"));
            let ours = opt.last_grads.as_ref().unwrap();
            let stepped = label != "actor" || stats.actor_loss.is_some();
            if !stepped {
                assert!(theirs.is_empty(), "{}", at("SB3 stepped the actor"));
                continue;
            }
            let mut names: Vec<_> = theirs.keys().collect();
            names.sort();
            assert_eq!(ours.len(), names.len(), "{}", at(&format!("{label} gradient count")));
            for name in names {
                let g = ours.get(name).unwrap_or_else(|| panic!("{}", at(&format!("no gradient for {name}"))));
                let err = rel(&g.iter().map(|&x| x as f64).collect::<Vec<_>>(), &values(&theirs[name]));
                if label == "actor" && reuse_critic_features {
                    actor_grad_err = actor_grad_err.max(err);
                } else {
                    check(&at(&format!("gradient of {name}")), err, TOL);
                }
            }
        }
        actor_errors.push((actor_loss_err, actor_grad_err));

        // Weight changes, target changes and log α against SB3's state after this update.
        let after = agent.state_tensors().unwrap();
        let sb3_before = f.under(&format!("{case}/state/{k}/"));
        let sb3_after = f.under(&format!("{case}/state/{}/", k + 1));
        for (name, theirs) in &sb3_after {
            let actor_side = name.starts_with("actor.") || name.starts_with("target.actor.");
            if name == "updates" || (reuse_critic_features && actor_side) {
                continue;
            }
            let delta = |a: &Tensor, b: &Tensor| values(a).iter().zip(values(b)).map(|(x, y)| x - y).collect::<Vec<_>>();
            let (ours, theirs) = (delta(&after[name], &before[name]), delta(theirs, &sb3_before[name]));
            if theirs.iter().all(|&d| d == 0.0) {
                assert!(ours.iter().all(|&d| d == 0.0), "{}", at(&format!("{name} moved; SB3's did not")));
            } else {
                check(&at(&format!("change of {name}")), rel(&ours, &theirs), TOL_CHANGE);
            }
        }
    }
    actor_errors
}

#[test]
fn sac_mlp_updates_match_stable_baselines3() {
    replay("sac_epr", Algo::Sac, false);
}

#[test]
fn td3_mlp_updates_match_stable_baselines3() {
    replay("td3_epr", Algo::Td3, false);
}

#[test]
fn sac_cnn_updates_match_stable_baselines3() {
    replay("sac_pfr", Algo::Sac, false);
}

#[test]
fn td3_cnn_updates_match_stable_baselines3() {
    replay("td3_pfr", Algo::Td3, false);
}

/// Our default order: the actor loss reads the critic features computed before the critic's
/// step. On the MLP this is SB3's order exactly (there is no encoder); on the CNN the actor's
/// loss and gradient differ by an amount that grows with the critic's step: printed, and quoted
/// in the README for this fixture (lr 3e-3, ten times the paper's, and Adam's first steps, where
/// every encoder weight moves by about lr).
#[test]
fn reusing_critic_features_changes_only_the_cnn_actor_update() {
    let mlp = replay("sac_epr", Algo::Sac, true);
    assert!(mlp.iter().all(|&(l, g)| l <= TOL && g <= TOL), "MLP actor differs: {mlp:?}");
    for (case, algo) in [("sac_pfr", Algo::Sac), ("td3_pfr", Algo::Td3)] {
        let errs = replay(case, algo, true);
        let show = |f: fn(&(f64, f64)) -> f64| errs.iter().map(|e| format!("{:.2e}", f(e))).collect::<Vec<_>>().join(", ");
        println!("{case}, reuse_critic_features = true, relative difference from SB3 per update: actor loss {}; actor gradient (largest tensor) {}", show(|e| e.0), show(|e| e.1));
        assert!(errs.iter().any(|&(l, g)| l > TOL && g > TOL), "{case}: reusing features made no difference, so the option is not in effect");
    }
}

/// Each deliberate bug of `scripts/mutation_check.sh` still names code that occurs exactly once,
/// so a refactor cannot quietly leave the mutation check with nothing to mutate.
#[test]
fn every_mutation_of_the_mutation_check_names_code_that_exists() {
    let out = std::process::Command::new("bash").args(["scripts/mutation_check.sh", "--sites"]).current_dir(env!("CARGO_MANIFEST_DIR")).output().expect("bash");
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "mutation sites missing:\n{text}");
    assert!(text.contains("mutation sites found once"), "{text}");
}
