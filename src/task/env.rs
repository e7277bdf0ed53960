//! The one-step throwing environment: `reset` draws a scene (the arm at the demonstration's start
//! pose with the object grasped), `step` runs one throw and scores it.
use super::action_box::ActionBox;
use super::demo::Demo;
use super::kernel::Kernel;
use super::objects::ObjectKind;
use super::observation;
use super::outcome::ThrowOutcome;
use super::execution;
use super::perturb;
use super::scene::{self, Scene};
use crate::config::{Config, ObjectRandomization};
use super::throw::{FastPath, ThrowSetup, run_throw};
use crate::sim::{GraspOffset, OBSTACLE_SLOTS, ObjectSim, ObjectVariant, Simulator};
use anyhow::{Context, Result};
use rand::{Rng, SeedableRng};

/// Finger opening when released (m): the gripper's full stroke.
pub const FINGER_OPEN: f64 = 0.07;
/// Finger clearance to the object while holding (m): the weld holds, the fingers only frame it.
const FINGER_CLEARANCE: f64 = 0.003;
/// Inner face of a finger at zero opening (mjcf/dual_ur5e.xml).
const FINGER_FACE_AT_ZERO: f64 = 0.01;

pub fn finger_closed(object: ObjectKind) -> f64 {
    finger_closed_on(object, 1.0)
}

/// The same for the object scaled by `size_scale` (a randomized training object).
fn finger_closed_on(object: ObjectKind, size_scale: f64) -> f64 {
    object.grip_half_width() * size_scale - FINGER_FACE_AT_ZERO + FINGER_CLEARANCE
}

/// Keeps the object randomization's stream apart from the scene's and the perturbation's.
const OBJECT_SALT: u64 = 0x6f62_6a65_6374;

/// One draw of the training object from the configured ranges.
fn draw_object(r: &ObjectRandomization, seed: u64) -> ObjectVariant {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ OBJECT_SALT);
    let mut within = |[lo, hi]: [f64; 2]| if lo < hi { rng.gen_range(lo..=hi) } else { lo };
    let (mass_scale, size_scale, friction_scale) = (within(r.mass), within(r.size), within(r.friction));
    let com_shift = std::array::from_fn(|_| within([-r.com_shift, r.com_shift]));
    ObjectVariant { mass_scale, size_scale, com_shift, friction_scale }
}

/// Adds one episode's execution errors (`task::execution`) to what the scene's other draws set;
/// with every level zero the episode stays bit for bit as it was.
fn apply_execution(cfg: &execution::ExecutionConfig, seed: u64, episode: &mut Episode) {
    if cfg.is_off() {
        return;
    }
    let e = execution::draw(cfg, seed);
    episode.release_delay += e.release_offset;
    episode.grasp = execution::combine_grasp(episode.grasp, e.grasp);
    episode.variant.mass_scale *= e.mass_scale;
    episode.variant.friction_scale *= e.friction_scale;
}

#[derive(Debug, Clone)]
struct Episode {
    object: ObjectKind,
    scene: Scene,
    /// The scene as the policy observes it: the true one unless `perturb` adds camera noise.
    observed: Scene,
    /// Gripper latency added to this episode's release (s) and the object's offset from the
    /// modelled grasp (`perturb`).
    release_delay: f64,
    grasp: GraspOffset,
    /// The object as thrown: as modelled unless training randomizes it.
    variant: ObjectVariant,
    object_start: [f64; 3],
}

pub struct ThrowEnv {
    cfg: Config,
    mjcf_dir: std::path::PathBuf,
    kernel: Kernel,
    action_box: ActionBox,
    sims: Vec<Option<Simulator>>,
    /// Per object, the fast path's object alone and buffers (loaded on first use).
    fast_paths: Vec<Option<FastPath>>,
    /// Per object: where it waits in the gripper at the demonstration's start pose.
    held_positions: Vec<Option<[f64; 3]>>,
    episode: Option<Episode>,
    /// Draw the object anew each reset (`randomize_object`; training tasks only).
    randomize_object: bool,
}

impl ThrowEnv {
    pub fn new(cfg: &Config) -> Result<Self> {
        cfg.validate()?;
        let demo_file = Config::locate(&cfg.demo_file);
        let (demo, _) = Demo::read_with(&demo_file, &cfg.demo)?;
        let kernel = Kernel::fit(&demo).with_context(|| format!("fitting the kernel from {}", demo_file.display()))?;
        let action_box = ActionBox::new(&kernel, &cfg.action_box)?;
        let mjcf_dir = Config::locate(&cfg.mjcf_dir);
        let sims = (0..ObjectKind::ALL.len()).map(|_| None).collect();
        let fast_paths = (0..ObjectKind::ALL.len()).map(|_| None).collect();
        let held_positions = vec![None; ObjectKind::ALL.len()];
        Ok(Self { cfg: cfg.clone(), mjcf_dir, kernel, action_box, sims, fast_paths, held_positions, episode: None, randomize_object: false })
    }

    /// With `on`, every later reset draws the object from the config's `object_randomization`
    /// (nothing changes without one). Training turns it on; evaluations never do.
    pub fn randomize_object(&mut self, on: bool) {
        self.randomize_object = on;
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }

    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    pub fn action_box(&self) -> &ActionBox {
        &self.action_box
    }

    /// The simulator for an object, loaded on first use (one model + data per object).
    pub fn sim(&mut self, object: ObjectKind) -> Result<&mut Simulator> {
        let slot = &mut self.sims[object.index()];
        if slot.is_none() {
            *slot = Some(Simulator::load(&object.mjcf_file(&self.mjcf_dir), self.cfg.sim.timestep, self.cfg.scene.basket_scale)?);
        }
        Ok(slot.as_mut().expect("loaded above"))
    }

    /// Where the object waits in the gripper at the demonstration's start pose (computed once).
    pub fn held_object_position(&mut self, object: ObjectKind) -> Result<[f64; 3]> {
        if let Some(p) = self.held_positions[object.index()] {
            return Ok(p);
        }
        let start = self.kernel.start_pose(&self.kernel.demo);
        let sim = self.sim(object)?;
        sim.reset();
        sim.set_arm_at_rest(&start, finger_closed(object));
        sim.grasp_object();
        let p = sim.object_pos();
        self.held_positions[object.index()] = Some(p);
        Ok(p)
    }

    /// Draws a new scene from `seed` with `n_obstacles` obstacles. Reuses the previous episode's
    /// storage, so a reset allocates nothing after the first.
    pub fn reset(&mut self, seed: u64, object: ObjectKind, n_obstacles: usize) -> Result<()> {
        let held = self.held_object_position(object)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut episode =
            self.episode.take().unwrap_or_else(|| Episode { object, scene: Scene::empty(), observed: Scene::empty(), release_delay: 0.0, grasp: GraspOffset::NONE, variant: ObjectVariant::NOMINAL, object_start: held });
        scene::sample_into(&self.cfg.scene, n_obstacles, held, &mut rng, &mut episode.scene)?;
        let drawn = perturb::draw(&self.cfg.perturb, seed, &episode.scene, &mut episode.observed);
        (episode.release_delay, episode.grasp) = (drawn.release_delay, drawn.grasp);
        episode.variant = match (&self.cfg.object_randomization, self.randomize_object) {
            (Some(r), true) => draw_object(r, seed),
            _ => ObjectVariant::NOMINAL,
        };
        episode.object = object;
        episode.object_start = held;
        apply_execution(&self.cfg.execution, seed, &mut episode);
        self.episode = Some(episode);
        Ok(())
    }

    /// Starts an episode on a given scene (the oracle re-throws one scene many times), observed
    /// as it is and released without latency: perturbations apply to the scenes `reset` draws.
    /// The throw is executed exactly as commanded (the oracle's search is noise-free).
    pub fn reset_to_scene(&mut self, object: ObjectKind, scene: Scene) -> Result<()> {
        self.reset_to_scene_executed(object, scene, None)
    }

    /// The same, with the config's execution errors drawn from `execution_seed` when given (the
    /// noise ceiling re-throws one scene under many draws).
    pub fn reset_to_scene_executed(&mut self, object: ObjectKind, scene: Scene, execution_seed: Option<u64>) -> Result<()> {
        anyhow::ensure!(scene.obstacles.len() <= OBSTACLE_SLOTS, "{} obstacles but only {OBSTACLE_SLOTS} slots", scene.obstacles.len());
        let held = self.held_object_position(object)?;
        let mut episode = Episode { object, observed: scene.clone(), scene, release_delay: 0.0, grasp: GraspOffset::NONE, variant: ObjectVariant::NOMINAL, object_start: held };
        if let Some(seed) = execution_seed {
            apply_execution(&self.cfg.execution, seed, &mut episode);
        }
        self.episode = Some(episode);
        Ok(())
    }

    fn current(&self) -> Result<&Episode> {
        self.episode.as_ref().context("step or observation before reset")
    }

    pub fn scene(&self) -> Result<&Scene> {
        Ok(&self.current()?.scene)
    }

    pub fn epr(&self) -> Result<Vec<f64>> {
        let e = self.current()?;
        Ok(observation::epr(&self.kernel.demo, e.object_start, &e.observed, self.cfg.scene.random_obstacle_sizes.is_some()))
    }

    pub fn pfr(&self) -> Result<Vec<Vec<f64>>> {
        Ok(observation::pfr(&self.cfg.pfr, &self.cfg.scene, &self.current()?.observed))
    }

    /// One throw with action a ∈ [-1, 1]^4. The episode's scene stays, so it can be re-thrown.
    /// Allocates nothing unless a trace is asked for.
    pub fn step(&mut self, action: &[f64; 4], trace: bool) -> Result<ThrowOutcome> {
        let params = self.action_box.params(action)?;
        let object = self.current()?.object;
        if self.cfg.sim.fast_path && self.fast_paths[object.index()].is_none() {
            let path = object.mjcf_file(&self.mjcf_dir);
            let object_sim = ObjectSim::load(&path, self.cfg.sim.timestep, self.cfg.scene.basket_scale)?;
            let max_duration = self.action_box.max_duration();
            let sim = self.sims[object.index()].as_ref().context("step before reset")?;
            self.fast_paths[object.index()] = Some(FastPath::new(object_sim, sim, max_duration));
        }
        let Self { cfg, kernel, sims, fast_paths, episode, .. } = self;
        let episode = episode.as_ref().context("step before reset")?;
        // reset() loaded this object's simulator.
        let sim = sims[object.index()].as_mut().context("step before reset")?;
        let name = episode.object.name();
        sim.set_object_variant(&episode.variant).with_context(|| format!("randomizing the {name}"))?;
        let fast = match fast_paths[object.index()].as_mut() {
            Some(f) if cfg.sim.fast_path => {
                f.object_sim.set_object_variant(&episode.variant).with_context(|| format!("randomizing the {name}"))?;
                Some(f)
            }
            _ => None,
        };
        let setup = ThrowSetup {
            scene: &episode.scene,
            grasp: &episode.grasp,
            variant: &episode.variant,
            finger_closed: finger_closed_on(episode.object, episode.variant.size_scale),
            finger_open: FINGER_OPEN,
            release_delay: episode.release_delay,
            object_start: episode.object_start,
        };
        Ok(run_throw(sim, fast, kernel, &params, &setup, &cfg.sim, trace))
    }
}
