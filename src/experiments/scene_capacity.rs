//! How many obstacles the scene sampler places reliably: per count, the share of scenes placed
//! at all, placed on the first try, and placed only after the basket was drawn again (those
//! scenes no longer follow the uniform basket distribution a policy trained on).
use crate::config::SceneConfig;
use crate::sim::OBSTACLE_SLOTS;
use crate::task::scene::{BASKET_REDRAW_EVERY, Scene, sample_into};
use rand::SeedableRng;
use serde::Serialize;

/// The most a count may lose to basket redraws and still count as reliably placed.
pub const MAX_REDRAWN_SHARE: f64 = 0.01;

#[derive(Debug, Clone, Serialize)]
pub struct CapacityRow {
    pub obstacles: usize,
    pub scenes: usize,
    /// Scenes the sampler could not place at all (an evaluation would stop on them).
    pub failed: usize,
    pub first_try_share: f64,
    pub basket_redrawn_share: f64,
    pub mean_restarts: f64,
    pub reliable: bool,
}

/// Draws `scenes` scenes from `seed` on (the seeds `ThrowEnv::reset` uses) for every count
/// 0..=OBSTACLE_SLOTS.
pub fn capacity(cfg: &SceneConfig, held_object: [f64; 3], scenes: usize, seed: u64) -> Vec<CapacityRow> {
    let mut scene = Scene::empty();
    (0..=OBSTACLE_SLOTS)
        .map(|n| {
            let (mut failed, mut first, mut redrawn, mut restarts) = (0, 0, 0, 0usize);
            for i in 0..scenes as u64 {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + i);
                match sample_into(cfg, n, held_object, &mut rng, &mut scene) {
                    Ok(r) => {
                        first += usize::from(r == 0);
                        redrawn += usize::from(r >= BASKET_REDRAW_EVERY);
                        restarts += r;
                    }
                    Err(_) => failed += 1,
                }
            }
            let share = |k: usize| k as f64 / scenes.max(1) as f64;
            let placed = scenes - failed;
            CapacityRow {
                obstacles: n,
                scenes,
                failed,
                first_try_share: share(first),
                basket_redrawn_share: share(redrawn),
                mean_restarts: restarts as f64 / placed.max(1) as f64,
                reliable: failed == 0 && share(redrawn) <= MAX_REDRAWN_SHARE,
            }
        })
        .collect()
}

/// The largest count below which every count is reliably placed (0 if even one obstacle is not).
pub fn most_reliable(rows: &[CapacityRow]) -> usize {
    rows.iter().take_while(|r| r.reliable).last().map_or(0, |r| r.obstacles)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HELD: [f64; 3] = [-0.72, 0.46, 1.63];

    #[test]
    fn capacity_falls_with_obstacle_size() {
        let normal = SceneConfig::default();
        let rows = capacity(&normal, HELD, 60, 0);
        assert_eq!(rows.len(), OBSTACLE_SLOTS + 1);
        assert!(rows[0].reliable && rows[0].first_try_share == 1.0 && rows[5].reliable, "{rows:?}");
        // Six fit in every scene, but only by moving the basket in a third of them.
        assert!(rows[6].failed == 0 && !rows[6].reliable && most_reliable(&rows) == 5, "{:?}", rows[6]);
        // Obstacles 1.6x wider cover more of the region: fewer of them fit.
        let big = SceneConfig { obstacle_half_size: [0.32, 0.32, 0.35], ..SceneConfig::default() };
        let big_rows = capacity(&big, HELD, 60, 0);
        assert!(most_reliable(&big_rows) < most_reliable(&rows), "{big_rows:?}");
        let n = most_reliable(&big_rows);
        assert!(big_rows[n + 1].failed > 0 || big_rows[n + 1].basket_redrawn_share > MAX_REDRAWN_SHARE);
    }

    #[test]
    fn most_reliable_stops_at_the_first_unreliable_count() {
        let row = |obstacles, reliable| CapacityRow { obstacles, scenes: 1, failed: 0, first_try_share: 1.0, basket_redrawn_share: 0.0, mean_restarts: 0.0, reliable };
        assert_eq!(most_reliable(&[row(0, true), row(1, true), row(2, false), row(3, true)]), 1);
        assert_eq!(most_reliable(&[row(0, false)]), 0);
    }
}
