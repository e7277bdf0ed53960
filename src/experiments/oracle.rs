//! The solvability oracle: searches the action box with the simulator (cross-entropy method) and
//! says whether a scene has a safe successful throw, and which action achieves it.
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use crate::task::outcome::ThrowOutcome;
use crate::task::scene::Scene;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct OracleResult {
    pub solvable: bool,
    /// The successful action if one was found, else the best-scoring one.
    pub action: [f64; 4],
    pub best_reward: f64,
    pub throws: usize,
}

/// CEM settings: `budget` simulated throws in all, in generations of `population`.
#[derive(Debug, Clone, Copy)]
pub struct OracleSettings {
    pub budget: usize,
    pub population: usize,
    pub elites: usize,
    pub initial_std: f64,
}

impl Default for OracleSettings {
    fn default() -> Self {
        Self { budget: 500, population: 25, elites: 5, initial_std: 0.6 }
    }
}

/// The search's score: the reward for collision-free throws; a colliding throw scores below any
/// safe one but still by its distance, so the search can slide along it.
fn score(o: &ThrowOutcome) -> f64 {
    if !o.valid {
        -3.0
    } else if o.collision {
        crate::task::reward::rho(o.d_g) - 2.0
    } else {
        o.reward
    }
}

/// Searches one scene; stops at the first safe successful throw.
pub fn solve(env: &mut ThrowEnv, object: ObjectKind, scene: &Scene, settings: OracleSettings, seed: u64) -> Result<OracleResult> {
    env.reset_to_scene(object, scene.clone())?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut mean = [0.0; 4];
    let mut std = [settings.initial_std; 4];
    let mut best = OracleResult { solvable: false, action: [0.0; 4], best_reward: f64::NEG_INFINITY, throws: 0 };
    let mut best_score = f64::NEG_INFINITY;
    while best.throws < settings.budget {
        let mut generation: Vec<(f64, [f64; 4])> = Vec::with_capacity(settings.population);
        for i in 0..settings.population.min(settings.budget - best.throws) {
            // The first candidate of the search is the demonstration itself.
            let a: [f64; 4] = if best.throws == 0 && i == 0 {
                [0.0; 4]
            } else {
                std::array::from_fn(|k| (mean[k] + std[k] * gaussian(&mut rng)).clamp(-1.0, 1.0))
            };
            let outcome = env.step(&a, false)?;
            best.throws += 1;
            let s = score(&outcome);
            if s > best_score {
                best_score = s;
                best.action = a;
                best.best_reward = outcome.reward;
            }
            if outcome.success {
                // A success scores 1, above every earlier throw, so `best` holds it already.
                best.solvable = true;
                return Ok(best);
            }
            generation.push((s, a));
        }
        generation.sort_by(|x, y| y.0.total_cmp(&x.0));
        let elites: Vec<[f64; 4]> = generation[..settings.elites.min(generation.len())].iter().map(|e| e.1).collect();
        // A floor on the spread keeps the search from collapsing before it succeeds.
        (mean, std) = refit(&elites, 0.05);
    }
    Ok(best)
}

/// The next generation's mean and spread per component from the elites (best first), the spread
/// held at `floor` or above.
pub(crate) fn refit(elites: &[[f64; 4]], floor: f64) -> ([f64; 4], [f64; 4]) {
    let n = elites.len().max(1) as f64;
    let mean: [f64; 4] = std::array::from_fn(|k| elites.iter().map(|e| e[k]).sum::<f64>() / n);
    let std = std::array::from_fn(|k| (elites.iter().map(|e| (e[k] - mean[k]).powi(2)).sum::<f64>() / n).sqrt().max(floor));
    (mean, std)
}

/// Standard normal draw (Box–Muller) from a search's own seeded RNG.
pub(crate) fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.r#gen::<f64>().max(1e-12);
    let u2: f64 = rng.r#gen();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
