//! `safethrow._native`: the Rust throwing task for Python. The Python package (`safethrow/`)
//! wraps these classes as Gymnasium and Stable-Baselines3 environments; every rule of the task
//! (scenes, kernel, physics, reward, observations) stays in the Rust library.
//!
//! Errors: a Rust error reaches Python as `SafethrowError` (a `ValueError`) carrying the CLI's
//! one-line message; a MuJoCo error (which by default ends the process) as `MujocoError`;
//! MuJoCo warnings as `MujocoWarning`s through Python's `warnings` module.
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use safethrow::config::Config;
use safethrow::pipeline::batch::BatchEnv;
use safethrow::pipeline::settings::{Obstacles, Repr};
use safethrow::pipeline::learner_task::{Task, ThrowTask};
use safethrow::sim::log;
use safethrow::task::objects::ObjectKind;
use safethrow::task::outcome::ThrowOutcome;
use std::ffi::CString;
use std::path::PathBuf;

pyo3::create_exception!(_native, SafethrowError, PyValueError, "A bad setting, action or file, with the CLI's one-line message.");
pyo3::create_exception!(_native, MujocoError, PyRuntimeError, "MuJoCo raised an error; the call that hit it did not finish.");
pyo3::create_exception!(_native, MujocoWarning, PyUserWarning, "A MuJoCo warning (the throw it happened in is not valid).");

/// The settings every environment is built from, resolved as the CLI resolves them.
struct Setup {
    cfg: Config,
    repr: Repr,
    object: ObjectKind,
    obstacles: Obstacles,
}

fn setup(object: &str, obstacles: &str, repr: &str, grid: Option<usize>, config: Option<PathBuf>, randomize_object: bool) -> anyhow::Result<Setup> {
    // A run folder's config.json (beside its policy) is read as `safethrow eval --run` reads it,
    // so a run made before a key existed gets the task it was trained on.
    let run_folder = config.as_deref().filter(|p| p.file_name().is_some_and(|n| n == "config.json")).and_then(|p| p.parent()).filter(|d| d.join("policy.safetensors").exists());
    let cfg = match run_folder {
        Some(dir) => safethrow::pipeline::run_dir::read_run_config(dir)?,
        None => Config::load(config.as_deref())?,
    }
    .with_grid(grid)?;
    // Randomization draws from the config's ranges; without them the flag would silently do nothing.
    anyhow::ensure!(
        !randomize_object || cfg.object_randomization.is_some(),
        "randomize_object needs object_randomization ranges in the config (e.g. configs/object_randomization.json)"
    );
    let repr = match repr {
        "epr" => Repr::Epr,
        "pfr" => Repr::Pfr,
        other => anyhow::bail!("unknown representation '{other}' (known: epr, pfr)"),
    };
    Ok(Setup { cfg, repr, object: object.parse()?, obstacles: obstacles.parse()? })
}

/// Runs `f` without the GIL; a MuJoCo error inside it becomes `MujocoError`, a Rust error
/// `SafethrowError`, and the warnings MuJoCo queued meanwhile are issued as Python warnings.
fn call<T: Send>(py: Python<'_>, f: impl FnOnce() -> anyhow::Result<T> + Send) -> PyResult<T> {
    let result = py.detach(|| log::catch(f));
    let (warnings, dropped) = log::take_warnings();
    let category = py.get_type::<MujocoWarning>();
    for w in warnings {
        let text = CString::new(w.replace('\0', " ")).expect("NUL bytes replaced");
        PyErr::warn(py, &category, &text, 2)?;
    }
    if dropped > 0 {
        let text = CString::new(format!("{dropped} more MuJoCo warnings")).expect("no NUL");
        PyErr::warn(py, &category, &text, 2)?;
    }
    match result {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(SafethrowError::new_err(safethrow::cli::error_line(&e))),
        Err(e) => Err(MujocoError::new_err(e.0)),
    }
}

/// The most environments and threads one batch takes.
const MAX_ENVS: usize = 4096;
const MAX_THREADS: usize = 256;

fn check_rows(got: usize, n: usize, what: &str) -> PyResult<()> {
    if got != n {
        return Err(SafethrowError::new_err(format!("{n} environments need {n} {what}, got {got}")));
    }
    Ok(())
}

/// One environment: reset writes the observation row, step throws once.
#[pyclass(module = "safethrow._native")]
struct Env {
    task: ThrowTask,
    row: Vec<f32>,
    grid: Option<usize>,
    seed: Option<u64>,
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (object = "milk", obstacles = "3", repr = "epr", grid = None, config = None, randomize_object = false))]
    fn new(py: Python<'_>, object: &str, obstacles: &str, repr: &str, grid: Option<usize>, config: Option<PathBuf>, randomize_object: bool) -> PyResult<Self> {
        log::install();
        let s = call(py, || setup(object, obstacles, repr, grid, config, randomize_object))?;
        let mut task = call(py, || ThrowTask::new(&s.cfg, s.repr, s.object, s.obstacles))?;
        task.randomize_object(randomize_object);
        let grid = (s.repr == Repr::Pfr).then_some(s.cfg.pfr.grid);
        Ok(Self { task, row: Vec::new(), grid, seed: None })
    }

    /// Length of the flat observation row (for PFR: the grid row-major, then `extra` values).
    #[getter]
    fn obs_dim(&self) -> usize {
        self.task.input().dim()
    }

    /// The PFR grid side M (None for EPR).
    #[getter]
    fn grid(&self) -> Option<usize> {
        self.grid
    }

    /// Values after the PFR grid (`pfr.state`: 13 for the paper's state, 7 for the kernel block
    /// and object position); 0 for EPR.
    #[getter]
    fn extra(&self) -> usize {
        self.grid.map_or(0, |m| self.task.input().dim() - m * m)
    }

    /// The current episode's obstacle count.
    #[getter]
    fn episode_obstacles(&self) -> usize {
        self.task.episode_obstacles()
    }

    /// Starts the episode whose scene `safethrow episode --seed SEED` throws at.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let Self { task, row, .. } = self;
        call(py, || task.reset(seed, row))?;
        self.seed = Some(seed);
        Ok(PyArray1::from_slice(py, &self.row))
    }

    /// Throws the action (4 values in [-1, 1]) at the current scene; returns its outcome.
    fn step<'py>(&mut self, py: Python<'py>, action: Vec<f32>) -> PyResult<Bound<'py, PyDict>> {
        let task = &mut self.task;
        let outcome = call(py, || task.throw(&action))?;
        let d = outcome_dict(py, &outcome)?;
        d.set_item("obstacles", self.task.episode_obstacles())?;
        d.set_item("scene_seed", self.seed)?;
        Ok(d)
    }

    /// What another implementation of the same throw needs (scripts/python_throw_loop.py): the
    /// fitted kernel's knots and demonstration parameters, the action box, the gripper openings,
    /// the simulation settings and the MJCF file.
    fn throw_setup<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let env = self.task.env();
        let (cfg, kernel) = (env.config(), env.kernel());
        let d = PyDict::new(py);
        d.set_item("knots", kernel.knots().iter().map(|k| k.to_vec()).collect::<Vec<_>>())?;
        d.set_item("demo", kernel.demo.as_array().to_vec())?;
        d.set_item("demo_fraction", env.action_box().demo_fraction())?;
        let b = &cfg.action_box;
        d.set_item("halfwidths", vec![b.pan_start_halfwidth, b.pan_end_halfwidth, b.release_fraction_halfwidth, b.duration_halfwidth])?;
        d.set_item("finger_closed", safethrow::task::env::finger_closed(self.task.object()))?;
        d.set_item("finger_open", safethrow::task::env::FINGER_OPEN)?;
        d.set_item("max_joint_speed", safethrow::task::action_box::MAX_JOINT_SPEED)?;
        let s = &cfg.sim;
        d.set_item("timestep", s.timestep)?;
        d.set_item("rest_speed", s.rest_speed)?;
        d.set_item("rest_time", s.rest_time)?;
        d.set_item("post_release_cap", s.post_release_cap)?;
        d.set_item("workspace_min", s.workspace_min.to_vec())?;
        d.set_item("workspace_max", s.workspace_max.to_vec())?;
        let sc = &cfg.scene;
        d.set_item("basket_x", sc.basket_x.to_vec())?;
        d.set_item("basket_y", sc.basket_y.to_vec())?;
        d.set_item("region_x", sc.region_x.to_vec())?;
        d.set_item("region_y", sc.region_y.to_vec())?;
        d.set_item("obstacle_half_size", sc.obstacle_half_size.to_vec())?;
        d.set_item("obstacle_gap", sc.obstacle_gap)?;
        d.set_item("basket_gap", sc.basket_gap)?;
        let mjcf = safethrow::config::Config::locate(&cfg.mjcf_dir);
        d.set_item("mjcf_file", self.task.object().mjcf_file(&mjcf))?;
        Ok(d)
    }

    /// The current scene: the basket's floor centre and each obstacle's centre and half-size.
    fn scene<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let scene = self.task.env().scene().map_err(|e| SafethrowError::new_err(safethrow::cli::error_line(&e)))?;
        let d = PyDict::new(py);
        d.set_item("basket", scene.basket.to_vec())?;
        let obstacles = PyList::empty(py);
        for o in &scene.obstacles {
            let od = PyDict::new(py);
            od.set_item("centre", o.centre.to_vec())?;
            od.set_item("half_size", o.half_size.to_vec())?;
            obstacles.append(od)?;
        }
        d.set_item("obstacles", obstacles)?;
        Ok(d)
    }
}

fn outcome_dict<'py>(py: Python<'py>, o: &ThrowOutcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("reward", o.reward)?;
    d.set_item("success", o.success)?;
    d.set_item("landed", o.landed)?;
    d.set_item("collision", o.collision)?;
    d.set_item("valid", o.valid)?;
    d.set_item("landing", o.landing.to_vec())?;
    d.set_item("landing_t", o.landing_t)?;
    d.set_item("final_pos", o.final_pos.to_vec())?;
    d.set_item("d_g", o.d_g)?;
    let release = PyDict::new(py);
    release.set_item("t", o.release.t)?;
    release.set_item("pos", o.release.pos.to_vec())?;
    release.set_item("vel", o.release.vel.to_vec())?;
    d.set_item("release", release)?;
    d.set_item("end", o.end)?;
    d.set_item("mujoco_warnings", o.warnings)?;
    Ok(d)
}

/// N environments stepped together on Rust threads, with same-step autoreset.
#[pyclass(module = "safethrow._native")]
struct Batch {
    inner: BatchEnv,
    grid: Option<usize>,
}

fn rows3(outcomes: &[ThrowOutcome], f: impl Fn(&ThrowOutcome) -> [f64; 3]) -> Array2<f64> {
    Array2::from_shape_vec((outcomes.len(), 3), outcomes.iter().flat_map(f).collect()).expect("3 values per outcome")
}

#[pymethods]
impl Batch {
    #[new]
    #[pyo3(signature = (num_envs, threads, object = "milk", obstacles = "3", repr = "epr", grid = None, config = None, randomize_object = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        num_envs: usize,
        threads: usize,
        object: &str,
        obstacles: &str,
        repr: &str,
        grid: Option<usize>,
        config: Option<PathBuf>,
        randomize_object: bool,
    ) -> PyResult<Self> {
        log::install();
        // Each environment holds its own MuJoCo model and data, each thread a stack: a count in
        // the millions is a mistake that would exhaust memory before it failed.
        if !(1..=MAX_ENVS).contains(&num_envs) || !(1..=MAX_THREADS).contains(&threads) {
            return Err(SafethrowError::new_err(format!("num_envs must be 1..={MAX_ENVS} and threads 1..={MAX_THREADS}, got {num_envs} and {threads}")));
        }
        let s = call(py, || setup(object, obstacles, repr, grid, config, randomize_object))?;
        let mut inner = call(py, || BatchEnv::new(&s.cfg, s.repr, s.object, s.obstacles, num_envs, threads))?;
        inner.randomize_object(randomize_object);
        Ok(Self { inner, grid: (s.repr == Repr::Pfr).then_some(s.cfg.pfr.grid) })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.len()
    }

    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    #[getter]
    fn grid(&self) -> Option<usize> {
        self.grid
    }

    /// Each environment's current obstacle count.
    fn episode_obstacles(&self) -> Vec<usize> {
        self.inner.episode_obstacles()
    }

    /// Starts environment i's episode at scene `seeds[i]`; returns the observations [N, D].
    fn reset<'py>(&mut self, py: Python<'py>, seeds: PyReadonlyArray1<'py, u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let seeds = seeds.as_slice()?.to_vec();
        check_rows(seeds.len(), self.inner.len(), "seeds")?;
        let inner = &mut self.inner;
        call(py, || inner.reset(&seeds))?;
        Ok(self.obs(py))
    }

    /// Throws `actions` [N, 4], starts the next episodes at `next_seeds`; returns the new
    /// observations [N, D] and the finished episodes' outcomes as arrays.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
        next_seeds: PyReadonlyArray1<'py, u64>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>)> {
        let n = self.inner.len();
        if actions.shape() != [n, 4] {
            return Err(SafethrowError::new_err(format!("{n} environments need actions of shape ({n}, 4), got {:?}", actions.shape())));
        }
        let actions = actions.as_slice()?.to_vec();
        let seeds = next_seeds.as_slice()?.to_vec();
        check_rows(seeds.len(), n, "next seeds")?;
        let counts = self.inner.episode_obstacles();
        let inner = &mut self.inner;
        let outcomes = call(py, || inner.step(&actions, &seeds))?;
        let d = PyDict::new(py);
        let col = |f: fn(&ThrowOutcome) -> f64| outcomes.iter().map(f).collect::<Vec<f64>>().into_pyarray(py);
        let flag = |f: fn(&ThrowOutcome) -> bool| outcomes.iter().map(f).collect::<Vec<bool>>().into_pyarray(py);
        d.set_item("reward", col(|o| o.reward))?;
        d.set_item("success", flag(|o| o.success))?;
        d.set_item("landed", flag(|o| o.landed))?;
        d.set_item("collision", flag(|o| o.collision))?;
        d.set_item("valid", flag(|o| o.valid))?;
        d.set_item("landing", rows3(&outcomes, |o| o.landing).into_pyarray(py))?;
        d.set_item("landing_t", col(|o| o.landing_t))?;
        d.set_item("final_pos", rows3(&outcomes, |o| o.final_pos).into_pyarray(py))?;
        d.set_item("d_g", col(|o| o.d_g))?;
        d.set_item("release_t", col(|o| o.release.t))?;
        d.set_item("release_pos", rows3(&outcomes, |o| o.release.pos).into_pyarray(py))?;
        d.set_item("release_vel", rows3(&outcomes, |o| o.release.vel).into_pyarray(py))?;
        d.set_item("end", outcomes.iter().map(|o| o.end).collect::<Vec<_>>())?;
        d.set_item("mujoco_warnings", outcomes.iter().map(|o| o.warnings).collect::<Vec<i64>>().into_pyarray(py))?;
        d.set_item("obstacles", counts.iter().map(|&k| k as i64).collect::<Vec<i64>>().into_pyarray(py))?;
        Ok((self.obs(py), d))
    }
}

impl Batch {
    fn obs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let mut flat = vec![0.0f32; self.inner.len() * self.inner.obs_dim()];
        self.inner.write_obs(&mut flat);
        Array2::from_shape_vec((self.inner.len(), self.inner.obs_dim()), flat).expect("rows of obs_dim").into_pyarray(py)
    }
}

/// Raises a MuJoCo error from inside MuJoCo (mju_error), to show it arrives as `MujocoError`.
#[pyfunction]
fn _raise_mujoco_error(py: Python<'_>, message: &str) -> PyResult<()> {
    log::install();
    call(py, || {
        log::raise_for_test(message);
        Ok(())
    })
}

/// Issues a MuJoCo warning from inside MuJoCo (mju_warning), to show it arrives as `MujocoWarning`.
#[pyfunction]
fn _raise_mujoco_warning(py: Python<'_>, message: &str) -> PyResult<()> {
    log::install();
    call(py, || {
        log::warn_for_test(message);
        Ok(())
    })
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<Env>()?;
    m.add_class::<Batch>()?;
    m.add_function(wrap_pyfunction!(_raise_mujoco_error, m)?)?;
    m.add_function(wrap_pyfunction!(_raise_mujoco_warning, m)?)?;
    m.add("SafethrowError", py.get_type::<SafethrowError>())?;
    m.add("MujocoError", py.get_type::<MujocoError>())?;
    m.add("MujocoWarning", py.get_type::<MujocoWarning>())?;
    m.add("OBJECTS", ObjectKind::ALL.iter().map(|o| o.name()).collect::<Vec<_>>())?;
    Ok(())
}
