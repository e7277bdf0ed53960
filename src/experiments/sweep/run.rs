//! `sweep run`: trains and evaluates cells in order, each under its lock. A done cell is
//! skipped, a cell with a checkpoint continues from it (its steps continue), one without
//! restarts from scratch, a stale one is an error. A cell is done only once its evaluation on the
//! test scenes is written (through a temporary file, last).
use super::spec::*;
use super::status::*;
use crate::config::Config;
use anyhow::{Context, Result, bail};
use std::path::Path;

/// The commit this binary was built from (the last one that changed its sources), stamped in by
/// build.rs (`+changes` when its sources differed from it; "unknown" outside a git checkout). A copy of the binary run
/// later, after the repository moved on, still names its own build.
pub fn source_commit() -> String {
    env!("SAFETHROW_BUILD_COMMIT").to_string()
}

/// One finished cell, for the caller's progress line.
pub struct Finished<'a> {
    pub cell: &'a Cell,
    /// The step its training continued from (0: it started from scratch this time).
    pub continued_from: u64,
    pub evaluation: &'a [crate::pipeline::run_dir::GridCell],
    pub seconds: f64,
}

/// Held while a runner trains or evaluates a cell: an advisory lock on this file in the cell's
/// folder, released by the kernel when the runner's process ends however it ends, so a crashed
/// runner never leaves a stale lock.
pub const LOCK_FILE: &str = "cell.lock";

/// What `run_cells` reports after each cell it did not skip as done.
pub enum CellEvent<'a> {
    Finished(Finished<'a>),
    /// Another runner (another `sweep run`, a requeued or duplicated array task) holds the cell.
    HeldElsewhere(&'a Cell),
}

/// Takes the cell's lock if no other runner holds it (None if one does).
fn lock_cell(dir: &Path) -> Result<Option<std::fs::File>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&path).with_context(|| format!("cannot open {}", path.display()))?;
    match file.try_lock() {
        Ok(()) => Ok(Some(file)),
        Err(std::fs::TryLockError::WouldBlock) => Ok(None),
        Err(std::fs::TryLockError::Error(e)) => Err(e).with_context(|| format!("cannot lock {}", path.display())),
    }
}

/// Trains and evaluates `cells` in order (see the module), each under its lock: a cell another
/// runner holds is skipped and reported. `threads`, when given, replaces each cell's thread plan.
pub fn run_cells(
    spec: &SweepSpec,
    cells: &[Cell],
    threads: Option<ThreadPlan>,
    eval_workers: usize,
    interrupt: &std::sync::atomic::AtomicBool,
    mut on_event: impl FnMut(CellEvent) -> Result<()>,
) -> Result<bool> {
    use crate::pipeline::best_policy::PolicyChoice;
    use crate::pipeline::run_dir::{Conditions, evaluate_grid, prepare_out, read_run_config, train_in, write_grid_csv};
    use crate::pipeline::trainer::Trainer;
    use std::sync::atomic::Ordering;
    let out = Config::locate(&spec.out);
    let commit = source_commit();
    for cell in cells {
        let dir = out.join(&cell.id);
        let started = std::time::Instant::now();
        let mut continued_from = 0;
        // The status is read under the lock: the runner that held it may have finished the cell.
        let Some(_lock) = lock_cell(&dir)? else {
            on_event(CellEvent::HeldElsewhere(cell))?;
            continue;
        };
        match cell_status(spec, cell, &dir)? {
            CellStatus::Done => continue,
            CellStatus::Stale { recorded, now } => {
                bail!("cell {} in {} was made with other settings (hash {recorded}, the sweep now gives {now}): move it away or restore the sweep", cell.id, dir.display())
            }
            CellStatus::BestNotKept => {
                bail!("cell {} in {} kept only its final policy, but its validation success peaked before its last evaluation: move it away to train it again", cell.id, dir.display())
            }
            CellStatus::Training { .. } => {
                let mut cfg = read_run_config(&dir)?;
                cfg.train.steps = cell.steps;
                if let Some(plan) = threads {
                    plan.apply(&mut cfg);
                }
                continued_from = Trainer::checkpointed_steps(&dir)?;
                if continued_from < cell.steps {
                    train_in(&cfg, &dir, true, interrupt).with_context(|| format!("cell {}", cell.id))?;
                }
            }
            _ => {
                // Nothing to continue from: start (again) from scratch.
                prepare_out(&dir, true)?;
                let record = CellRecord { id: cell.id.clone(), hash: spec.cell_hash(cell)?, commit: commit.clone() };
                crate::pipeline::atomic_file::replace_atomically(&dir.join(CELL_FILE), |tmp| Ok(std::fs::write(tmp, serde_json::to_string_pretty(&record)? + "\n")?))?;
                let mut cfg = spec.cell_config(cell)?;
                if let Some(plan) = threads {
                    plan.apply(&mut cfg);
                }
                train_in(&cfg, &dir, false, interrupt).with_context(|| format!("cell {}", cell.id))?;
            }
        }
        if interrupt.load(Ordering::Relaxed) {
            return Ok(false);
        }
        let evaluation = evaluate_grid(&dir, &cell.evaluation, spec.evaluation.episodes, spec.test_seed, eval_workers, false, &Conditions::default(), false, PolicyChoice::Best)?;
        write_grid_csv(&dir.join(EVALUATION_FILE), &evaluation)?;
        on_event(CellEvent::Finished(Finished { cell, continued_from, evaluation: &evaluation, seconds: started.elapsed().as_secs_f64() }))?;
    }
    Ok(true)
}
