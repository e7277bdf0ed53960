//! The one off-policy core shared by SAC, TD3 and DDPG: networks, target copies, optimizers,
//! the noise stream and the update counter. Each algorithm supplies only its losses
//! (`sac.rs`, `td3.rs`; DDPG is TD3's losses with DDPG's settings, `ddpg.rs`).
use super::adam::Adam;
use super::buffer::Batch;
use super::hyperparams::{Algo, LearnerConfig};
use super::net_spec::{InputSpec, NetSpec};
use super::nets::{ActorNet, CriticNet};
use super::noise::normal_tensor;
use super::params::{ParamBuilder, ParamSet, Weights};
use super::policy::{Explore, Policy};
use super::{sac, td3};
use anyhow::{Context, Result, bail};
use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// SAC's learned entropy coefficient α = exp(log α).
pub struct Entropy {
    pub log_alpha: ParamSet,
    pub opt: Adam,
    pub target: f64,
}

impl Entropy {
    pub fn alpha(&self) -> Result<f64> {
        Ok(self.log_alpha.vars[0].as_tensor().flatten_all()?.to_vec1::<f32>()?[0].exp() as f64)
    }
}

/// Scalars of one update, for the progress log.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UpdateStats {
    pub critic_loss: f64,
    /// Only on updates that also update the actor.
    pub actor_loss: Option<f64>,
    pub ent_coef: Option<f64>,
    pub ent_coef_loss: Option<f64>,
}

pub struct Agent {
    pub hp: LearnerConfig,
    pub spec: NetSpec,
    pub actor: ActorNet,
    pub actor_p: ParamSet,
    pub actor_opt: Adam,
    /// TD3 and DDPG only.
    pub actor_target: Option<Weights>,
    pub critic: CriticNet,
    pub critic_p: ParamSet,
    pub critic_opt: Adam,
    pub critic_target: Weights,
    /// SAC only.
    pub entropy: Option<Entropy>,
    /// Noise for the losses (policy samples of the current state).
    pub rng: ChaCha8Rng,
    /// Noise for the targets (next-state policy samples, target smoothing): its own stream, so
    /// the terminal shortcut, which skips the targets, leaves every other draw unchanged.
    pub target_rng: ChaCha8Rng,
    /// Standard-normal noise to use instead of drawing it, in the order the losses ask for it
    /// (both streams): fidelity tests replay another implementation's draws.
    pub noise_queue: std::collections::VecDeque<Tensor>,
    pub updates: u64,
}

impl Agent {
    /// Fresh networks, initialised from `seed` (weights) and a derived stream (noise).
    pub fn new(hp: &LearnerConfig, input: InputSpec, act_dim: usize, seed: u64) -> Result<Self> {
        hp.validate()?;
        let hp = hp.resolved(act_dim, matches!(input, InputSpec::Grid { .. }));
        let spec = NetSpec::new(&hp, input, act_dim);
        spec.validate()?;
        let mut init = ChaCha8Rng::seed_from_u64(seed);
        let mut pb = ParamBuilder::new("actor", &mut init);
        let actor = ActorNet::new(&mut pb, &spec, hp.precision)?;
        let actor_p = pb.build()?;
        let mut pb = ParamBuilder::new("critic", &mut init);
        let critic = CriticNet::new(&mut pb, &spec, hp.precision)?;
        let critic_p = pb.build()?;
        let lr = hp.learning_rate;
        let entropy = if hp.algo == Algo::Sac {
            let mut pb = ParamBuilder::new("ent", &mut init);
            pb.push("log_alpha", Tensor::new(&[hp.init_ent_coef.ln() as f32], &Device::Cpu)?)?;
            let log_alpha = pb.build()?;
            let opt = Adam::new(&log_alpha, lr);
            Some(Entropy { log_alpha, opt, target: hp.target_entropy(act_dim) })
        } else {
            None
        };
        let agent = Self {
            actor_opt: Adam::new(&actor_p, hp.actor_learning_rate()),
            actor_target: (hp.algo != Algo::Sac).then(|| actor_p.snapshot()).transpose()?,
            critic_opt: Adam::new(&critic_p, lr),
            critic_target: critic_p.snapshot()?,
            actor,
            actor_p,
            critic,
            critic_p,
            entropy,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5ee_d0f4_015e),
            target_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x7a_4e7),
            noise_queue: Default::default(),
            updates: 0,
            hp,
            spec,
        };
        agent.share_critic_encoder()?;
        Ok(agent)
    }

    /// With `actor_reads_critic_encoder`, copies the critic's encoder weights into the actor's
    /// (which its loss never reads), so that the actor acts alone as it was trained; a no-op
    /// otherwise and for EPR. Called after every critic step.
    pub fn share_critic_encoder(&self) -> Result<()> {
        if !self.hp.actor_reads_critic_encoder {
            return Ok(());
        }
        for (a, c) in self.actor.encoder_params().into_iter().zip(self.critic.encoder_params()) {
            self.actor_p.vars[a].set(self.critic_p.vars[c].as_tensor()).with_context(|| format!("copying {} into {}", self.critic_p.names[c], self.actor_p.names[a]))?;
        }
        Ok(())
    }

    /// The actor's head outputs on a batch for its loss: from its own encoder, or with
    /// `actor_reads_critic_encoder` from the critic's features of the batch (gradient stopped).
    pub fn actor_head(&self, obs: &Tensor, critic_features: &Tensor) -> Result<(Tensor, Option<Tensor>)> {
        let live = self.actor_p.live();
        if self.hp.actor_reads_critic_encoder && !self.actor.encoder_params().is_empty() {
            self.actor.head_from_features(&live, &critic_features.detach())
        } else {
            self.actor.head(&live, obs)
        }
    }

    /// One gradient step of the configured algorithm on a minibatch.
    pub fn update(&mut self, batch: &Batch) -> Result<UpdateStats> {
        self.updates += 1;
        super::blas::on_learner_pool(|| match self.hp.algo {
            Algo::Sac => sac::update(self, batch),
            Algo::Td3 | Algo::Ddpg => td3::update(self, batch),
        })
    }

    /// Whether this batch may use the terminal shortcut (target = reward, no target networks).
    pub fn skips_targets(&self, batch: &Batch) -> bool {
        self.hp.skip_terminal_targets && batch.all_terminal
    }

    /// y = r + γ (1 − done) · next_value.
    pub fn bellman(&self, batch: &Batch, next_value: &Tensor) -> Result<Tensor> {
        let not_done = batch.done.affine(-1.0, 1.0)?;
        Ok((&batch.rew + (not_done * next_value)?.affine(self.hp.gamma, 0.0)?)?.detach())
    }

    /// Policy noise for the losses (current-state samples).
    pub fn noise(&mut self, rows: usize, std: f64) -> Result<Tensor> {
        self.draw(rows, std, false)
    }

    /// Noise for the targets (next-state samples, target smoothing).
    pub fn target_noise(&mut self, rows: usize, std: f64) -> Result<Tensor> {
        self.draw(rows, std, true)
    }

    fn draw(&mut self, rows: usize, std: f64, for_target: bool) -> Result<Tensor> {
        if let Some(t) = self.noise_queue.pop_front() {
            return Ok((t * std)?);
        }
        let rng = if for_target { &mut self.target_rng } else { &mut self.rng };
        normal_tensor(rng, rows, self.spec.act_dim, std)
    }

    /// The critic as the actor loss reads it: a gradient-free view of its (just stepped) weights,
    /// and the batch's encoder features: those of the critic loss, detached, when
    /// `reuse_critic_features` is on, else encoded again with the stepped encoder (SB3's order).
    pub fn critic_view_for_actor(&self, critic_loss_features: &Tensor, obs: &Tensor) -> Result<(Weights, Tensor)> {
        let view = self.critic_p.detached();
        let features = if self.hp.reuse_critic_features { critic_loss_features.detach() } else { self.critic.features(&view, obs)? };
        Ok((view, features))
    }

    /// A frozen copy of the actor for workers and evaluation (in f32 whatever the learner's
    /// precision: a policy file acts the same).
    pub fn policy(&self) -> Result<Policy> {
        Ok(Policy { actor: self.actor.in_f32(), params: self.actor_p.snapshot()?, version: self.updates })
    }

    /// How workers explore with this algorithm.
    pub fn explore(&self) -> Explore {
        Explore::Stochastic { noise_std: self.hp.exploration_noise }
    }

    /// The action noise added to warm-up actions: TD3's and DDPG's exploration noise, none for
    /// SAC (whose exploration is its own Gaussian).
    pub fn warmup_noise_std(&self) -> f64 {
        if self.hp.algo == Algo::Sac { 0.0 } else { self.hp.exploration_noise }
    }

    /// Everything an update depends on, by name (networks, targets, optimizers, α, counters, the
    /// noise stream), for a checkpoint.
    pub fn state_tensors(&self) -> Result<HashMap<String, Tensor>> {
        let mut map = HashMap::new();
        self.actor_p.insert_into(&mut map);
        self.critic_p.insert_into(&mut map);
        for (name, t) in self.critic_p.names.iter().zip(&self.critic_target) {
            map.insert(format!("target.{name}"), t.clone());
        }
        if let Some(targets) = &self.actor_target {
            for (name, t) in self.actor_p.names.iter().zip(targets) {
                map.insert(format!("target.{name}"), t.clone());
            }
        }
        self.actor_opt.save_into("opt.actor", &self.actor_p, &mut map)?;
        self.critic_opt.save_into("opt.critic", &self.critic_p, &mut map)?;
        if let Some(e) = &self.entropy {
            e.log_alpha.insert_into(&mut map);
            e.opt.save_into("opt.ent", &e.log_alpha, &mut map)?;
        }
        let rng = [self.rng.get_word_pos() as f64, self.updates as f64, self.target_rng.get_word_pos() as f64];
        map.insert("agent.counters".into(), Tensor::new(&rng, &Device::Cpu)?);
        let seeds: Vec<u8> = self.rng.get_seed().into_iter().chain(self.target_rng.get_seed()).collect();
        map.insert("agent.rng_seeds".into(), Tensor::from_vec(seeds, 64, &Device::Cpu)?);
        Ok(map)
    }

    pub fn load_state(&mut self, map: &HashMap<String, Tensor>) -> Result<()> {
        self.actor_p.load_from(map)?;
        self.critic_p.load_from(map)?;
        self.critic_target = self.critic_p.take_like(map, "target.")?.into();
        if self.actor_target.is_some() {
            self.actor_target = Some(self.actor_p.take_like(map, "target.")?.into());
        }
        self.actor_opt.load_from("opt.actor", &self.actor_p, map)?;
        self.critic_opt.load_from("opt.critic", &self.critic_p, map)?;
        if let Some(e) = self.entropy.as_mut() {
            e.log_alpha.load_from(map)?;
            e.opt.load_from("opt.ent", &e.log_alpha, map)?;
        }
        let c = map.get("agent.counters").context("agent.counters is missing")?.to_vec1::<f64>()?;
        if c.len() != 3 {
            bail!("agent.counters malformed");
        }
        let seeds = map.get("agent.rng_seeds").context("agent.rng_seeds is missing")?.to_vec1::<u8>()?;
        let seed = |i: usize| -> Result<[u8; 32]> { seeds.get(i * 32..(i + 1) * 32).and_then(|s| s.try_into().ok()).context("agent.rng_seeds malformed") };
        self.rng = ChaCha8Rng::from_seed(seed(0)?);
        self.target_rng = ChaCha8Rng::from_seed(seed(1)?);
        self.rng.set_word_pos(c[0] as u128);
        self.updates = c[1] as u64;
        self.target_rng.set_word_pos(c[2] as u128);
        Ok(())
    }
}
