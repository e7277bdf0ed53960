//! `safethrow sweep …`: batch experiments defined by a sweep file (configs/sweeps/*.json).
use super::{print_json, say};
use crate::config::Config;
use crate::experiments::sweep::{CellEvent, CellStatus, Rates, SweepSpec, ThreadPlan, plan, run_cells};
use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by Ctrl-C: the current cell checkpoints and the sweep stops.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// One tidy CSV of every done cell × evaluation object × obstacle count (pandas reads it
    /// with no options), with the paper's number beside each.
    Collect {
        sweep: PathBuf,
        /// Output (default: the sweep's folder/collect.csv).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// The paper's Table I.
        #[arg(long, default_value = "configs/paper/table1.csv")]
        paper: PathBuf,
    },
    /// Train and evaluate the sweep's cells (all, or those named), continuing what an earlier
    /// run left: done cells are skipped, started ones continue from their checkpoints.
    Run {
        sweep: PathBuf,
        /// Only these cells (comma-separated ids) ...
        #[arg(long, conflicts_with = "index")]
        cells: Option<String>,
        /// ... or only the cell at this position of `sweep plan` (a SLURM array index).
        #[arg(long)]
        index: Option<usize>,
        /// Threads for the evaluations (default: all cores).
        #[arg(long)]
        eval_workers: Option<usize>,
        /// Simulation workers per cell (default: the sweep's config, else chosen per representation; not part of a cell's hash).
        #[arg(long)]
        workers: Option<usize>,
        /// Learner threads per cell (default: the sweep's config, else chosen per representation; not part of a cell's hash).
        #[arg(long)]
        learner_threads: Option<usize>,
        /// Allow workers + learner threads beyond the cores (a PFR worker needs a fraction of one).
        #[arg(long)]
        oversubscribe: bool,
    },
    /// Scripts that run the sweep elsewhere: `slurm` writes a job array (one task per cell) and
    /// a collect job that waits for it.
    Emit {
        #[command(subcommand)]
        target: EmitTarget,
    },
    /// The sweep's cells: id, status (pending / training at step N / done / stale) and an
    /// estimated wall time from measured rates.
    Plan {
        sweep: PathBuf,
        #[arg(long)]
        json: bool,
    },
}

#[derive(clap::Subcommand, Debug)]
pub enum EmitTarget {
    /// An sbatch job array (`--array`, one task per cell, `--requeue`, a log per task), the
    /// frozen index → cell list beside it, a collect job (afterany) and submit.sh.
    Slurm {
        sweep: PathBuf,
        #[arg(long)]
        partition: Option<String>,
        /// Wall-time limit per task (sbatch's --time).
        #[arg(long, default_value = "01:30:00")]
        time: String,
        /// At most this many tasks at once.
        #[arg(long)]
        max_parallel: Option<usize>,
        /// Where to write the scripts (default: the sweep's folder/slurm).
        #[arg(long)]
        dir: Option<PathBuf>,
        /// The safethrow binary the tasks run (default: this one).
        #[arg(long)]
        binary: Option<PathBuf>,
    },
}

/// The whole sweep's progress: a bar over its cells, how many are done, and the estimated time
/// left from the rates its own cells measured (`sweep plan`'s estimate).
fn overall_progress(spec: &SweepSpec) -> Result<String> {
    let p = plan(spec, Rates::default())?;
    let done = p.cells.iter().filter(|c| c.status == CellStatus::Done).count();
    let total = p.cells.len();
    let filled = (24 * done).checked_div(total).unwrap_or(24);
    Ok(format!(
        "sweep {} [{}{}] {done}/{total} cells done, ~{} left",
        spec.name,
        "#".repeat(filled),
        "-".repeat(24 - filled),
        crate::pipeline::progress_bar::hms(p.remaining_s)
    ))
}

pub fn run(_cfg: Config, what: What) -> Result<()> {
    match what {
        What::Emit { target: EmitTarget::Slurm { sweep, partition, time, max_parallel, dir, binary } } => {
            let path = Config::locate(&sweep);
            let spec = SweepSpec::load(&path)?;
            let binary = match binary {
                Some(b) => b,
                None => std::env::current_exe().context("cannot find this binary's path (pass --binary)")?,
            };
            let workdir = std::env::current_dir().context("cannot read the current folder")?;
            let opt = crate::experiments::slurm::SlurmOptions { partition, time, max_parallel, dir, binary, workdir };
            let e = crate::experiments::slurm::emit(&spec, &path, &opt)?;
            say!(
                "sweep {}: {} array tasks ({} CPUs each) written to {}; submit with `bash {}/submit.sh`",
                spec.name,
                e.cells,
                e.cpus_per_task,
                e.dir.display(),
                e.dir.display()
            )
        }
        What::Collect { sweep, csv, paper } => {
            let spec = SweepSpec::load(&Config::locate(&sweep))?;
            let rows = crate::experiments::sweep::collect(&spec, &crate::experiments::sweep::paper_table(&Config::locate(&paper))?)?;
            if rows.is_empty() {
                bail!("sweep {} has no done cell yet: nothing to collect", spec.name);
            }
            let path = csv.unwrap_or_else(|| Config::locate(&spec.out).join("collect.csv"));
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
            }
            crate::pipeline::atomic_file::replace_atomically(&path, |tmp| {
                let mut w = csv::Writer::from_path(tmp)?;
                for r in &rows {
                    w.serialize(r)?;
                }
                Ok(w.flush()?)
            })?;
            say!("{} rows from {} done cells written to {}", rows.len(), rows.iter().map(|r| &r.cell).collect::<std::collections::BTreeSet<_>>().len(), path.display())
        }
        What::Run { sweep, cells, index, eval_workers, workers: sim_workers, learner_threads, oversubscribe } => {
            let spec = SweepSpec::load(&Config::locate(&sweep))?;
            let all = spec.cells();
            let selected: Vec<_> = match (cells, index) {
                (Some(ids), _) => ids
                    .split(',')
                    .map(|id| all.iter().find(|c| c.id == id.trim()).cloned().ok_or_else(|| anyhow::anyhow!("sweep {} has no cell '{}' (see `sweep plan`)", spec.name, id.trim())))
                    .collect::<Result<_>>()?,
                (None, Some(i)) => match all.get(i) {
                    Some(c) => vec![c.clone()],
                    None => bail!("--index {i} is out of range: sweep {} has cells 0..={}", spec.name, all.len() - 1),
                },
                (None, None) => all.clone(),
            };
            // Every cell shares one thread plan: the base config's, or the one asked for here.
            let mut tc = spec.cell_config(&selected[0])?.train;
            let thread_plan = (sim_workers.is_some() || learner_threads.is_some() || oversubscribe).then(|| ThreadPlan {
                workers: sim_workers.unwrap_or(tc.workers),
                learner_threads: learner_threads.unwrap_or(tc.learner_threads),
                oversubscribe: oversubscribe || tc.oversubscribe,
            });
            if let Some(p) = thread_plan {
                (tc.workers, tc.learner_threads, tc.oversubscribe) = (p.workers, p.learner_threads, p.oversubscribe);
            }
            tc.validate()?;
            tc.check_thread_budget()?;
            // One learner pool for the process: as large as the largest cell's plan asks.
            let (mut pool, mut plans) = (1, std::collections::BTreeSet::new());
            for cell in &selected {
                let mut cfg = spec.cell_config(cell)?;
                if let Some(p) = thread_plan {
                    p.apply(&mut cfg);
                }
                let threads = cfg.train.threads();
                pool = pool.max(threads.learner_threads);
                plans.insert(format!("threads ({} cells): {threads}", cfg.train.repr));
            }
            for p in plans {
                say!("{p}")?;
            }
            // SAFETY: set before any other thread of this process exists.
            unsafe { crate::learning::blas::set_learner_threads(pool) };
            let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed));
            let workers = eval_workers.unwrap_or_else(crate::pipeline::settings::default_workers).max(1);
            let total = selected.len();
            let mut finished = 0usize;
            let complete = run_cells(&spec, &selected, thread_plan, workers, &INTERRUPTED, |event| {
                let f = match event {
                    CellEvent::Finished(f) => f,
                    CellEvent::HeldElsewhere(cell) => return say!("{} is being run by another runner (it holds {}): skipped", cell.id, crate::experiments::sweep::LOCK_FILE),
                };
                finished += 1;
                let cells: Vec<String> = f.evaluation.iter().map(|e| format!("{} K{} {:.3}", e.object, e.obstacles, e.success_rate)).collect();
                let from = if f.continued_from > 0 { format!(" (continued from step {})", f.continued_from) } else { String::new() };
                say!("[{finished}/{total} this run] {} done in {:.0} s{from}: {}", f.cell.id, f.seconds, cells.join(", "))?;
                say!("{}", overall_progress(&spec)?)
            })?;
            let p = plan(&spec, Rates::default())?;
            let left = p.cells.iter().filter(|c| c.status != CellStatus::Done).count();
            if complete {
                say!("sweep {}: {} of {} cells done, ~{:.1} h of work left", spec.name, p.cells.len() - left, p.cells.len(), p.remaining_s / 3600.0)
            } else {
                say!("interrupted: the current cell is checkpointed; `safethrow sweep run {}` continues", sweep.display())
            }
        }
        What::Plan { sweep, json } => {
            let spec = SweepSpec::load(&Config::locate(&sweep))?;
            let p = plan(&spec, Rates::default())?;
            if json {
                return print_json(&p);
            }
            say!("sweep {} → {}: {} cells (validation scenes from seed {}, test scenes from seed {})", p.name, p.out.display(), p.cells.len(), p.validation_seed, p.test_seed)?;
            for c in &p.cells {
                let status = match &c.status {
                    CellStatus::Pending => "pending".to_string(),
                    CellStatus::Training { step } => format!("training at step {step} of {}", c.cell.steps),
                    CellStatus::Done => "done".to_string(),
                    CellStatus::Stale { .. } => "STALE (its folder was made with other settings; refused)".to_string(),
                    CellStatus::BestNotKept => "STALE (kept only its final policy, and validation peaked earlier; refused)".to_string(),
                };
                let rate = c.rate.map_or(String::new(), |r| format!(" ({:.1} steps/s, {})", r.steps_per_s, r.source));
                say!("  {:<34} {:>7} steps, {:>2} eval cells  {:<40} ~{:.0} min{rate}", c.cell.id, c.cell.steps, c.cell.evaluation.len(), status, c.estimated_s / 60.0)?;
            }
            let stale = p.cells.iter().filter(|c| matches!(c.status, CellStatus::Stale { .. })).count();
            let refused = if stale > 0 { format!("; {stale} stale cells not counted: move their folders away to train them again") } else { String::new() };
            say!("remaining: ~{:.1} h (steps/s with one worker; assumed where nothing comparable ran: {:.0} EPR, {:.0} PFR; evaluation {:.0} throws/s){refused}", p.remaining_s / 3600.0, p.rates.epr_steps_per_s, p.rates.pfr_steps_per_s, p.rates.eval_throws_per_s)
        }
    }
}
