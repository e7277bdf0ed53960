//! The resolved configuration. One struct flows from `configs/*.json` (unknown keys are errors)
//! and CLI overrides into every command, and is written into every run's output.
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use crate::learning::hyperparams::LearnerConfig;
pub use crate::pipeline::settings::TrainConfig;
pub use crate::task::demo_format::DemoFormat;
pub use crate::task::execution::ExecutionConfig;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Folder holding scene.xml and throw_<object>.xml.
    pub mjcf_dir: PathBuf,
    /// The kinesthetic demonstration (a UR RTDE recording) the kernel is fitted from ...
    pub demo_file: PathBuf,
    /// ... and how to read it: joint columns and where the release shows.
    pub demo: DemoFormat,
    pub sim: SimConfig,
    pub action_box: ActionBoxConfig,
    pub scene: SceneConfig,
    pub pfr: PfrConfig,
    pub learner: LearnerConfig,
    pub train: TrainConfig,
    /// The real robot's error sources (Table II in simulation); all off by default.
    pub perturb: PerturbConfig,
    /// Extension: a new instance of the training object every training episode (evaluations
    /// throw it as modelled). Off by default, the paper's protocol; left out of a written config
    /// while off.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub object_randomization: Option<ObjectRandomization>,
    /// Execution errors of the throw, zero-mean per episode, in training and evaluation
    /// (`task::execution`; `configs/lab_workspace.json`). Off by default, and left out of a
    /// written config while off, so the runs and cells made before it keep their hashes.
    #[serde(skip_serializing_if = "ExecutionConfig::is_off")]
    pub execution: ExecutionConfig,
}

/// Ranges the training object is drawn from, uniformly and independently per episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectRandomization {
    /// Mass times a factor in [min, max].
    pub mass: [f64; 2],
    /// Every length of the object times a factor in [min, max] (primitive geoms only).
    pub size: [f64; 2],
    /// Centre of mass moved by up to this along each of the object's axes (m).
    pub com_shift: f64,
    /// Sliding friction of its contacts times a factor in [min, max].
    pub friction: [f64; 2],
}

/// Error sources of the real robot, applied to every scene `reset` draws when set
/// (`configs/perturb/*.json`, whose README cites each level). All zero by default: the paper's
/// simulated protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerturbConfig {
    /// Depth noise of the camera that locates basket and obstacles: a Gaussian error of standard
    /// deviation `depth_noise_per_m2 · r²` (m) along the line of sight at range r (m).
    pub depth_noise_per_m2: f64,
    /// Where that camera is (base frame, m): the head of the torso.
    pub camera: [f64; 3],
    /// Gripper latency added to every release (s), plus a uniform jitter in [0, release_jitter].
    pub release_delay: f64,
    pub release_jitter: f64,
    /// The object's pose in the gripper differs from the modelled grasp by a Gaussian shift of
    /// this standard deviation (m) along each of the two axes the fingers do not centre (the
    /// approach axis and the pads' width) ...
    #[serde(skip_serializing_if = "is_zero")]
    pub grasp_shift_sd: f64,
    /// ... and a Gaussian tilt of this standard deviation (degrees) about the closing axis.
    /// (Both are left out of a written config while zero, so the configs and sweep-cell hashes
    /// of runs made before they existed stay as they were.)
    #[serde(skip_serializing_if = "is_zero")]
    pub grasp_tilt_sd_deg: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for PerturbConfig {
    fn default() -> Self {
        // mjcf/dual_ur5e.xml: torso_head.
        Self { depth_noise_per_m2: 0.0, camera: [0.0, 0.0, 1.21], release_delay: 0.0, release_jitter: 0.0, grasp_shift_sd: 0.0, grasp_tilt_sd_deg: 0.0 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// MuJoCo timestep in seconds (checked against a 1 ms reference by the fidelity test).
    pub timestep: f64,
    /// The object counts as resting below this speed (m/s) ...
    pub rest_speed: f64,
    /// ... held for this long (s).
    pub rest_time: f64,
    /// Hard cap on simulated time after release (s).
    pub post_release_cap: f64,
    /// The object has left the workspace outside this box (base frame, metres).
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    /// Once the object has left the hand and the arm provably cannot reach an obstacle, go on
    /// with the object and the static scene alone (`task::fast_path`; docs/simulation.md).
    /// False: the whole dual-arm model to the end of every throw, as every result made before
    /// the key existed (a sweep cell's hash leaves the key out while it is false).
    pub fast_path: bool,
    /// On the fast path, the swing before the release steps at this many model timesteps a
    /// step, back to one a step `SWING_FINE_LEAD` before the release (`task::throw`). 1 (the
    /// default, left out of a written config) steps the swing as the full simulation does.
    #[serde(skip_serializing_if = "is_one")]
    pub swing_timestep_factor: u32,
    /// On the fast path, the full model's steps skip contact detection where it provably finds
    /// nothing (`sim::ContactGate`): the same physics bit for bit, cheaper. True (the default)
    /// is left out of a written config, so no cell's hash moves; false only to measure it.
    #[serde(skip_serializing_if = "is_true")]
    pub contact_gate: bool,
}

fn is_true(v: &bool) -> bool {
    *v
}

fn is_one(v: &u32) -> bool {
    *v == 1
}

/// The box of kernel parameters the action a in [-1, 1]^4 maps onto, as half-widths around the
/// demonstration's own values, so a = 0 reproduces the demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionBoxConfig {
    /// j_i = demo j_i ± this (rad).
    pub pan_start_halfwidth: f64,
    /// j_f = demo j_f ± this (rad).
    pub pan_end_halfwidth: f64,
    /// t_r / θ = demo fraction ± this: the release always falls inside the motion.
    pub release_fraction_halfwidth: f64,
    /// θ = demo θ ± this (s).
    pub duration_halfwidth: f64,
    /// The second component sets the pan's sweep instead of where it ends: j_f = j_i + demo
    /// (j_f − j_i) ± `pan_end_halfwidth`. A wide pan range then aims the throw without asking
    /// for sweeps the UR5e cannot make; the box is a parallelogram in (j_i, j_f). Off (the
    /// paper's box) by default and left out of a written config while off.
    #[serde(skip_serializing_if = "is_false")]
    pub pan_end_relative: bool,
}

fn is_false(v: &bool) -> bool {
    !*v
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneConfig {
    /// Region the basket centre is drawn from: [x_min, x_max], [y_min, y_max] (base frame, m).
    pub basket_x: [f64; 2],
    pub basket_y: [f64; 2],
    /// Placement region of obstacles; the PFR grid covers it.
    pub region_x: [f64; 2],
    pub region_y: [f64; 2],
    /// Half-size of the one obstacle model (m), as in the paper.
    pub obstacle_half_size: [f64; 3],
    /// Extension: draw each obstacle's half-size uniformly between these instead (EPR then
    /// appends each obstacle's half-size).
    pub random_obstacle_sizes: Option<[[f64; 3]; 2]>,
    /// Free floor kept between obstacle footprints, and around the basket (m).
    pub obstacle_gap: f64,
    pub basket_gap: f64,
    /// The basket's width relative to the model's 0.45 m inside (the paper's real-robot test
    /// also used one 1.5x wider); its height and walls stay. Applied when the MJCF is loaded.
    pub basket_scale: f64,
    /// In one-obstacle scenes, this share puts the obstacle on the line from the throwing arm's
    /// base to the basket, two thirds of the way, within ±0.05 m (as the predecessor paper,
    /// arXiv 2210.00609, did); where it would overlap the basket it is placed at random.
    /// Zero by default and left out of a written config while zero.
    #[serde(skip_serializing_if = "is_zero")]
    pub on_line_share: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PfrConfig {
    /// Grid size M (M x M cells over the placement region).
    pub grid: usize,
    /// Length scale of the basket's attraction (m).
    pub basket_length_scale: f64,
    /// Reach of an obstacle's repulsion beyond its footprint (m); it falls smoothly to zero there.
    pub obstacle_reach: f64,
    /// Obstacle height whose repulsion has amplitude 1 (m); lower obstacles repel less.
    pub reference_height: f64,
    /// The values beside the grid (see `PfrState`).
    pub state: PfrState,
}

/// What the PFR state carries beside the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PfrState {
    /// The paper's "State Representation": every state holds the kernel block, the object's and
    /// the basket's positions and their distances (d, d_x, d_y), 13 values; the variants differ
    /// only in how obstacles are represented (the basket is in the grid as well).
    Paper,
    /// The kernel block and the object's position only (7 values): what runs made before
    /// `pfr.state` existed read. Constant for one object, so the grid is all that varies.
    KernelObject,
}

impl PfrState {
    /// How many of the EPR row's leading values ride beside the grid.
    pub fn extra(self) -> usize {
        match self {
            PfrState::Paper => 13,
            PfrState::KernelObject => 7,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Self {
            mjcf_dir: PathBuf::from("mjcf"),
            demo_file: PathBuf::from("configs/demos/throw_demo.csv"),
            demo: DemoFormat::default(),
            sim: SimConfig::default(),
            action_box: ActionBoxConfig::default(),
            scene: SceneConfig::default(),
            pfr: PfrConfig::default(),
            learner: LearnerConfig::default(),
            train: TrainConfig::default(),
            perturb: PerturbConfig::default(),
            object_randomization: None,
            execution: ExecutionConfig::default(),
        }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            timestep: 0.002,
            rest_speed: 0.05,
            rest_time: 0.1,
            post_release_cap: 3.0,
            workspace_min: [-1.5, -2.5, -0.1],
            workspace_max: [4.0, 3.0, 5.0],
            fast_path: true,
            swing_timestep_factor: 1,
            contact_gate: true,
        }
    }
}

impl Default for ActionBoxConfig {
    fn default() -> Self {
        Self { pan_start_halfwidth: 0.35, pan_end_halfwidth: 0.35, release_fraction_halfwidth: 0.1, duration_halfwidth: 0.15, pan_end_relative: false }
    }
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            basket_x: [1.3, 2.1],
            basket_y: [0.0, 0.8],
            region_x: [1.0, 2.4],
            region_y: [-0.4, 1.2],
            obstacle_half_size: [0.2, 0.2, 0.35],
            random_obstacle_sizes: None,
            obstacle_gap: 0.02,
            basket_gap: 0.02,
            basket_scale: 1.0,
            on_line_share: 0.0,
        }
    }
}

impl Default for PfrConfig {
    fn default() -> Self {
        Self { grid: 15, basket_length_scale: 0.25, obstacle_reach: 0.12, reference_height: 0.7, state: PfrState::Paper }
    }
}

/// The smallest grid two unpadded 3x3 convolutions accept.
pub const MIN_GRID: usize = 5;

/// The largest grid accepted: 200×200 cells (the paper uses 10–20, tests go to 30) already make
/// a CNN input of 40k values per throw; a larger M is a typo, and the field's allocation grows as
/// M², so it is refused before anything is built.
pub const MAX_GRID: usize = 200;

/// `text` parsed as JSON into a `T`, or a one-line error "`what`: the problem, line L column C".
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, what: impl std::fmt::Display) -> Result<T> {
    serde_json::from_str(text).map_err(|e| anyhow::anyhow!("{what}: {}", json_error(&e)))
}

/// The key by which a config file starts from another (a variant stays a few lines, not a copy).
const EXTENDS: &str = "extends";
/// Longer chains than this are taken for a loop.
const MAX_EXTENDS: usize = 8;

/// `raw` (read from `path`) laid over the file its `extends` names, itself resolved first.
fn extended(mut raw: serde_json::Value, path: &Path, depth: usize) -> Result<serde_json::Value> {
    let Some(parent) = raw.as_object_mut().and_then(|o| o.remove(EXTENDS)) else {
        return Ok(raw);
    };
    let Some(parent) = parent.as_str() else {
        bail!("config {}: \"{EXTENDS}\" must be the path of a config file, got {parent}", path.display());
    };
    if depth >= MAX_EXTENDS {
        bail!("config {}: more than {MAX_EXTENDS} files extend one another (a loop?)", path.display());
    }
    let parent = path.parent().unwrap_or(Path::new("")).join(parent);
    let text = std::fs::read_to_string(&parent).with_context(|| format!("config {}: cannot read {}, which it extends", path.display(), parent.display()))?;
    let base = parse_json(&text, format_args!("config {}", parent.display()))?;
    let mut base = extended(base, &parent, depth + 1)?;
    lay_over(&mut base, raw);
    Ok(base)
}

/// Tables merge key by key; any other value replaces the one under it.
fn lay_over(base: &mut serde_json::Value, top: serde_json::Value) {
    match (base, top) {
        (serde_json::Value::Object(b), serde_json::Value::Object(t)) => {
            for (k, v) in t {
                match b.get_mut(&k) {
                    Some(slot) => lay_over(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// A JSON error's text on one line: a key or value quoted in it keeps its control characters
/// escaped (a key holding a newline would otherwise break the error line in two).
pub fn json_error(e: &serde_json::Error) -> String {
    let mut out = String::new();
    for c in e.to_string().chars() {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

impl Config {
    /// Reads a JSON config; missing keys take defaults, unknown keys are errors naming the key.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read config {}", path.display()))?;
        Self::from_text(&text, path)
    }

    /// `from_file` on text already read from `path` (named in errors). A file holding
    /// `"extends": "OTHER.json"` (relative to its own folder) is laid over OTHER, key by key.
    pub fn from_text(text: &str, path: &Path) -> Result<Self> {
        let what = format!("config {}", path.display());
        let raw: serde_json::Value = parse_json(text, &what)?;
        let cfg: Config = if raw.get(EXTENDS).is_some() {
            serde_json::from_value(extended(raw, path, 0)?).map_err(|e| anyhow::anyhow!("{what}: {}", json_error(&e)))?
        } else {
            // From the text, not the value: serde's errors then give the line.
            parse_json(text, &what)?
        };
        cfg.validate().with_context(|| format!("config {}", path.display()))?;
        Ok(cfg)
    }

    /// Loads `path` if given, else the defaults.
    pub fn load(path: Option<&Path>) -> Result<Self> {
        match path {
            Some(p) => Self::from_file(p),
            None => Ok(Self::default()),
        }
    }

    pub fn validate(&self) -> Result<()> {
        self.learner.validate()?;
        crate::learning::precision::check(self.learner.precision)?;
        self.demo.release.validate()?;
        self.train.validate()?;
        if self.pfr.grid < MIN_GRID {
            bail!("grid {} is too small: two unpadded 3x3 convolutions need at least {MIN_GRID}", self.pfr.grid);
        }
        if self.pfr.grid > MAX_GRID {
            bail!("grid {} is too large: at most {MAX_GRID} (an M×M field per throw)", self.pfr.grid);
        }
        let convs = self.learner.encoder.channels.len();
        if self.learner.encoder.map_side(self.pfr.grid).is_none() {
            bail!("grid {} is too small for learner.encoder's {convs} unpadded 3x3 convolutions: at least {}", self.pfr.grid, 2 * convs + 1);
        }
        if !(self.sim.timestep > 0.0 && self.sim.timestep <= 0.01) {
            bail!("sim.timestep {} must be in (0, 0.01] s", self.sim.timestep);
        }
        if !(1..=4).contains(&self.sim.swing_timestep_factor) {
            bail!("sim.swing_timestep_factor {} must be 1 to 4", self.sim.swing_timestep_factor);
        }
        let s = &self.scene;
        for (name, r) in [("basket_x", s.basket_x), ("basket_y", s.basket_y), ("region_x", s.region_x), ("region_y", s.region_y)] {
            if !(r[0] < r[1]) {
                bail!("scene.{name} must be [min, max] with min < max, got {r:?}");
            }
        }
        if s.basket_x[0] < s.region_x[0] || s.basket_x[1] > s.region_x[1] || s.basket_y[0] < s.region_y[0] || s.basket_y[1] > s.region_y[1] {
            bail!("scene: the basket region must lie inside the placement region (the PFR grid covers only that)");
        }
        if !(0.5..=3.0).contains(&s.basket_scale) {
            bail!("scene.basket_scale must be in [0.5, 3], got {}", s.basket_scale);
        }
        if s.obstacle_half_size.iter().any(|&h| h <= 0.0) {
            bail!("scene.obstacle_half_size must be positive, got {:?}", s.obstacle_half_size);
        }
        if !(0.0..=1.0).contains(&s.on_line_share) {
            bail!("scene.on_line_share must be a share in [0, 1], got {}", s.on_line_share);
        }
        self.execution.validate()?;
        if let Some([lo, hi]) = s.random_obstacle_sizes
            && (0..3).any(|i| !(lo[i] > 0.0 && lo[i] <= hi[i])) {
                bail!("scene.random_obstacle_sizes must be [min, max] half-sizes with 0 < min <= max, got {lo:?}, {hi:?}");
            }
        let p = &self.perturb;
        for (name, v) in [
            ("depth_noise_per_m2", p.depth_noise_per_m2),
            ("release_delay", p.release_delay),
            ("release_jitter", p.release_jitter),
            ("grasp_shift_sd", p.grasp_shift_sd),
            ("grasp_tilt_sd_deg", p.grasp_tilt_sd_deg),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                bail!("perturb.{name} must be a non-negative number, got {v}");
            }
        }
        if p.grasp_shift_sd > 0.03 || p.grasp_tilt_sd_deg > 30.0 {
            bail!("perturb: a grasp off by σ = {} m, {}° would not hold the object (at most 0.03 m, 30°)", p.grasp_shift_sd, p.grasp_tilt_sd_deg);
        }
        if p.release_delay + p.release_jitter > 0.5 {
            bail!("perturb: a release latency up to {:.3} s is beyond any gripper's (at most 0.5 s)", p.release_delay + p.release_jitter);
        }
        if let Some(r) = &self.object_randomization {
            for (name, [lo, hi], limits) in [("mass", r.mass, [0.1, 3.0]), ("size", r.size, [0.8, 1.2]), ("friction", r.friction, [0.1, 3.0])] {
                if !(limits[0] <= lo && lo <= hi && hi <= limits[1]) {
                    bail!("object_randomization.{name} must be [min, max] factors with {} <= min <= max <= {}, got {lo}, {hi}", limits[0], limits[1]);
                }
            }
            if !(0.0..=0.03).contains(&r.com_shift) {
                bail!("object_randomization.com_shift must be in [0, 0.03] m, got {}", r.com_shift);
            }
        }
        let sim = &self.sim;
        if !(sim.rest_speed > 0.0 && sim.rest_time >= 0.0 && sim.post_release_cap > 0.0) {
            bail!("sim.rest_speed and sim.post_release_cap must be positive and sim.rest_time non-negative");
        }
        if !(self.pfr.basket_length_scale > 0.0 && self.pfr.obstacle_reach > 0.0 && self.pfr.reference_height > 0.0) {
            bail!("pfr length scales and reference height must be positive");
        }
        let b = &self.action_box;
        for (name, v) in [
            ("pan_start_halfwidth", b.pan_start_halfwidth),
            ("pan_end_halfwidth", b.pan_end_halfwidth),
            ("release_fraction_halfwidth", b.release_fraction_halfwidth),
            ("duration_halfwidth", b.duration_halfwidth),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                bail!("action_box.{name} must be a finite non-negative number, got {v}");
            }
        }
        Ok(())
    }

    /// A relative data path (MJCF folder, demonstration) is taken from the working directory, and
    /// failing that from the repository this binary was built from, so commands work from anywhere.
    pub fn locate(path: &Path) -> PathBuf {
        if path.is_relative() && !path.exists() {
            let in_repo = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
            if in_repo.exists() {
                return in_repo;
            }
        }
        path.to_path_buf()
    }

    /// Sets the grid size from the command line, checked like the file's.
    pub fn with_grid(mut self, grid: Option<usize>) -> Result<Self> {
        if let Some(m) = grid {
            self.pfr.grid = m;
            self.validate()?;
        }
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_key_is_named() {
        let err = serde_json::from_str::<Config>(r#"{"sim": {"timestep": 0.002, "tmestep": 1}}"#).unwrap_err();
        assert!(err.to_string().contains("tmestep"), "{err}");
    }

    #[test]
    fn defaults_round_trip() {
        let cfg = Config::default();
        let back: Config = serde_json::from_str(&serde_json::to_string(&cfg).unwrap()).unwrap();
        assert_eq!(cfg, back);
        cfg.validate().unwrap();
    }

    #[test]
    fn shipped_default_config_is_the_default() {
        let shipped = Config::from_file(Path::new("configs/default.json")).unwrap();
        assert_eq!(shipped, Config::default(), "regenerate with `safethrow config > configs/default.json`");
        let sizes = Config::from_file(Path::new("configs/random_obstacle_sizes.json")).unwrap();
        assert!(sizes.scene.random_obstacle_sizes.is_some());
    }

    /// The entropy variant of the lab preset is the preset with one learner key changed: the
    /// preset's tables survive (merged, not replaced) and the variant's key wins.
    #[test]
    fn an_extending_config_is_laid_over_the_one_it_names() {
        let lab = Config::from_file(Path::new("configs/lab_workspace.json")).unwrap();
        let variant = Config::from_file(Path::new("configs/entropy/lab_workspace_init_ent_0.05.json")).unwrap();
        assert_eq!(variant.learner.init_ent_coef, 0.05);
        let mut expected = lab.clone();
        expected.learner.init_ent_coef = 0.05;
        assert_eq!(variant, expected);
        assert_ne!(lab.scene, Config::default().scene, "the preset must differ from the defaults for this test to mean anything");
    }

    #[test]
    fn a_bad_extends_is_one_line_naming_the_file() {
        let dir = std::env::temp_dir().join(format!("safethrow-extends-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = dir.join("a.json");
        std::fs::write(&a, r#"{"extends": "b.json"}"#).unwrap();
        std::fs::write(dir.join("b.json"), r#"{"extends": "a.json"}"#).unwrap();
        assert!(format!("{:#}", Config::from_file(&a).unwrap_err()).contains("a loop?"));
        std::fs::write(&a, r#"{"extends": "missing.json"}"#).unwrap();
        let err = format!("{:#}", Config::from_file(&a).unwrap_err());
        assert!(err.contains("missing.json") && err.contains("a.json") && !err.contains('\n'), "{err}");
        std::fs::write(&a, r#"{"extends": "b.json", "sim": {"tmestep": 1}}"#).unwrap();
        std::fs::write(dir.join("b.json"), "{}").unwrap();
        assert!(format!("{:#}", Config::from_file(&a).unwrap_err()).contains("tmestep"));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn inconsistent_regions_are_rejected() {
        let mut cfg = Config::default();
        cfg.scene.basket_x = [1.0, 2.5];
        assert!(cfg.validate().unwrap_err().to_string().contains("basket region"));
    }

    #[test]
    fn small_grid_is_rejected() {
        let err = Config::default().with_grid(Some(4)).unwrap_err();
        assert!(err.to_string().contains("grid 4"), "{err}");
    }
}
