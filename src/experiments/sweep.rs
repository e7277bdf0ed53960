//! Sweeps: a JSON file under `configs/sweeps/` names the axes (algorithm, representation with its
//! grids and training obstacle settings, training object, seed), the training budget per
//! representation, the evaluation grid (objects × obstacle counts × episodes) and the output
//! folder. It expands into cells, each with a stable id derived from its settings (adding a seed
//! adds cells and renumbers none), a resolved config and a hash of everything that decides the
//! cell's result, so a cell folder whose hash no longer matches is stale rather than reused.
//! `safethrow sweep plan` shows the cells, their status and an estimated wall time.
pub use super::sweep_rates::{Rate, Rates};
use super::sweep_rates::KindRates;
use crate::config::Config;
use crate::learning::hyper::Algo;
use crate::pipeline::settings::{Obstacles, Repr};
use crate::task::failure::Failure;
use crate::task::objects::ObjectKind;
use anyhow::{Context, Result, bail, ensure};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A cell's record of what it was started as (its hash decides staleness).
pub const CELL_FILE: &str = "cell.json";
/// Written last, through a temporary file: its presence means the cell is done.
pub const EVALUATION_FILE: &str = "evaluation.csv";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub name: String,
    /// Output folder: one subfolder per cell.
    pub out: PathBuf,
    /// Config applied under every cell's settings (default: the built-in defaults).
    #[serde(default)]
    pub base_config: Option<PathBuf>,
    pub algorithms: Vec<Algo>,
    /// Objects trained on.
    pub objects: Vec<ObjectKind>,
    #[serde(default)]
    pub epr: Option<ReprAxes>,
    #[serde(default)]
    pub pfr: Option<ReprAxes>,
    pub evaluation: EvalGrid,
    /// First scene seed of the validation scenes evaluations during training use ...
    pub validation_seed: u64,
    /// ... and of the test scenes the reported numbers use (nothing else reads them).
    pub test_seed: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReprAxes {
    /// PFR grid sizes (PFR only).
    #[serde(default)]
    pub grids: Vec<usize>,
    /// Training obstacle settings: counts, or `mixed` (PFR only).
    pub train_obstacles: Vec<Obstacles>,
    /// Environment steps per cell.
    pub steps: u64,
    pub seeds: Vec<u64>,
    /// Other seeds for some algorithms (Table I: one seed for TD3- and DDPG-PFR).
    #[serde(default)]
    pub seeds_by_algorithm: BTreeMap<String, Vec<u64>>,
    /// Other budgets for some grids (the grid ablation: grid 30 gets what a ~1.5 h cell allows).
    #[serde(default)]
    pub steps_by_grid: BTreeMap<usize, u64>,
    /// Validation every this many steps, if not the base config's `train.eval_every`: how
    /// finely the best validated policy is picked.
    #[serde(default)]
    pub eval_every: Option<u64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalGrid {
    pub objects: Vec<ObjectKind>,
    /// Obstacle counts (an EPR policy is evaluated at its own count only: it cannot read another).
    pub obstacles: Vec<usize>,
    pub episodes: usize,
}

/// Validation and test scene ranges must lie this far apart.
const SEED_RANGE_GAP: u64 = 10_000_000;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    pub id: String,
    pub algo: Algo,
    pub repr: Repr,
    pub grid: Option<usize>,
    pub train_obstacles: Obstacles,
    pub object: ObjectKind,
    pub seed: u64,
    pub steps: u64,
    /// The (object, obstacle count) pairs this cell is evaluated on, on test scenes.
    pub evaluation: Vec<(ObjectKind, usize)>,
    /// The axis's validation interval, where it sets one.
    pub eval_every: Option<u64>,
}

impl SweepSpec {
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read sweep {}", path.display()))?;
        let spec: SweepSpec = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("sweep {}: {}", path.display(), crate::config::json_error(&e)))?;
        spec.validate().with_context(|| format!("sweep {}", path.display()))?;
        Ok(spec)
    }

    pub fn validate(&self) -> Result<()> {
        ensure!(!self.name.trim().is_empty(), "name is empty");
        nonempty_unique("algorithms", &self.algorithms.iter().map(|a| a.name()).collect::<Vec<_>>())?;
        nonempty_unique("objects", &self.objects.iter().map(|o| o.name()).collect::<Vec<_>>())?;
        nonempty_unique("evaluation.objects", &self.evaluation.objects.iter().map(|o| o.name()).collect::<Vec<_>>())?;
        nonempty_unique("evaluation.obstacles", &self.evaluation.obstacles)?;
        ensure!(self.evaluation.episodes > 0, "evaluation.episodes must be at least 1");
        ensure!(self.epr.is_some() || self.pfr.is_some(), "neither epr nor pfr is given: the sweep has no cells");
        for (name, axes) in [("epr", &self.epr), ("pfr", &self.pfr)] {
            let Some(a) = axes else { continue };
            nonempty_unique(&format!("{name}.train_obstacles"), &a.train_obstacles.iter().map(|o| String::from(*o)).collect::<Vec<_>>())?;
            nonempty_unique(&format!("{name}.seeds"), &a.seeds)?;
            ensure!(a.steps > 0, "{name}.steps must be at least 1");
            for (algo, seeds) in &a.seeds_by_algorithm {
                ensure!(self.algorithms.iter().any(|x| x.name() == algo), "{name}.seeds_by_algorithm names '{algo}', which is not one of the sweep's algorithms");
                nonempty_unique(&format!("{name}.seeds_by_algorithm.{algo}"), seeds)?;
            }
            for (grid, steps) in &a.steps_by_grid {
                ensure!(a.grids.contains(grid), "{name}.steps_by_grid names grid {grid}, which is not one of {name}.grids");
                ensure!(*steps > 0, "{name}.steps_by_grid.{grid} must be at least 1");
            }
            if name == "epr" {
                ensure!(a.grids.is_empty(), "epr.grids: EPR has no grid");
                ensure!(!a.train_obstacles.contains(&Obstacles::Mixed), "epr.train_obstacles: an EPR policy needs a fixed obstacle count, not 'mixed'");
            } else {
                nonempty_unique("pfr.grids", &a.grids)?;
                if let Some(g) = a.grids.iter().find(|&&g| g < crate::config::MIN_GRID) {
                    bail!("pfr.grids: grid {g} is too small (at least {})", crate::config::MIN_GRID);
                }
            }
        }
        let gap = self.validation_seed.abs_diff(self.test_seed);
        ensure!(gap >= SEED_RANGE_GAP, "validation_seed and test_seed are {gap} apart: their scene ranges must not overlap (at least {SEED_RANGE_GAP})");
        Ok(())
    }

    /// Every cell, in a fixed order (algorithm, representation, grid, obstacles, object, seed).
    pub fn cells(&self) -> Vec<Cell> {
        let mut out = Vec::new();
        for &algo in &self.algorithms {
            for (repr, axes) in [(Repr::Epr, &self.epr), (Repr::Pfr, &self.pfr)] {
                let Some(a) = axes else { continue };
                let grids: Vec<Option<usize>> = if repr == Repr::Pfr { a.grids.iter().map(|&g| Some(g)).collect() } else { vec![None] };
                let seeds = a.seeds_by_algorithm.get(algo.name()).unwrap_or(&a.seeds);
                for &grid in &grids {
                    for &train_obstacles in &a.train_obstacles {
                        for &object in &self.objects {
                            for &seed in seeds {
                                let evaluation = self.evaluation_of(repr, train_obstacles);
                                let steps = grid.and_then(|g| a.steps_by_grid.get(&g)).copied().unwrap_or(a.steps);
                                let id = cell_id(algo, repr, grid, train_obstacles, object, seed);
                                out.push(Cell { id, algo, repr, grid, train_obstacles, object, seed, steps, evaluation, eval_every: a.eval_every });
                            }
                        }
                    }
                }
            }
        }
        out
    }

    fn evaluation_of(&self, repr: Repr, train: Obstacles) -> Vec<(ObjectKind, usize)> {
        let counts: Vec<usize> = match (repr, train) {
            (Repr::Epr, Obstacles::Fixed(k)) => self.evaluation.obstacles.iter().copied().filter(|&c| c == k).collect(),
            _ => self.evaluation.obstacles.clone(),
        };
        self.evaluation.objects.iter().flat_map(|&o| counts.iter().map(move |&k| (o, k))).collect()
    }

    /// The config a cell trains with: the base, then the cell's settings and the validation seed.
    pub fn cell_config(&self, cell: &Cell) -> Result<Config> {
        let mut cfg = Config::load(self.base_config.as_deref())?;
        cfg.learner.algo = cell.algo;
        cfg.train.repr = cell.repr;
        if let Some(g) = cell.grid {
            cfg.pfr.grid = g;
        }
        cfg.train.obstacles = cell.train_obstacles;
        cfg.train.object = cell.object;
        cfg.train.seed = cell.seed;
        cfg.train.steps = cell.steps;
        cfg.train.eval_seed = self.validation_seed;
        if let Some(every) = cell.eval_every {
            cfg.train.eval_every = every;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// A hash of everything that decides a cell's result: its resolved config, the contents of
    /// the files it names (the demonstration and the MJCF scene: a changed demonstration under
    /// the same name makes a cell stale), its evaluation grid and test scenes.
    pub fn cell_hash(&self, cell: &Cell) -> Result<String> {
        let mut cfg = self.cell_config(cell)?;
        // The machine's share (threads) is not a setting of the cell: `sweep run --workers
        // --learner-threads` may change it without making finished cells stale.
        ThreadPlan::default().apply(&mut cfg);
        let files = task_files_digest(&cfg)?;
        let mut config = serde_json::to_value(&cfg)?;
        if cell.repr == Repr::Epr {
            // EPR never reads `pfr.state`, and its cells were hashed before the key existed.
            if let Some(pfr) = config.get_mut("pfr").and_then(|p| p.as_object_mut()) {
                pfr.remove("state");
            }
        }
        let key = serde_json::json!({ "config": config, "task_files": files, "evaluation": cell.evaluation, "episodes": self.evaluation.episodes, "test_seed": self.test_seed });
        Ok(format!("{:016x}", fnv1a(serde_json::to_string(&key)?.as_bytes())))
    }
}

/// FNV-1a over the demonstration file and every MJCF file under `mjcf_dir` (sorted by path).
fn task_files_digest(cfg: &Config) -> Result<String> {
    let demo = Config::locate(&cfg.demo_file);
    let mjcf = Config::locate(&cfg.mjcf_dir);
    let mut files = vec![(PathBuf::from("demo"), demo)];
    let mut dirs = vec![mjcf.clone()];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).with_context(|| format!("cannot list {}", dir.display()))? {
            let path = entry?.path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "xml") {
                files.push((path.strip_prefix(&mjcf).unwrap_or(&path).to_path_buf(), path));
            }
        }
    }
    files.sort();
    let mut bytes = Vec::new();
    for (name, path) in files {
        bytes.extend_from_slice(name.to_string_lossy().as_bytes());
        bytes.extend(std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?);
    }
    Ok(format!("{:016x}", fnv1a(&bytes)))
}

fn nonempty_unique<T: Ord + std::fmt::Debug + Clone>(axis: &str, values: &[T]) -> Result<()> {
    ensure!(!values.is_empty(), "{axis} is empty");
    let mut seen = BTreeSet::new();
    for v in values {
        ensure!(seen.insert(v.clone()), "{axis} lists {v:?} twice: that would duplicate cells");
    }
    Ok(())
}

/// A readable id from the cell's settings alone: `sac-pfr15-kmixed-milk-s0`, `td3-epr-k3-milk-s1`.
pub fn cell_id(algo: Algo, repr: Repr, grid: Option<usize>, obstacles: Obstacles, object: ObjectKind, seed: u64) -> String {
    let repr = match (repr, grid) {
        (Repr::Pfr, Some(g)) => format!("pfr{g}"),
        _ => "epr".to_string(),
    };
    format!("{}-{repr}-k{}-{}-s{seed}", algo.name(), String::from(obstacles), object.name())
}

/// 64-bit FNV-1a: a stable hash (std's hashers are not stable across builds).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// What a cell's folder shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "status")]
pub enum CellStatus {
    Pending,
    /// Started, with a checkpoint at this step.
    Training { step: u64 },
    Done,
    /// Its folder was made with other settings (hash recorded, hash now).
    Stale { recorded: String, now: String },
    /// Done before runs kept their best validated policy, and its validation success peaked
    /// before its last evaluation: what it reports is not the best policy's, so it is refused
    /// like a stale cell.
    BestNotKept,
}

/// The record a cell folder keeps of how it was started.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellRecord {
    pub id: String,
    pub hash: String,
    pub commit: String,
}

pub fn cell_status(spec: &SweepSpec, cell: &Cell, dir: &Path) -> Result<CellStatus> {
    let record = dir.join(CELL_FILE);
    if !record.exists() {
        return Ok(CellStatus::Pending);
    }
    let text = std::fs::read_to_string(&record).with_context(|| format!("cannot read {}", record.display()))?;
    let r: CellRecord = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{} is corrupt: {}", record.display(), crate::config::json_error(&e)))?;
    ensure!(r.id == cell.id, "{} belongs to cell '{}', not '{}': a foreign folder", record.display(), r.id, cell.id);
    let now = spec.cell_hash(cell)?;
    if r.hash != now {
        return Ok(CellStatus::Stale { recorded: r.hash, now });
    }
    if dir.join(EVALUATION_FILE).exists() {
        use crate::pipeline::best_policy::{BEST_POLICY, final_is_best};
        if !dir.join(BEST_POLICY).exists() && !final_is_best(dir)? {
            return Ok(CellStatus::BestNotKept);
        }
        return Ok(CellStatus::Done);
    }
    if dir.join(crate::pipeline::trainer::CHECKPOINT).exists() {
        let rows: Vec<crate::pipeline::run_log::ProgressRow> = crate::pipeline::run_log::read_csv(&dir.join(crate::pipeline::run_log::PROGRESS))?;
        return Ok(CellStatus::Training { step: rows.last().map_or(0, |r| r.step) });
    }
    Ok(CellStatus::Pending)
}

#[derive(Debug, Clone, Serialize)]
pub struct PlannedCell {
    pub cell: Cell,
    pub folder: PathBuf,
    pub status: CellStatus,
    pub estimated_s: f64,
    /// The training rate behind `estimated_s` (None for a done cell).
    pub rate: Option<Rate>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    pub name: String,
    pub out: PathBuf,
    pub validation_seed: u64,
    pub test_seed: u64,
    pub cells: Vec<PlannedCell>,
    pub rates: Rates,
    /// Estimated wall time of what is left (s).
    pub remaining_s: f64,
}

/// The plan; a cell's training time uses the rate of its kind (`sweep_rates`: measured where a
/// cell of that kind has run, else scaled from a measured PFR kind, else `rates`).
pub fn plan(spec: &SweepSpec, rates: Rates) -> Result<Plan> {
    let out = Config::locate(&spec.out);
    let all = spec.cells();
    let mut kind_rates = KindRates::measure(&all, &out, rates);
    let mut cells = Vec::new();
    for cell in all {
        let folder = out.join(&cell.id);
        let status = cell_status(spec, &cell, &folder)?;
        let rate = if status == CellStatus::Done { None } else { Some(kind_rates.rate(spec, &cell)?) };
        let done_steps = match status {
            CellStatus::Training { step } => step,
            CellStatus::Done => cell.steps,
            _ => 0,
        };
        let eval_s = if status == CellStatus::Done { 0.0 } else { (cell.evaluation.len() * spec.evaluation.episodes) as f64 / rates.eval_throws_per_s };
        let estimated_s = rate.map_or(0.0, |r| cell.steps.saturating_sub(done_steps) as f64 / r.steps_per_s) + eval_s;
        cells.push(PlannedCell { cell, folder, status, estimated_s, rate });
    }
    let remaining_s = cells.iter().filter(|c| !matches!(c.status, CellStatus::Stale { .. })).map(|c| c.estimated_s).sum();
    Ok(Plan { name: spec.name.clone(), out, validation_seed: spec.validation_seed, test_seed: spec.test_seed, cells, rates, remaining_s })
}

/// The commit this binary was built from, as `git` in its source folder says (or "unknown").
pub fn source_commit() -> String {
    std::process::Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// One finished cell, for the caller's progress line.
pub struct Finished<'a> {
    pub cell: &'a Cell,
    /// The step its training continued from (0: it started from scratch this time).
    pub continued_from: u64,
    pub evaluation: &'a [crate::pipeline::run_dir::GridCell],
    pub seconds: f64,
}

/// Trains and evaluates `cells` in order: a done cell is skipped, a cell with a checkpoint
/// continues from it (its steps continue), one without restarts from scratch, a stale one is an
/// error. A cell is done only once its evaluation on the test scenes is written (through a
/// temporary file, last). Returns false if `interrupt` stopped it (the current cell checkpointed).
/// The threads a cell trains on: simulation workers and learner threads (`train` settings that
/// decide speed, not results; see `cell_hash`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreadPlan {
    pub workers: usize,
    pub learner_threads: usize,
    pub oversubscribe: bool,
}

impl Default for ThreadPlan {
    fn default() -> Self {
        let t = crate::pipeline::settings::TrainConfig::default();
        Self { workers: t.workers, learner_threads: t.learner_threads, oversubscribe: t.oversubscribe }
    }
}

impl ThreadPlan {
    pub fn apply(&self, cfg: &mut Config) {
        (cfg.train.workers, cfg.train.learner_threads, cfg.train.oversubscribe) = (self.workers, self.learner_threads, self.oversubscribe);
    }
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

/// One row of `sweep collect`: a done cell × one of its evaluation cells (test scenes).
#[derive(Debug, Clone, Serialize)]
pub struct CollectRow {
    pub cell: String,
    /// The policy evaluated: "best" (validated best, at `policy_step`) or "final".
    pub policy: &'static str,
    pub policy_step: u64,
    pub algorithm: &'static str,
    pub representation: &'static str,
    /// Empty for EPR.
    pub grid: Option<usize>,
    pub train_obstacles: String,
    pub train_object: &'static str,
    pub object: &'static str,
    pub obstacles: usize,
    pub seed: u64,
    pub steps: u64,
    pub episodes: usize,
    pub success_rate: f64,
    pub ci95_lo: f64,
    pub ci95_hi: f64,
    pub collision_rate: f64,
    pub mean_reward: f64,
    /// The share of test throws with an action component at the box's edge (empty for cells
    /// evaluated before the column).
    pub at_edge: Option<f64>,
    pub train_wall_s: f64,
    /// First step whose validation success reached 90 % of the last validation success.
    pub steps_to_90pct_of_final: Option<u64>,
    /// The paper's Table I success for this algorithm, representation and evaluation cell (milk
    /// and the unseen objects alike), and the first step whose validation success (training
    /// object and count) reached the paper's milk number for the training count (None for
    /// `mixed`, which the paper's table has no single number for, or if never reached).
    pub paper_success: Option<f64>,
    pub steps_to_paper_milk: Option<u64>,
    pub validation_seed: u64,
    pub test_seed: u64,
    /// Failed test throws per cause (`task::failure`, in its order).
    pub failed_invalid: usize,
    pub failed_arm_hit_obstacle: usize,
    pub failed_hit_obstacle_in_flight: usize,
    pub failed_hit_obstacle_near_basket: usize,
    pub failed_clipped_by_gripper: usize,
    pub failed_bounced_or_rolled_out: usize,
    pub failed_short: usize,
    pub failed_long: usize,
    pub failed_wide: usize,
}

#[derive(Debug, Clone, Deserialize)]
struct PaperRow {
    algorithm: String,
    obstacles: usize,
    object: String,
    representation: String,
    success: f64,
}

/// The paper's Table I (configs/paper/table1.csv): (algorithm, obstacles, object, repr) → success.
pub fn paper_table(path: &Path) -> Result<BTreeMap<(String, usize, String, String), f64>> {
    let mut r = csv::ReaderBuilder::new().comment(Some(b'#')).from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    r.deserialize::<PaperRow>()
        .map(|row| {
            let row = row.with_context(|| format!("malformed row in {}", path.display()))?;
            Ok(((row.algorithm, row.obstacles, row.object, row.representation), row.success))
        })
        .collect()
}

/// One tidy table of every done cell's evaluation, with its training time and learning speed.
pub fn collect(spec: &SweepSpec, paper: &BTreeMap<(String, usize, String, String), f64>) -> Result<Vec<CollectRow>> {
    use crate::pipeline::run_log::{EVAL, EvalRow, PROGRESS, ProgressRow, read_csv};
    let out = Config::locate(&spec.out);
    let mut rows = Vec::new();
    for cell in spec.cells() {
        let dir = out.join(&cell.id);
        if cell_status(spec, &cell, &dir)? != CellStatus::Done {
            continue;
        }
        let repr = if cell.repr == Repr::Pfr { "pfr" } else { "epr" };
        let progress: Vec<ProgressRow> = read_csv(&dir.join(PROGRESS))?;
        let validation: Vec<EvalRow> = read_csv(&dir.join(EVAL))?;
        let last = validation.last().map_or(f64::NAN, |e| e.success_rate);
        let first_reaching = |target: f64| validation.iter().find(|e| e.success_rate >= target).map(|e| e.step);
        let paper_milk = match cell.train_obstacles {
            Obstacles::Fixed(k) => paper.get(&(cell.algo.name().to_string(), k, "milk".to_string(), repr.to_string())).copied(),
            Obstacles::Mixed => None,
        };
        let (policy, policy_step) = match crate::pipeline::best_policy::read_record(&dir)? {
            Some(b) => ("best", b.step),
            None => ("final", validation.last().map_or(cell.steps, |e| e.step)),
        };
        for g in crate::pipeline::run_dir::read_grid_csv(&dir.join(EVALUATION_FILE))? {
            let object = g.object;
            let failed = |cause: Failure| g.failures.get(cause.name()).copied().unwrap_or(0);
            rows.push(CollectRow {
                cell: cell.id.clone(),
                policy,
                policy_step,
                algorithm: cell.algo.name(),
                representation: repr,
                grid: cell.grid,
                train_obstacles: String::from(cell.train_obstacles),
                train_object: cell.object.name(),
                object: object.name(),
                obstacles: g.obstacles,
                seed: cell.seed,
                steps: cell.steps,
                episodes: g.episodes,
                success_rate: g.success_rate,
                ci95_lo: g.ci95[0],
                ci95_hi: g.ci95[1],
                collision_rate: g.collision_rate,
                mean_reward: g.mean_reward,
                at_edge: g.at_edge,
                train_wall_s: progress.last().map_or(f64::NAN, |p| p.wall_s),
                steps_to_90pct_of_final: first_reaching(0.9 * last),
                paper_success: paper.get(&(cell.algo.name().to_string(), g.obstacles, object.name().to_string(), repr.to_string())).copied(),
                steps_to_paper_milk: paper_milk.and_then(first_reaching),
                validation_seed: spec.validation_seed,
                test_seed: spec.test_seed,
                failed_invalid: failed(Failure::Invalid),
                failed_arm_hit_obstacle: failed(Failure::ArmHitObstacle),
                failed_hit_obstacle_in_flight: failed(Failure::HitObstacleInFlight),
                failed_hit_obstacle_near_basket: failed(Failure::HitObstacleNearBasket),
                failed_clipped_by_gripper: failed(Failure::ClippedByGripper),
                failed_bounced_or_rolled_out: failed(Failure::BouncedOrRolledOut),
                failed_short: failed(Failure::Short),
                failed_long: failed(Failure::Long),
                failed_wide: failed(Failure::Wide),
            });
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(json: &str) -> Result<SweepSpec> {
        let s: SweepSpec = serde_json::from_str(json).map_err(|e| anyhow::anyhow!("{e}"))?;
        s.validate()?;
        Ok(s)
    }

    const SMALL: &str = r#"{"name": "t", "out": "OUT", "algorithms": ["sac", "td3"], "objects": ["milk"],
        "epr": {"train_obstacles": ["0", "3"], "steps": 200, "seeds": [0, 1]},
        "pfr": {"grids": [10], "train_obstacles": ["mixed"], "steps": 300, "seeds": [0, 1], "seeds_by_algorithm": {"td3": [0]}},
        "evaluation": {"objects": ["milk", "banana"], "obstacles": [0, 3], "episodes": 20},
        "validation_seed": 900000000, "test_seed": 800000000}"#;

    #[test]
    fn cells_expand_with_stable_ids() {
        let s = spec(SMALL).unwrap();
        let cells = s.cells();
        let ids: Vec<&str> = cells.iter().map(|c| c.id.as_str()).collect();
        // SAC: 2 EPR counts × 2 seeds + 2 PFR seeds; TD3: 4 EPR + 1 PFR (its own seeds).
        assert_eq!(cells.len(), 11, "{ids:?}");
        assert!(ids.contains(&"sac-pfr10-kmixed-milk-s1") && ids.contains(&"td3-epr-k3-milk-s0") && !ids.contains(&"td3-pfr10-kmixed-milk-s1"));
        // An EPR policy is evaluated at its own count only; PFR at every count.
        let epr3 = cells.iter().find(|c| c.id == "sac-epr-k3-milk-s0").unwrap();
        assert_eq!(epr3.evaluation, vec![(ObjectKind::Milk, 3), (ObjectKind::Banana, 3)]);
        assert_eq!(cells.iter().find(|c| c.id == "sac-pfr10-kmixed-milk-s0").unwrap().evaluation.len(), 4);
        // Adding a seed adds cells and changes no other cell's id or hash.
        let more = spec(&SMALL.replace(r#""seeds": [0, 1]},"#, r#""seeds": [0, 1, 2]},"#)).unwrap();
        for c in &cells {
            let again = more.cells().into_iter().find(|d| d.id == c.id).expect("still there");
            assert_eq!(s.cell_hash(c).unwrap(), more.cell_hash(&again).unwrap(), "{}", c.id);
        }
        assert_eq!(more.cells().len(), 15, "a third EPR seed adds 2 counts × 2 algorithms");
    }

    #[test]
    fn a_grid_can_have_its_own_budget() {
        let two_grids = SMALL.replace(r#""grids": [10]"#, r#""grids": [10, 30], "steps_by_grid": {"30": 120}"#);
        let s = spec(&two_grids).unwrap();
        let steps = |id: &str| s.cells().into_iter().find(|c| c.id == id).unwrap().steps;
        assert_eq!((steps("sac-pfr10-kmixed-milk-s0"), steps("sac-pfr30-kmixed-milk-s0")), (300, 120));
        let err = spec(&SMALL.replace(r#""grids": [10]"#, r#""grids": [10], "steps_by_grid": {"20": 120}"#)).unwrap_err().to_string();
        assert!(err.contains("pfr.steps_by_grid names grid 20"), "{err}");
    }

    #[test]
    fn a_changed_setting_changes_the_hash() {
        let s = spec(SMALL).unwrap();
        let c = &s.cells()[0];
        let other = spec(&SMALL.replace(r#""episodes": 20"#, r#""episodes": 30"#)).unwrap();
        assert_ne!(s.cell_hash(c).unwrap(), other.cell_hash(&other.cells()[0]).unwrap());
        let longer = spec(&SMALL.replace(r#""steps": 200"#, r#""steps": 400"#)).unwrap();
        assert_ne!(s.cell_hash(c).unwrap(), longer.cell_hash(&longer.cells()[0]).unwrap());
    }

    #[test]
    fn a_changed_demonstration_under_the_same_name_changes_the_hash() {
        let dir = std::env::temp_dir().join(format!("safethrow-hash-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let demo = dir.join("demo.csv");
        let base = dir.join("base.json");
        std::fs::write(&base, format!(r#"{{"demo_file": "{}"}}"#, demo.display())).unwrap();
        let s = spec(&SMALL.replace(r#""name": "t","#, &format!(r#""name": "t", "base_config": "{}","#, base.display()))).unwrap();
        let c = &s.cells()[0];
        std::fs::copy(Config::locate(Path::new("configs/demos/throw_demo.csv")), &demo).unwrap();
        let before = s.cell_hash(c).unwrap();
        std::fs::copy(Config::locate(Path::new("configs/demos/overhand_high_release.csv")), &demo).unwrap();
        let after = s.cell_hash(c).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_ne!(before, after);
    }

    /// What rides beside the PFR grid decides PFR cells only: old PFR cells become stale, EPR
    /// cells (made before the key existed) keep their hashes.
    #[test]
    fn the_pfr_state_changes_pfr_hashes_only() {
        let dir = std::env::temp_dir().join(format!("safethrow-hash-pfr-state-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("base.json");
        std::fs::write(&base, r#"{"pfr": {"state": "kernel_object"}}"#).unwrap();
        let s = spec(SMALL).unwrap();
        let old = spec(&SMALL.replace(r#""name": "t","#, &format!(r#""name": "t", "base_config": "{}","#, base.display()))).unwrap();
        for (now, before) in s.cells().iter().zip(old.cells()) {
            let (a, b) = (s.cell_hash(now).unwrap(), old.cell_hash(&before).unwrap());
            match now.repr {
                Repr::Epr => assert_eq!(a, b, "{}", now.id),
                Repr::Pfr => assert_ne!(a, b, "{}", now.id),
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Threads decide speed, not results: a base config with another thread plan gives the same
    /// hashes (so `sweep run --learner-threads` leaves finished cells done).
    #[test]
    fn the_thread_plan_is_not_part_of_the_hash() {
        let dir = std::env::temp_dir().join(format!("safethrow-hash-threads-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("base.json");
        std::fs::write(&base, r#"{"train": {"workers": 1, "learner_threads": 2, "oversubscribe": true}}"#).unwrap();
        let s = spec(SMALL).unwrap();
        let threaded = spec(&SMALL.replace(r#""name": "t","#, &format!(r#""name": "t", "base_config": "{}","#, base.display()))).unwrap();
        for (a, b) in s.cells().iter().zip(threaded.cells().iter()) {
            assert_eq!(s.cell_hash(a).unwrap(), threaded.cell_hash(b).unwrap(), "{}", a.id);
        }
    }

    #[test]
    fn bad_sweeps_are_refused_naming_the_key() {
        let err = |json: String| format!("{:#}", spec(&json).unwrap_err());
        assert!(err(SMALL.replace(r#""episodes": 20"#, r#""episodes": 20, "epsiodes": 3"#)).contains("epsiodes"));
        assert!(err(SMALL.replace(r#""algorithms": ["sac", "td3"]"#, r#""algorithms": []"#)).contains("algorithms is empty"));
        assert!(err(SMALL.replace(r#""algorithms": ["sac", "td3"]"#, r#""algorithms": ["sac", "sac"]"#)).contains("twice"));
        assert!(err(SMALL.replace(r#""train_obstacles": ["0", "3"]"#, r#""train_obstacles": ["mixed"]"#)).contains("fixed obstacle count"));
        assert!(err(SMALL.replace(r#""grids": [10]"#, r#""grids": [4]"#)).contains("too small"));
        assert!(err(SMALL.replace(r#""test_seed": 800000000"#, r#""test_seed": 900000100"#)).contains("must not overlap"));
        assert!(err(SMALL.replace(r#"{"td3": [0]}"#, r#"{"ppo": [0]}"#)).contains("'ppo'"));
    }

    #[test]
    fn the_plan_reads_each_cells_folder() {
        let dir = std::env::temp_dir().join(format!("safethrow-sweep-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let s = spec(&SMALL.replace("OUT", dir.to_str().unwrap())).unwrap();
        let cells = s.cells();
        let write_record = |c: &Cell, hash: &str| {
            let d = dir.join(&c.id);
            std::fs::create_dir_all(&d).unwrap();
            let r = CellRecord { id: c.id.clone(), hash: hash.to_string(), commit: "test".into() };
            std::fs::write(d.join(CELL_FILE), serde_json::to_string(&r).unwrap()).unwrap();
            d
        };
        let d0 = write_record(&cells[0], &s.cell_hash(&cells[0]).unwrap());
        std::fs::write(d0.join(EVALUATION_FILE), "x\n").unwrap();
        let d1 = write_record(&cells[1], &s.cell_hash(&cells[1]).unwrap());
        std::fs::write(d1.join(crate::pipeline::trainer::CHECKPOINT), "").unwrap();
        std::fs::write(d1.join(crate::pipeline::run_log::PROGRESS), "step,wall_s,episodes,invalid,updates,success_rate,collision_rate,mean_reward,critic_loss,actor_loss,ent_coef,throws_per_s,updates_per_s\n1500,15,1500,0,1400,0,0,0,0,0,0,100,90\n").unwrap();
        write_record(&cells[2], "0000000000000000");
        let d3 = write_record(&cells[3], "x");
        std::fs::write(d3.join(CELL_FILE), r#"{"id": "someone-else", "hash": "x", "commit": "y"}"#).unwrap();
        let e = format!("{:#}", plan(&s, Rates::default()).unwrap_err());
        assert!(e.contains("a foreign folder"), "{e}");
        std::fs::remove_dir_all(&d3).unwrap();
        let p = plan(&s, Rates::default()).unwrap();
        assert_eq!(p.cells[0].status, CellStatus::Done);
        assert_eq!(p.cells[1].status, CellStatus::Training { step: 1500 });
        assert!(matches!(p.cells[2].status, CellStatus::Stale { .. }));
        assert_eq!(p.cells[3].status, CellStatus::Pending);
        assert_eq!(p.cells[0].estimated_s, 0.0);
        // Its 200 steps are done (1500 logged, beyond the budget), so only evaluation is left:
        // 2 × 20 throws at 260/s ...
        assert!((p.cells[1].estimated_s - 40.0 / 260.0).abs() < 1e-9, "{}", p.cells[1].estimated_s);
        // ... and a pending cell of the same kind takes the 100 steps/s that log measured.
        assert!((p.cells[3].estimated_s - (200.0 / 100.0 + 40.0 / 260.0)).abs() < 1e-9, "{}", p.cells[3].estimated_s);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
