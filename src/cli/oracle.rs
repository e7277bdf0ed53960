use super::{print_json, say};
use crate::config::Config;
use crate::experiments::oracle::{OracleResult, OracleSettings, solve};
use crate::pipeline::parallel::map_with_envs;
use crate::pipeline::settings::default_workers;
use crate::task::objects::ObjectKind;
use anyhow::{Result, bail};
use serde::Serialize;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(long, default_value_t = 20)]
    episodes: usize,
    #[arg(long, default_value_t = 0)]
    obstacles: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Simulated throws allowed per scene.
    #[arg(long, default_value_t = OracleSettings::default().budget)]
    budget: usize,
    #[arg(long, default_value = "milk")]
    object: String,
    #[arg(long)]
    workers: Option<usize>,
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct SceneResult {
    seed: u64,
    #[serde(flatten)]
    result: OracleResult,
    /// With obstacles: does the oracle's best throw for the same basket without obstacles collide?
    #[serde(skip_serializing_if = "Option::is_none")]
    free_throw_collides: Option<bool>,
}

#[derive(Serialize)]
struct Report {
    object: ObjectKind,
    obstacles: usize,
    episodes: usize,
    seed: u64,
    budget: usize,
    solvable_fraction: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    free_throw_collision_fraction: Option<f64>,
    mean_throws: f64,
    scenes: Vec<SceneResult>,
}

pub fn run(cfg: Config, args: Args) -> Result<()> {
    if args.episodes == 0 || args.budget == 0 {
        bail!("--episodes and --budget must be at least 1");
    }
    let object: ObjectKind = args.object.parse()?;
    let settings = OracleSettings { budget: args.budget, ..OracleSettings::default() };
    let workers = args.workers.unwrap_or_else(default_workers);
    let scenes = map_with_envs(&cfg, workers, args.episodes, |env, i| {
        let seed = args.seed + i as u64;
        env.reset(seed, object, args.obstacles)?;
        let scene = env.scene()?.clone();
        let result = solve(env, object, &scene, settings, seed)?;
        let free_throw_collides = if args.obstacles > 0 {
            let free = solve(env, object, &scene.without_obstacles(), settings, seed)?;
            if free.solvable {
                env.reset_to_scene(object, scene)?;
                Some(env.step(&free.action, false)?.collision)
            } else {
                None
            }
        } else {
            None
        };
        Ok(SceneResult { seed, result, free_throw_collides })
    })?;
    let n = scenes.len() as f64;
    let solvable_fraction = scenes.iter().filter(|s| s.result.solvable).count() as f64 / n;
    let checked: Vec<bool> = scenes.iter().filter_map(|s| s.free_throw_collides).collect();
    let free_throw_collision_fraction =
        (!checked.is_empty()).then(|| checked.iter().filter(|&&c| c).count() as f64 / checked.len() as f64);
    let report = Report {
        object,
        obstacles: args.obstacles,
        episodes: args.episodes,
        seed: args.seed,
        budget: args.budget,
        solvable_fraction,
        free_throw_collision_fraction,
        mean_throws: scenes.iter().map(|s| s.result.throws as f64).sum::<f64>() / n,
        scenes,
    };
    if args.json {
        print_json(&report)
    } else {
        say!(
            "{} scenes, {} obstacles, budget {}: solvable {:.3}{}",
            report.episodes,
            report.obstacles,
            report.budget,
            report.solvable_fraction,
            report.free_throw_collision_fraction.map(|f| format!(", obstacle-free best throw collides {f:.3}")).unwrap_or_default()
        )?;
        Ok(())
    }
}
