//! The baseline survey (the README's main job): the demonstration kernel (a = 0), unmodulated,
//! thrown at fresh random scenes for every object and obstacle count. It shows what the learners
//! have to beat: a fixed throw lands only when the basket happens to be where it aims.
use crate::pipeline::parallel::map_with_envs;
use crate::config::Config;
use crate::task::objects::ObjectKind;
use anyhow::Result;
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct BaselineCell {
    pub object: ObjectKind,
    pub obstacles: usize,
    pub episodes: usize,
    pub success_rate: f64,
    pub success_ci95_low: f64,
    pub success_ci95_high: f64,
    pub landed_rate: f64,
    pub collision_rate: f64,
    /// Throws whose object touched the gripper again after release.
    pub hand_contact_rate: f64,
    pub invalid: usize,
    pub mean_reward: f64,
    pub mean_d_g: f64,
}

pub fn survey(cfg: &Config, objects: &[ObjectKind], counts: &[usize], episodes: usize, seed: u64, workers: usize) -> Result<Vec<BaselineCell>> {
    let cells: Vec<(ObjectKind, usize)> = objects.iter().flat_map(|&o| counts.iter().map(move |&k| (o, k))).collect();
    let jobs = cells.len() * episodes;
    let outcomes = map_with_envs(cfg, workers, jobs, |env, i| {
        let (object, k) = cells[i / episodes];
        // Scene seeds depend on the obstacle count and episode only, so every object meets the same scenes.
        env.reset(seed.wrapping_add((k * 1_000_003 + i % episodes) as u64), object, k)?;
        env.step(&[0.0; 4], false)
    })?;
    Ok(cells
        .iter()
        .enumerate()
        .map(|(c, &(object, obstacles))| {
            let chunk = &outcomes[c * episodes..(c + 1) * episodes];
            let n = chunk.len() as f64;
            let rate = |f: &dyn Fn(&crate::task::outcome::ThrowOutcome) -> bool| chunk.iter().filter(|o| f(o)).count() as f64 / n;
            let [lo, hi] = crate::pipeline::stats::wilson95(chunk.iter().filter(|o| o.success).count(), chunk.len());
            BaselineCell {
                success_ci95_low: lo,
                success_ci95_high: hi,
                object,
                obstacles,
                episodes,
                success_rate: rate(&|o| o.success),
                landed_rate: rate(&|o| o.landed),
                collision_rate: rate(&|o| o.collision),
                hand_contact_rate: rate(&|o| o.arm_contact_after_release > 0.0),
                invalid: chunk.iter().filter(|o| !o.valid).count(),
                mean_reward: chunk.iter().map(|o| o.reward).sum::<f64>() / n,
                mean_d_g: chunk.iter().map(|o| o.d_g).sum::<f64>() / n,
            }
        })
        .collect())
}
