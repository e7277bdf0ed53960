//! `safethrow handover`: throw or hand over by the critic's value (see `experiments::handover`):
//! the ROC on validation scenes, the threshold for a stated recall, and what it does on test
//! scenes per obstacle count, with the oracle beside it.
use super::{print_json, say};
use crate::config::Config;
use crate::experiments::handover::{HandoverCell, HandoverPlan, run_handover};
use crate::pipeline::settings::default_workers;
use crate::pipeline::atomic_file::replace_atomically;
use crate::pipeline::run_dir::read_run_config;
use crate::report::roc_plot::plot_roc;
use crate::task::objects::parse_list;
use anyhow::{Context, Result, bail};
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(long)]
    run: PathBuf,
    #[arg(long, default_value = "milk")]
    objects: String,
    /// Obstacle counts (an EPR policy reads only its own).
    #[arg(long, default_value = "0,1,3,5")]
    obstacles: String,
    /// Share of the throws that would succeed that the threshold must keep, on validation scenes.
    #[arg(long, default_value_t = 0.95)]
    recall: f64,
    #[arg(long, default_value_t = 500)]
    validation_episodes: usize,
    /// First validation scene (default: the run's eval_seed, the range training evaluations read).
    #[arg(long)]
    validation_seed: Option<u64>,
    #[arg(long, default_value_t = 500)]
    test_episodes: usize,
    /// First test scene: a range nothing else was decided on (Table I's sweep uses 700,000,000).
    #[arg(long, default_value_t = 700_000_000)]
    test_seed: u64,
    /// Test scenes the CEM oracle also searches (0: none).
    #[arg(long, default_value_t = 100)]
    oracle_scenes: usize,
    #[arg(long, default_value_t = 200)]
    oracle_budget: usize,
    #[arg(long)]
    workers: Option<usize>,
    /// Output folder: handover.json, handover.csv, roc.png, roc_<object>_k<K>.csv.
    #[arg(long)]
    out: PathBuf,
    #[arg(long)]
    json: bool,
}

pub fn run(_cfg: Config, args: Args) -> Result<()> {
    if args.validation_episodes == 0 || args.test_episodes == 0 {
        bail!("--validation-episodes and --test-episodes must be at least 1");
    }
    if !(0.0..=1.0).contains(&args.recall) {
        bail!("--recall must lie in [0, 1], got {}", args.recall);
    }
    let cfg = read_run_config(&args.run)?;
    let validation_seed = args.validation_seed.unwrap_or(cfg.train.eval_seed);
    let ranges = |s: u64, n: usize| s..s + n as u64;
    let (v, t) = (ranges(validation_seed, args.validation_episodes), ranges(args.test_seed, args.test_episodes));
    if v.start < t.end && t.start < v.end {
        bail!("validation scenes {v:?} and test scenes {t:?} overlap: the threshold would be chosen on the scenes it is tested on");
    }
    let objects = parse_list(&args.objects)?;
    let counts = super::parse_counts(&args.obstacles)?;
    let plan = HandoverPlan {
        run: &args.run,
        cells: counts.iter().flat_map(|&k| objects.iter().map(move |&o| (o, k))).collect(),
        validation_episodes: args.validation_episodes,
        validation_seed,
        test_episodes: args.test_episodes,
        test_seed: args.test_seed,
        recall: args.recall,
        workers: args.workers.unwrap_or_else(default_workers).max(1),
        oracle_scenes: args.oracle_scenes,
        oracle_budget: args.oracle_budget,
    };
    let cells = run_handover(&plan)?;
    write_outputs(&args, &cells)?;
    if args.json {
        return print_json(&cells);
    }
    say!("throw when the critic values the action ≥ the threshold read on validation scenes for recall {:.2}:", args.recall)?;
    say!("{:<9} {:>4} {:>9} {:>7} {:>8} | test: {:>8} {:>9} {:>8} {:>6} | oracle: {:>8} {:>9}", "object", "obst", "threshold", "AUC val", "AUC test", "handover", "succ|thrw", "succ all", "recall", "solvable", "HO unsolv")?;
    for c in &cells {
        let o = c.oracle.as_ref();
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
        say!(
            "{:<9} {:>4} {:>9.4} {:>7} {:>8} |       {:>8.3} {:>9.3} {:>8.3} {:>6.3} |         {:>8} {:>9}",
            c.object.name(), c.obstacles, c.threshold, opt(c.validation_auc), opt(c.test_auc), c.test.handover_rate, c.test.success_when_thrown, c.test.success_overall, c.test.recall,
            opt(o.map(|o| o.solvable)), opt(o.and_then(|o| o.handed_over_unsolvable))
        )?;
    }
    say!("written to {}", args.out.display())
}

fn write_outputs(args: &Args, cells: &[HandoverCell]) -> Result<()> {
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    replace_atomically(&args.out.join("handover.json"), |tmp| Ok(std::fs::write(tmp, serde_json::to_string_pretty(&serde_json::json!({ "run": args.run, "cells": cells }))?)?))?;
    replace_atomically(&args.out.join("handover.csv"), |tmp| {
        let mut w = csv::Writer::from_path(tmp)?;
        w.write_record(["object", "obstacles", "recall_target", "threshold", "validation_auc", "test_auc", "test_episodes", "handover_rate", "success_when_thrown", "success_overall", "recall", "failed_throws", "oracle_scenes", "oracle_solvable", "handed_over_unsolvable", "failed_throws_solvable"])?;
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
        for c in cells {
            let o = c.oracle.as_ref();
            w.write_record([
                c.object.name().to_string(), c.obstacles.to_string(), c.recall_target.to_string(), c.threshold.to_string(), opt(c.validation_auc), opt(c.test_auc),
                c.test.episodes.to_string(), c.test.handover_rate.to_string(), c.test.success_when_thrown.to_string(), c.test.success_overall.to_string(), c.test.recall.to_string(), c.test.failed_throws.to_string(),
                o.map_or(String::new(), |o| o.scenes.to_string()), opt(o.map(|o| o.solvable)), opt(o.and_then(|o| o.handed_over_unsolvable)), opt(o.and_then(|o| o.failed_throws_solvable)),
            ])?;
        }
        Ok(w.flush()?)
    })?;
    for c in cells {
        let path = args.out.join(format!("roc_{}_k{}.csv", c.object.name(), c.obstacles));
        replace_atomically(&path, |tmp| {
            let mut f = std::io::BufWriter::new(std::fs::File::create(tmp)?);
            writeln!(f, "threshold,tpr,fpr")?;
            for p in &c.validation_roc {
                writeln!(f, "{},{},{}", p.threshold, p.tpr, p.fpr)?;
            }
            Ok(f.flush()?)
        })?;
    }
    let curves: Vec<(String, Vec<(f64, f64)>)> = cells.iter().map(|c| (format!("{} K{}", c.object.name(), c.obstacles), c.validation_roc.iter().map(|p| (p.fpr, p.tpr)).collect())).collect();
    plot_roc(&curves, "critic value ROC on validation scenes: succeeding (y) and failing (x) throws made", &args.out.join("roc.png"))
}
