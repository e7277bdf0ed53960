//! One SAC update and two TD3 updates match Stable-Baselines3 (losses and every updated weight,
//! to 1e-4) from the same initial weights, batch and noise. The reference values come from
//! `scripts/sb3_reference.py` (SB3 and torch from PyPI), committed as a fixture.
use candle_core::{Device, Tensor};
use safethrow::learning::agent::Agent;
use safethrow::learning::buffer::Batch;
use safethrow::learning::hyper::{Algo, LearnerConfig};
use safethrow::learning::nets::InputSpec;
use serde_json::Value;
use std::collections::HashMap;

const TOL: f64 = 1e-4;

fn fixture() -> Value {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/sb3_reference.json")).expect("fixture");
    serde_json::from_str(&text).expect("fixture JSON")
}

fn flat(v: &Value) -> Vec<f32> {
    match v {
        Value::Array(a) => a.iter().flat_map(flat).collect(),
        Value::Number(n) => vec![n.as_f64().expect("number") as f32],
        _ => panic!("unexpected value {v}"),
    }
}

fn matrix(v: &Value) -> Tensor {
    let rows = v.as_array().expect("rows").len();
    let data = flat(v);
    Tensor::from_vec(data.clone(), (rows, data.len() / rows), &Device::Cpu).unwrap()
}

fn named(weights: &Value) -> HashMap<String, Tensor> {
    weights
        .as_object()
        .expect("weights")
        .iter()
        .map(|(k, v)| {
            let t = if v.as_array().expect("array")[0].is_array() { matrix(v) } else { Tensor::new(flat(v), &Device::Cpu).unwrap() };
            (k.clone(), t)
        })
        .collect()
}

fn agent(algo: Algo, case: &Value) -> (Agent, Batch) {
    let hp = LearnerConfig { algo, hidden: vec![8, 8], learning_rate: 3e-4, batch_size: Some(6), ..Default::default() };
    let mut a = Agent::new(&hp, InputSpec::Flat { dim: 3 }, 2, 0).unwrap();
    let before = named(&case["before"]);
    a.actor_p.load_from(&before).unwrap();
    a.critic_p.load_from(&before).unwrap();
    // SB3 starts its targets as copies of the online networks.
    a.critic_target = a.critic_p.snapshot().unwrap();
    if a.actor_target.is_some() {
        a.actor_target = Some(a.actor_p.snapshot().unwrap());
    }
    let obs = matrix(&case["obs"]);
    let rows = obs.dim(0).unwrap();
    let batch = Batch {
        next_obs: obs.clone(),
        obs,
        act: matrix(&case["act"]),
        rew: matrix(&case["rew"]),
        done: Tensor::ones((rows, 1), candle_core::DType::F32, &Device::Cpu).unwrap(),
        all_terminal: true,
    };
    (a, batch)
}

fn close(what: &str, ours: f64, theirs: f64) {
    assert!((ours - theirs).abs() <= TOL * (1.0 + theirs.abs()), "{what}: ours {ours}, SB3 {theirs}");
}

fn compare_weights(a: &Agent, expected: &Value) {
    let expected = named(expected);
    // The checkpoint's view of the agent names weights and targets ("target." + name) as the fixture does.
    let ours = a.state_tensors().unwrap();
    for (name, want) in &expected {
        let got = ours.get(name).unwrap_or_else(|| panic!("no parameter {name}"));
        let (g, w) = (got.flatten_all().unwrap().to_vec1::<f32>().unwrap(), want.flatten_all().unwrap().to_vec1::<f32>().unwrap());
        assert_eq!(g.len(), w.len(), "{name}: size");
        for (i, (x, y)) in g.iter().zip(&w).enumerate() {
            assert!((x - y).abs() as f64 <= TOL, "{name}[{i}]: ours {x}, SB3 {y}");
        }
    }
}

#[test]
fn one_sac_update_matches_stable_baselines3() {
    let f = fixture();
    let case = &f["sac"];
    let (mut a, batch) = agent(Algo::Sac, case);
    a.noise_queue.push_back(matrix(&case["noise"]));
    let s = a.update(&batch).unwrap();
    close("critic loss", s.critic_loss, case["critic_loss"].as_f64().unwrap());
    close("actor loss", s.actor_loss.unwrap(), case["actor_loss"].as_f64().unwrap());
    close("entropy coefficient loss", s.ent_coef_loss.unwrap(), case["ent_coef_loss"].as_f64().unwrap());
    close("entropy coefficient", s.ent_coef.unwrap(), case["ent_coef"].as_f64().unwrap());
    close("log α after", a.entropy.as_ref().unwrap().alpha().unwrap().ln(), case["log_ent_coef_after"].as_f64().unwrap());
    compare_weights(&a, &case["after"]);
}

#[test]
fn two_td3_updates_match_stable_baselines3() {
    let f = fixture();
    let case = &f["td3"];
    let (mut a, batch) = agent(Algo::Td3, case);
    let first = a.update(&batch).unwrap();
    assert!(first.actor_loss.is_none(), "policy delay 2: no actor update on the first step");
    let second = a.update(&batch).unwrap();
    close("mean critic loss", (first.critic_loss + second.critic_loss) / 2.0, case["mean_critic_loss"].as_f64().unwrap());
    close("actor loss", second.actor_loss.unwrap(), case["actor_loss"].as_f64().unwrap());
    compare_weights(&a, &case["after"]);
}
