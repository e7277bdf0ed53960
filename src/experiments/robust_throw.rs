//! The throw with margin: from the oracle's first success in a scene, a short cross-entropy search
//! whose score is the success share under the execution errors, so the action found sits inside
//! the region that succeeds rather than on its edge. `task-check --robust` re-throws it under fresh
//! draws of the errors for a tighter noise ceiling than the oracle's first success gives.
use super::oracle::{gaussian, refit};
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use crate::task::scene::Scene;
use anyhow::Result;
use rand::SeedableRng;

/// The search's shape. Its throws per scene are population × generations × rethrows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustSettings {
    pub population: usize,
    pub generations: usize,
    /// Noisy throws that score one candidate; every candidate of a scene meets the same draws
    /// (common random numbers), so candidates are compared on equal luck.
    pub rethrows: usize,
    pub elites: usize,
    /// The starting spread around the oracle's action, in action units (the box is [−1, 1]).
    pub initial_std: f64,
}

impl Default for RobustSettings {
    /// 16 × 3 × 8 = 384 throws a scene: about the oracle's own budget where scenes are hard.
    fn default() -> Self {
        Self { population: 16, generations: 3, rethrows: 8, elites: 4, initial_std: 0.1 }
    }
}

/// Keeps the search's error draws apart from the draws the chosen action is judged on.
const SEARCH_SALT: u64 = 0x726f_6275_7374;

fn search_seed(scene_seed: u64, r: usize) -> u64 {
    (scene_seed ^ SEARCH_SALT).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (r as u64 + 1).wrapping_mul(0xbf58_476d_1ce4_e5b9)
}

/// What the search scores a candidate by: its successes and mean reward over `rethrows` of the
/// search's own draws of the execution errors for the scene.
pub fn search_score(env: &mut ThrowEnv, object: ObjectKind, scene: &Scene, a: &[f64; 4], rethrows: usize, scene_seed: u64) -> Result<(usize, f64)> {
    let (mut wins, mut reward) = (0, 0.0);
    for r in 0..rethrows {
        env.reset_to_scene_executed(object, scene.clone(), Some(search_seed(scene_seed, r)))?;
        let o = env.step(a, false)?;
        wins += usize::from(o.success);
        reward += o.reward;
    }
    Ok((wins, reward / rethrows.max(1) as f64))
}

/// The candidate with the most successes over the search's draws (ties: the higher mean
/// reward, then the earlier one), starting from `start` (the oracle's success), which is the
/// first candidate.
pub fn robust_action(env: &mut ThrowEnv, object: ObjectKind, scene: &Scene, start: [f64; 4], settings: RobustSettings, scene_seed: u64) -> Result<[f64; 4]> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scene_seed ^ SEARCH_SALT);
    let (mut mean, mut std) = (start, [settings.initial_std; 4]);
    let mut best = (start, usize::MIN, f64::NEG_INFINITY);
    let mut first = true;
    for _ in 0..settings.generations {
        let mut generation = Vec::with_capacity(settings.population);
        for _ in 0..settings.population {
            let a: [f64; 4] = if first { start } else { std::array::from_fn(|k| (mean[k] + std[k] * gaussian(&mut rng)).clamp(-1.0, 1.0)) };
            first = false;
            let (wins, reward) = search_score(env, object, scene, &a, settings.rethrows, scene_seed)?;
            if (wins, reward) > (best.1, best.2) {
                best = (a, wins, reward);
            }
            generation.push((wins, reward, a));
        }
        generation.sort_by(|x, y| y.0.cmp(&x.0).then(y.1.total_cmp(&x.1)));
        let elites: Vec<[f64; 4]> = generation[..settings.elites.clamp(1, generation.len())].iter().map(|e| e.2).collect();
        (mean, std) = refit(&elites, 0.02);
    }
    Ok(best.0)
}
