//! `safethrow scenes`: how many obstacles the scene sampler places reliably, per count, for the
//! config's obstacle size or a multiple of it (`eval --obstacle-scale` evaluates there).
use super::{print_json, say};
use crate::config::Config;
use crate::experiments::scene_capacity::{MAX_REDRAWN_SHARE, capacity, most_reliable};
use crate::pipeline::run_dir::{Conditions, SceneChanges};
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use anyhow::{Result, bail};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(long, default_value_t = 1000)]
    scenes: usize,
    /// First scene seed (the seeds evaluations use: the test range by default).
    #[arg(long, default_value_t = 700_000_000)]
    seed: u64,
    /// Obstacles this many times the config's size.
    #[arg(long)]
    obstacle_scale: Option<f64>,
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Report {
    obstacle_half_size: [f64; 3],
    most_reliable: usize,
    counts: Vec<crate::experiments::scene_capacity::CapacityRow>,
}

pub fn run(mut cfg: Config, args: Args) -> Result<()> {
    if args.scenes == 0 {
        bail!("--scenes must be at least 1");
    }
    Conditions { perturb: None, scene: SceneChanges { basket_scale: None, obstacle_scale: args.obstacle_scale } }.apply(&mut cfg)?;
    let held = ThrowEnv::new(&cfg)?.held_object_position(ObjectKind::Milk)?;
    let counts = capacity(&cfg.scene, held, args.scenes, args.seed);
    let report = Report { obstacle_half_size: cfg.scene.obstacle_half_size, most_reliable: most_reliable(&counts), counts };
    if args.json {
        return print_json(&report);
    }
    say!("obstacles of half-size {:?} m, {} scenes per count from seed {}:", report.obstacle_half_size, args.scenes, args.seed)?;
    say!("{:>9} {:>7} {:>10} {:>15} {:>14}  reliable", "obstacles", "failed", "first try", "basket redrawn", "mean restarts")?;
    for r in &report.counts {
        say!("{:>9} {:>7} {:>10.3} {:>15.3} {:>14.2}  {}", r.obstacles, r.failed, r.first_try_share, r.basket_redrawn_share, r.mean_restarts, if r.reliable { "yes" } else { "no" })?;
    }
    say!("placed reliably (every scene, basket redrawn in at most {:.0} %): up to {} obstacles", MAX_REDRAWN_SHARE * 100.0, report.most_reliable)
}
