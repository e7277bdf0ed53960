//! DDPG as Stable-Baselines3 defines it: TD3 (see `td3.rs`, whose losses it runs) with a single
//! critic, the actor updated every step, and no target policy smoothing. Those settings are the
//! defaults `LearnerConfig` resolves for `Algo::Ddpg`; this file pins them.

#[cfg(test)]
mod tests {
    use crate::learning::hyperparams::{Algo, LearnerConfig};

    #[test]
    fn ddpg_is_td3_with_one_critic_no_delay_no_smoothing() {
        let hp = LearnerConfig { algo: Algo::Ddpg, ..Default::default() };
        assert_eq!(hp.n_critics(), 1);
        assert_eq!(hp.policy_delay(), 1);
        assert_eq!(hp.target_policy_noise(), 0.0);
        assert_eq!(hp.batch_size(), 100);
        let td3 = LearnerConfig { algo: Algo::Td3, ..Default::default() };
        assert_eq!((td3.n_critics(), td3.policy_delay(), td3.target_policy_noise(), td3.target_noise_clip()), (2, 2, 0.2, 0.5));
    }
}
