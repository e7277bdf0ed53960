use crate::config::Config;
use crate::experiments::baseline::survey;
use crate::pipeline::settings::default_workers;
use crate::report::pfr_png::write_pfr_png;
use crate::task::env::ThrowEnv;
use crate::task::objects::{ObjectKind, parse_list};
use anyhow::{Context, Result, bail};
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenes per object and obstacle count.
    #[arg(long, default_value_t = 200)]
    episodes: usize,
    #[arg(long, default_value = "milk,banana,coke_can,sneaker")]
    objects: String,
    #[arg(long, default_value = "0,1,3,5")]
    obstacles: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    workers: Option<usize>,
    /// Folder for summary.csv, config.json and pfr.png.
    #[arg(long, default_value = "results/baseline")]
    out: PathBuf,
}

pub fn run(cfg: Config, args: Args) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let objects = parse_list(&args.objects)?;
    let counts = super::parse_counts(&args.obstacles)?;
    let workers = args.workers.unwrap_or_else(default_workers);
    let start = std::time::Instant::now();
    let cells = survey(&cfg, &objects, &counts, args.episodes, args.seed, workers)?;
    let secs = start.elapsed().as_secs_f64();

    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut csv = csv::Writer::from_path(args.out.join("summary.csv"))?;
    for c in &cells {
        csv.serialize(c)?;
    }
    csv.flush()?;
    std::fs::write(args.out.join("config.json"), serde_json::to_string_pretty(&cfg)?)?;

    let mut out = std::io::stdout().lock();
    writeln!(out, "demonstration kernel (a = 0) on {} random scenes per cell, {workers} workers, {secs:.1} s", args.episodes)?;
    writeln!(
        out,
        "{:<9} {:>4} {:>8} {:>15} {:>8} {:>9} {:>12} {:>8} {:>7}",
        "object", "obst", "success", "95% CI", "landed", "collision", "hand contact", "reward", "invalid"
    )?;
    writeln!(out, "{:-<88}", "")?;
    for c in &cells {
        writeln!(
            out,
            "{:<9} {:>4} {:>8.3} {:>15} {:>8.3} {:>9.3} {:>12.3} {:>8.3} {:>7}",
            c.object.name(),
            c.obstacles,
            c.success_rate,
            format!("[{:.3}, {:.3}]", c.success_ci95_low, c.success_ci95_high),
            c.landed_rate,
            c.collision_rate,
            c.hand_contact_rate,
            c.mean_reward,
            c.invalid
        )?;
    }
    let mut env = ThrowEnv::new(&cfg)?;
    env.reset(args.seed, ObjectKind::Milk, 3)?;
    let png = args.out.join("pfr.png");
    write_pfr_png(&env.pfr()?, &cfg.scene, env.scene()?, &png)?;
    writeln!(out, "wrote {}, {} and {}", args.out.join("summary.csv").display(), args.out.join("config.json").display(), png.display())?;
    Ok(())
}
