//! The two learner extensions against saturating actors, both off by default: a penalty on the
//! deterministic actor's pre-tanh output, and the actor reading the critic's encoder.
use safethrow::learning::agent::Agent;
use safethrow::learning::buffer::{Batch, ReplayBuffer, Transition};
use safethrow::learning::hyperparams::{Algo, LearnerConfig};
use safethrow::learning::net_spec::InputSpec;

const ACT: usize = 2;

/// Terminal throws whose reward grows with the first action component: −Q drives an actor to the
/// box edge.
fn batch(input: InputSpec, n: usize) -> Batch {
    let dim = input.dim();
    let mut b = ReplayBuffer::new(n, dim, ACT).unwrap();
    for i in 0..n {
        let x = i as f32 / n as f32;
        let o: Vec<f32> = (0..dim).map(|j| ((i * 7 + j * 3) % 11) as f32 / 11.0 - 0.5).collect();
        let a = [2.0 * x - 1.0, 0.5 - x];
        b.push(&Transition { obs: &o, act: &a, reward: a[0], next_obs: &o, done: true }).unwrap();
    }
    b.gather(&(0..n).collect::<Vec<_>>()).unwrap()
}

fn values(ts: &[candle_core::Tensor]) -> Vec<Vec<f32>> {
    ts.iter().map(|t| t.flatten_all().unwrap().to_vec1::<f32>().unwrap()).collect()
}

fn mean_abs_pre_tanh(agent: &Agent, b: &Batch) -> f32 {
    let (u, _) = agent.actor.head(&agent.actor_p.live(), &b.obs).unwrap();
    u.abs().unwrap().mean_all().unwrap().to_scalar::<f32>().unwrap()
}

#[test]
fn the_pre_tanh_penalty_holds_the_deterministic_actor_in() {
    let input = InputSpec::Flat { dim: 3 };
    let b = batch(input, 64);
    for algo in [Algo::Td3, Algo::Ddpg] {
        let run = |lambda: f64| {
            let hp = LearnerConfig { algo, hidden: vec![32, 32], batch_size: Some(64), learning_rate: 3e-3, actor_preact_penalty: Some(lambda), ..Default::default() };
            let mut agent = Agent::new(&hp, input, ACT, 4).unwrap();
            for _ in 0..300 {
                agent.update(&b).unwrap();
            }
            mean_abs_pre_tanh(&agent, &b)
        };
        let (free, held) = (run(0.0), run(0.05));
        assert!(free > 2.0, "{algo:?}: without the penalty the actor runs into tanh's tail (mean |u| {free})");
        assert!(held < 0.5 * free, "{algo:?}: the penalty should hold |u| in ({held} against {free})");
    }
}

#[test]
fn the_pre_tanh_penalty_defaults_to_pfr_deterministic_actors_only() {
    let resolved = |algo, set: Option<f64>, pfr| LearnerConfig { algo, actor_preact_penalty: set, ..Default::default() }.resolved(ACT, pfr).actor_preact_penalty;
    for algo in [Algo::Td3, Algo::Ddpg] {
        assert_eq!(resolved(algo, None, true), Some(1e-3), "{algo:?} on PFR");
        assert_eq!(resolved(algo, None, false), Some(0.0), "{algo:?} on EPR: the paper's loss");
        assert_eq!(resolved(algo, Some(0.0), true), Some(0.0), "{algo:?}: set to 0, off");
    }
    assert_eq!(resolved(Algo::Sac, Some(0.1), true), Some(0.0), "SAC has none");
}

#[test]
fn an_actor_reading_the_critic_encoder_acts_with_it_and_leaves_the_critic_as_it_was() {
    let input = InputSpec::Grid { side: 6, extra: 3 };
    let b = batch(input, 16);
    for algo in [Algo::Sac, Algo::Td3] {
        let base = LearnerConfig { algo, hidden: vec![16], batch_size: Some(16), learning_rate: 3e-3, ..Default::default() };
        let shared = LearnerConfig { actor_reads_critic_encoder: true, ..base.clone() };
        let (mut own, mut reads) = (Agent::new(&base, input, ACT, 2).unwrap(), Agent::new(&shared, input, ACT, 2).unwrap());
        for _ in 0..4 {
            own.update(&b).unwrap();
            reads.update(&b).unwrap();
            let (a, c) = (reads.actor.encoder_params(), reads.critic.encoder_params());
            assert_eq!(a.len(), 6, "conv1, conv2, dense: weight and bias each");
            let actor = values(&reads.actor_p.live());
            let critic = values(&reads.critic_p.live());
            for (i, j) in a.iter().zip(&c) {
                assert_eq!(actor[*i], critic[*j], "{algo:?}: the actor acts with the critic's encoder");
            }
        }
        // The actor's loss never reaches the critic: the critic (and the noise it draws) trains
        // exactly as without the option; the actor's trunk reads other features, so it differs.
        assert_eq!(values(&own.critic_p.live()), values(&reads.critic_p.live()), "{algo:?}");
        assert_ne!(values(&own.actor_p.live()), values(&reads.actor_p.live()), "{algo:?}");
    }
}

#[test]
fn the_actor_learning_rate_sets_the_actors_step_only() {
    let input = InputSpec::Flat { dim: 3 };
    let b = batch(input, 32);
    let base = LearnerConfig { algo: Algo::Td3, hidden: vec![16], batch_size: Some(32), policy_delay: Some(1), ..Default::default() };
    let slow = LearnerConfig { actor_learning_rate: Some(3e-5), ..base.clone() };
    let (mut a, mut s) = (Agent::new(&base, input, ACT, 3).unwrap(), Agent::new(&slow, input, ACT, 3).unwrap());
    let before = values(&a.actor_p.live());
    a.update(&b).unwrap();
    s.update(&b).unwrap();
    // Adam's first step moves each weight by about lr: a tenth of the learning rate, a tenth of the move.
    let moved = |agent: &Agent| -> f32 { values(&agent.actor_p.live()).iter().flatten().zip(before.iter().flatten()).map(|(x, y)| (x - y).abs()).sum() };
    let ratio = moved(&s) / moved(&a);
    assert!((0.08..0.12).contains(&ratio), "actor moved {ratio} as far at a tenth of the rate");
    assert_eq!(values(&a.critic_p.live()), values(&s.critic_p.live()), "the critic's rate is unchanged");
}
