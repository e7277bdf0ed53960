use super::say;
use crate::config::Config;
use crate::report::pfr_png::write_pfr_png;
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// A PFR heatmap of one scene with basket and obstacle outlines.
    Pfr {
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, default_value_t = 3)]
        obstacles: usize,
        #[arg(long)]
        grid: Option<usize>,
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(cfg: Config, what: What) -> Result<()> {
    let What::Pfr { seed, obstacles, grid, out } = what;
    let cfg = cfg.with_grid(grid)?;
    let mut env = ThrowEnv::new(&cfg)?;
    env.reset(seed, ObjectKind::Milk, obstacles)?;
    write_pfr_png(&env.pfr()?, &cfg.scene, env.scene()?, &out)?;
    say!("wrote {} ({}x{} PFR, seed {seed}, {obstacles} obstacles)", out.display(), cfg.pfr.grid, cfg.pfr.grid)?;
    Ok(())
}
