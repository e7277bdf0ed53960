//! A sweep file and its cells: the axes, their checks, each cell's id, resolved config and hash.
use crate::config::Config;
use crate::learning::hyperparams::Algo;
use crate::pipeline::settings::{Obstacles, Repr};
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
    /// `sim.fast_path` for every cell, over the base config's (the sweeps whose cells were
    /// trained before the fast path existed pin `false`).
    #[serde(default)]
    pub fast_path: Option<bool>,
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
        let spec: SweepSpec = crate::config::parse_json(&text, format_args!("sweep {}", path.display()))?;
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
        if let Some(fast) = self.fast_path {
            cfg.sim.fast_path = fast;
        }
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
        ThreadPlan::HASHED.apply(&mut cfg);
        let files = task_files_digest(&cfg)?;
        let mut config = serde_json::to_value(&cfg)?;
        // The full simulation is what every cell hashed before `sim.fast_path` existed.
        if !cfg.sim.fast_path
            && let Some(sim) = config.get_mut("sim").and_then(|p| p.as_object_mut())
        {
            sim.remove("fast_path");
        }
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

/// The threads a cell trains on: simulation workers and learner threads (`train` settings that
/// decide speed, not results; see `cell_hash`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreadPlan {
    pub workers: usize,
    pub learner_threads: usize,
    pub oversubscribe: bool,
}

impl ThreadPlan {
    /// The plan every cell hash is taken under: the defaults when cells were first hashed (one
    /// learner thread, workers on the rest), whatever plan the cell ran with.
    pub const HASHED: ThreadPlan = ThreadPlan { workers: 0, learner_threads: 1, oversubscribe: false };

    pub fn apply(&self, cfg: &mut Config) {
        (cfg.train.workers, cfg.train.learner_threads, cfg.train.oversubscribe) = (self.workers, self.learner_threads, self.oversubscribe);
    }
}
