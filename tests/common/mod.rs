#![allow(dead_code)]
use rand::{Rng, SeedableRng};
use safethrow::config::Config;
use safethrow::task::env::ThrowEnv;

pub fn env() -> ThrowEnv {
    ThrowEnv::new(&Config::default()).expect("default config loads")
}

/// The environment of a shipped config file (path from the repository root).
pub fn env_from(config: &str) -> ThrowEnv {
    let cfg = Config::from_file(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(config).as_path()).expect("config loads");
    ThrowEnv::new(&cfg).expect("config builds an environment")
}

pub fn env_with_timestep(dt: f64) -> ThrowEnv {
    let mut cfg = Config::default();
    cfg.sim.timestep = dt;
    ThrowEnv::new(&cfg).expect("config loads")
}

pub fn rng(seed: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(seed)
}

pub fn random_action(rng: &mut impl Rng) -> [f64; 4] {
    std::array::from_fn(|_| rng.gen_range(-1.0..=1.0))
}

/// Where the hand is (the centre of the arm geom farthest from the pan axis) when the arm is
/// posed as commanded at time `t` of the throw of action `a`, fingers open.
pub fn hand_at(env: &mut ThrowEnv, object: safethrow::task::objects::ObjectKind, a: &[f64; 4], t: impl Fn(&safethrow::task::kernel::KernelParams) -> f64) -> [f64; 3] {
    let p = env.action_box().params(a).expect("action in the box");
    let (pose, _) = env.kernel().setpoint(&p, t(&p));
    let mut spheres = Vec::new();
    env.sim(object).expect("the object's model loads").arm_spheres(&pose, safethrow::task::env::FINGER_OPEN, &mut spheres);
    spheres.iter().max_by(|x, y| x.levers[0].total_cmp(&y.levers[0])).expect("the arm has geoms").centre
}
