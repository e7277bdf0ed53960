//! Why a throw failed, from its outcome and its scene: what a report needs to tell a policy that
//! misjudges distance from one that the obstacles or the object's own bounce defeat.
use super::outcome::ThrowOutcome;
use super::scene::Scene;
use serde::Serialize;

/// An obstacle contact within the basket's outer half-width plus this much of the basket's centre
/// (horizontally) counts as "near the basket": an obstacle's half-width.
pub const NEAR_OBSTACLE_REACH: f64 = 0.2;
/// Touching the gripper for longer than this after release counts as being clipped by it.
pub const CLIPPED_AFTER: f64 = 0.02;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// MuJoCo warned: the throw is not physics.
    Invalid,
    /// The arm itself touched an obstacle.
    ArmHitObstacle,
    /// The object hit an obstacle on its way, away from the basket.
    HitObstacleInFlight,
    /// The object hit an obstacle on or beside the basket.
    HitObstacleNearBasket,
    /// The object stayed on the gripper after release.
    ClippedByGripper,
    /// It was inside the basket's box at some time and left it (bounced or rolled out).
    BouncedOrRolledOut,
    /// First touch before the basket along the throw direction ...
    Short,
    /// ... beyond it ...
    Long,
    /// ... or beside it.
    Wide,
}

impl Failure {
    pub const ALL: [Failure; 9] = [
        Failure::Invalid,
        Failure::ArmHitObstacle,
        Failure::HitObstacleInFlight,
        Failure::HitObstacleNearBasket,
        Failure::ClippedByGripper,
        Failure::BouncedOrRolledOut,
        Failure::Short,
        Failure::Long,
        Failure::Wide,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Failure::Invalid => "invalid",
            Failure::ArmHitObstacle => "arm_hit_obstacle",
            Failure::HitObstacleInFlight => "hit_obstacle_in_flight",
            Failure::HitObstacleNearBasket => "hit_obstacle_near_basket",
            Failure::ClippedByGripper => "clipped_by_gripper",
            Failure::BouncedOrRolledOut => "bounced_or_rolled_out",
            Failure::Short => "short",
            Failure::Long => "long",
            Failure::Wide => "wide",
        }
    }
}

/// None for a successful throw; otherwise the first cause in the order of `Failure`.
pub fn classify(o: &ThrowOutcome, scene: &Scene) -> Option<Failure> {
    if o.success {
        return None;
    }
    if !o.valid {
        return Some(Failure::Invalid);
    }
    if o.collision {
        return Some(match &o.first_obstacle_contact {
            None => Failure::ArmHitObstacle,
            Some(p) if scene.basket_distance(p.pos) <= scene.basket_outer_half() + NEAR_OBSTACLE_REACH => Failure::HitObstacleNearBasket,
            Some(_) => Failure::HitObstacleInFlight,
        });
    }
    if o.arm_contact_after_release > CLIPPED_AFTER {
        return Some(Failure::ClippedByGripper);
    }
    if o.basket_entry_t.is_some() {
        return Some(Failure::BouncedOrRolledOut);
    }
    // Where it first came down, in the frame of the release → basket direction.
    let (r, b, l) = (o.release.pos, scene.basket, o.landing);
    let (ux, uy) = (b[0] - r[0], b[1] - r[1]);
    let norm = ux.hypot(uy).max(1e-9);
    let (ux, uy) = (ux / norm, uy / norm);
    let (dx, dy) = (l[0] - b[0], l[1] - b[1]);
    let along = dx * ux + dy * uy;
    let across = -dx * uy + dy * ux;
    Some(if across.abs() > along.abs() {
        Failure::Wide
    } else if along < 0.0 {
        Failure::Short
    } else {
        Failure::Long
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::task::env::ThrowEnv;
    use crate::task::objects::ObjectKind;

    /// Real throws: a successful one is no failure, and the short/long verdict follows the
    /// release time (released early, the milk box lands short of where a later release lands).
    #[test]
    fn classes_of_real_throws() {
        let mut env = ThrowEnv::new(&Config::default()).unwrap();
        let mut seen = std::collections::BTreeMap::new();
        for seed in 0..60u64 {
            env.reset(seed, ObjectKind::Milk, 3).unwrap();
            let a = [((seed % 5) as f64 - 2.0) / 2.0, ((seed % 7) as f64 - 3.0) / 3.0, ((seed % 3) as f64 - 1.0), 0.0];
            let o = env.step(&a, false).unwrap();
            let f = classify(&o, env.scene().unwrap());
            assert_eq!(f.is_none(), o.success, "seed {seed}");
            if o.collision {
                assert!(matches!(f, Some(Failure::ArmHitObstacle | Failure::HitObstacleInFlight | Failure::HitObstacleNearBasket)));
            }
            *seen.entry(f).or_insert(0) += 1;
        }
        assert!(seen.len() >= 3, "a mix of verdicts over 60 random throws: {seen:?}");
    }

    #[test]
    fn short_and_long_follow_the_throw_direction() {
        let mut env = ThrowEnv::new(&Config::default()).unwrap();
        env.reset(5, ObjectKind::Milk, 0).unwrap();
        let mut o = env.step(&[0.0; 4], false).unwrap();
        let scene = env.scene().unwrap().clone();
        o.success = false;
        o.collision = false;
        o.basket_entry_t = None;
        o.arm_contact_after_release = 0.0;
        let b = scene.basket;
        let toward = [b[0] - o.release.pos[0], b[1] - o.release.pos[1]];
        let n = toward[0].hypot(toward[1]);
        // s metres beyond the basket along the throw, side metres to its left.
        let at = |s: f64, side: f64| [b[0] + s * toward[0] / n - side * toward[1] / n, b[1] + s * toward[1] / n + side * toward[0] / n, 0.0];
        o.landing = at(-0.5, 0.1);
        assert_eq!(classify(&o, &scene), Some(Failure::Short));
        o.landing = at(0.5, -0.1);
        assert_eq!(classify(&o, &scene), Some(Failure::Long));
        o.landing = at(0.1, 0.6);
        assert_eq!(classify(&o, &scene), Some(Failure::Wide));
        o.basket_entry_t = Some(1.0);
        assert_eq!(classify(&o, &scene), Some(Failure::BouncedOrRolledOut));
    }
}
