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
