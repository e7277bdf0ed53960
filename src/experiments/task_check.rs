//! How hard a task preset is before anything trains on it, per obstacle count: what a uniformly
//! random action and the demonstration kernel (a = 0) achieve, the share of scenes the oracle
//! solves with the throw executed exactly (its search is noise-free), and the noise ceiling: the
//! oracle's action for each scene re-thrown under independent draws of the config's execution
//! errors, averaged over all scenes (an unsolved scene scores 0). The ceiling is a lower bound on
//! what a policy could reach: the oracle stops at its first success, which may sit at the edge
//! of the region that succeeds, where a robust choice would sit in its middle.
use super::oracle::{OracleSettings, solve};
use super::robust_throw::{RobustSettings, robust_action};
use crate::config::Config;
use crate::pipeline::parallel::map_with_envs;
use crate::pipeline::stats::wilson95;
use crate::task::objects::ObjectKind;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// Keeps the random actions' stream apart from the scene's own draws.
const ACTION_SALT: u64 = 0x7261_6e64_6f6d;

#[derive(Debug, Clone, Copy)]
pub struct TaskCheckSettings {
    pub scenes: usize,
    pub seed: u64,
    pub oracle: OracleSettings,
    /// Re-throws of the oracle's action per solved scene under execution errors.
    pub repeats: usize,
    /// Also search each solved scene for the throw with margin and re-throw it as often.
    pub robust: Option<RobustSettings>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CountCheck {
    pub obstacles: usize,
    pub scenes: usize,
    pub random_success: f64,
    pub random_ci95: [f64; 2],
    pub kernel_success: f64,
    pub kernel_ci95: [f64; 2],
    pub solvable: f64,
    pub solvable_ci95: [f64; 2],
    /// Mean over scenes of the oracle action's success share under execution errors.
    pub noise_ceiling: f64,
    /// Share of solved scenes whose oracle action fails at least once under the errors.
    pub fragile: f64,
    /// The same mean for the throw with margin (`robust_throw`), judged on the same draws as the
    /// noise ceiling; absent unless asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust_ceiling: Option<f64>,
    pub mean_oracle_throws: f64,
    pub invalid_throws: usize,
}

struct SceneCheck {
    random: bool,
    kernel: bool,
    solvable: bool,
    /// Successes of the re-throws.
    repeated: usize,
    /// Successes of the throw with margin under the same draws.
    robust: usize,
    throws: usize,
    invalid: usize,
}

/// The execution draws of repeat r of scene `seed`: far from every scene seed's own draw.
fn repeat_seed(seed: u64, r: usize) -> u64 {
    seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (r as u64 + 1).wrapping_mul(0xd1b5_4a32_d192_ed03)
}

pub fn check(cfg: &Config, object: ObjectKind, counts: &[usize], settings: TaskCheckSettings, workers: usize) -> Result<Vec<CountCheck>> {
    let n = settings.scenes;
    let results = map_with_envs(cfg, workers, counts.len() * n, |env, i| {
        let k = counts[i / n];
        let seed = settings.seed.wrapping_add((k * 1_000_003 + i % n) as u64);
        env.reset(seed, object, k)?;
        let scene = env.scene()?.clone();
        let kernel = env.step(&[0.0; 4], false)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ ACTION_SALT);
        let a: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-1.0..=1.0));
        let random = env.step(&a, false)?;
        let found = solve(env, object, &scene, settings.oracle, seed)?;
        let mut invalid = usize::from(!kernel.valid) + usize::from(!random.valid);
        let mut rethrow = |env: &mut crate::task::env::ThrowEnv, a: &[f64; 4]| -> Result<usize> {
            let mut wins = 0;
            for r in 0..settings.repeats {
                env.reset_to_scene_executed(object, scene.clone(), Some(repeat_seed(seed, r)))?;
                let o = env.step(a, false)?;
                wins += usize::from(o.success);
                invalid += usize::from(!o.valid);
            }
            Ok(wins)
        };
        let (mut repeated, mut robust) = (0, 0);
        if found.solvable {
            repeated = rethrow(env, &found.action)?;
            if let Some(r) = settings.robust {
                let a = robust_action(env, object, &scene, found.action, r, seed)?;
                robust = rethrow(env, &a)?;
            }
        }
        Ok(SceneCheck { random: random.success, kernel: kernel.success, solvable: found.solvable, repeated, robust, throws: found.throws, invalid })
    })?;
    Ok(counts
        .iter()
        .enumerate()
        .map(|(c, &obstacles)| {
            let chunk = &results[c * n..(c + 1) * n];
            let count = |f: &dyn Fn(&SceneCheck) -> bool| chunk.iter().filter(|s| f(s)).count();
            let share = |m: usize| m as f64 / n as f64;
            let (random, kernel, solvable) = (count(&|s| s.random), count(&|s| s.kernel), count(&|s| s.solvable));
            let per_scene = |s: &SceneCheck| if settings.repeats == 0 { f64::from(u8::from(s.solvable)) } else { s.repeated as f64 / settings.repeats as f64 };
            let fragile = count(&|s| s.solvable && s.repeated < settings.repeats);
            CountCheck {
                obstacles,
                scenes: n,
                random_success: share(random),
                random_ci95: wilson95(random, n),
                kernel_success: share(kernel),
                kernel_ci95: wilson95(kernel, n),
                solvable: share(solvable),
                solvable_ci95: wilson95(solvable, n),
                noise_ceiling: chunk.iter().map(per_scene).sum::<f64>() / n as f64,
                fragile: if solvable == 0 { 0.0 } else { fragile as f64 / solvable as f64 },
                robust_ceiling: settings.robust.filter(|_| settings.repeats > 0).map(|_| chunk.iter().map(|s| s.robust as f64).sum::<f64>() / (n * settings.repeats) as f64),
                mean_oracle_throws: chunk.iter().map(|s| s.throws as f64).sum::<f64>() / n as f64,
                invalid_throws: chunk.iter().map(|s| s.invalid).sum(),
            }
        })
        .collect())
}
