//! N throwing tasks stepped together on a fixed pool of threads (each task owns its MuJoCo data).
//! One call throws every environment's action and at once starts its next episode from the
//! seed given for it: same-step autoreset, since an episode is one step. The Python binding's
//! vector environments are this.
use super::settings::{Obstacles, Repr};
use super::learner_task::{Task, ThrowTask};
use crate::config::Config;
use crate::task::objects::ObjectKind;
use crate::task::outcome::ThrowOutcome;
use anyhow::{Context, Result, bail, ensure};
use rayon::prelude::*;

pub struct BatchEnv {
    tasks: Vec<ThrowTask>,
    /// Each task's observation row, written by its reset.
    rows: Vec<Vec<f32>>,
    outcomes: Vec<Option<ThrowOutcome>>,
    obs_dim: usize,
    pool: rayon::ThreadPool,
}

impl BatchEnv {
    pub fn new(cfg: &Config, repr: Repr, object: ObjectKind, obstacles: Obstacles, n: usize, threads: usize) -> Result<Self> {
        ensure!(n >= 1, "a batch needs at least one environment");
        ensure!(threads >= 1, "a batch needs at least one thread");
        let tasks = (0..n).map(|_| ThrowTask::new(cfg, repr, object, obstacles)).collect::<Result<Vec<_>>>()?;
        let obs_dim = tasks[0].input().dim();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.min(n))
            .thread_name(|i| format!("safethrow-env-{i}"))
            .build()
            .context("starting the environment threads")?;
        Ok(Self { tasks, rows: vec![Vec::with_capacity(obs_dim); n], outcomes: vec![None; n], obs_dim, pool })
    }

    pub fn len(&self) -> usize {
        self.tasks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// The current episodes' observations, one row per environment.
    pub fn write_obs(&self, out: &mut [f32]) {
        for (chunk, row) in out.chunks_mut(self.obs_dim).zip(&self.rows) {
            chunk.copy_from_slice(row);
        }
    }

    /// Each environment's current obstacle count.
    pub fn episode_obstacles(&self) -> Vec<usize> {
        self.tasks.iter().map(ThrowTask::episode_obstacles).collect()
    }

    /// Draws each environment's object anew every reset (`object_randomization`), as training does.
    pub fn randomize_object(&mut self, on: bool) {
        self.tasks.iter_mut().for_each(|t| t.randomize_object(on));
    }

    pub fn task(&self, i: usize) -> &ThrowTask {
        &self.tasks[i]
    }

    /// Starts environment i's episode at the scene drawn from `seeds[i]`.
    pub fn reset(&mut self, seeds: &[u64]) -> Result<()> {
        self.check_len(seeds.len(), "seeds")?;
        let Self { tasks, rows, pool, .. } = self;
        pool.install(|| {
            tasks.par_iter_mut().zip(rows.par_iter_mut()).zip(seeds.par_iter()).enumerate().try_for_each(|(i, ((task, row), &seed))| {
                task.reset(seed, row).with_context(|| format!("environment {i}"))
            })
        })
    }

    /// Throws `actions` (4 per environment, row after row), then starts each environment's next
    /// episode from `next_seeds`; returns the finished episodes' outcomes.
    pub fn step(&mut self, actions: &[f32], next_seeds: &[u64]) -> Result<Vec<ThrowOutcome>> {
        if actions.len() != 4 * self.len() {
            bail!("{} environments need {} action values (4 each), got {}", self.len(), 4 * self.len(), actions.len());
        }
        self.check_len(next_seeds.len(), "next seeds")?;
        let Self { tasks, rows, outcomes, pool, .. } = self;
        pool.install(|| {
            tasks
                .par_iter_mut()
                .zip(rows.par_iter_mut())
                .zip(outcomes.par_iter_mut())
                .zip(actions.par_chunks(4))
                .zip(next_seeds.par_iter())
                .enumerate()
                .try_for_each(|(i, ((((task, row), slot), action), &seed))| -> Result<()> {
                    let outcome = task.throw(action).with_context(|| format!("environment {i}"))?;
                    *slot = Some(outcome);
                    task.reset(seed, row).with_context(|| format!("environment {i}"))
                })
        })?;
        Ok(outcomes.iter_mut().map(|o| o.take().expect("every environment threw above")).collect())
    }

    fn check_len(&self, got: usize, what: &str) -> Result<()> {
        ensure!(got == self.len(), "{} environments need {} {what}, got {got}", self.len(), self.len());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batch on several threads gives each environment exactly what one task alone gives
    /// for the same seeds and actions.
    #[test]
    fn batch_matches_one_task_per_seed() {
        let cfg = Config::default();
        let (n, seeds, next) = (3, [11u64, 12, 13], [21u64, 22, 23]);
        let actions = [0.1f32, -0.2, 0.3, 0.0, -0.5, 0.5, -0.1, 0.2, 0.9, -0.9, 0.0, -0.3];
        let mut batch = BatchEnv::new(&cfg, Repr::Epr, ObjectKind::Milk, Obstacles::Fixed(3), n, 2).unwrap();
        batch.reset(&seeds).unwrap();
        let mut first = vec![0.0; n * batch.obs_dim()];
        batch.write_obs(&mut first);
        let outcomes = batch.step(&actions, &next).unwrap();
        let mut after = vec![0.0; n * batch.obs_dim()];
        batch.write_obs(&mut after);
        let mut task = ThrowTask::new(&cfg, Repr::Epr, ObjectKind::Milk, Obstacles::Fixed(3)).unwrap();
        let mut row = Vec::new();
        for i in 0..n {
            let d = batch.obs_dim();
            task.reset(seeds[i], &mut row).unwrap();
            assert_eq!(&first[i * d..(i + 1) * d], &row[..]);
            let o = task.throw(&actions[4 * i..4 * i + 4]).unwrap();
            assert_eq!(o, outcomes[i], "environment {i}");
            task.reset(next[i], &mut row).unwrap();
            assert_eq!(&after[i * d..(i + 1) * d], &row[..], "autoreset of environment {i}");
        }
    }

    #[test]
    fn wrong_lengths_are_named() {
        let mut batch = BatchEnv::new(&Config::default(), Repr::Epr, ObjectKind::Milk, Obstacles::Fixed(0), 2, 1).unwrap();
        assert!(batch.reset(&[1]).unwrap_err().to_string().contains("2 environments need 2 seeds, got 1"));
        batch.reset(&[1, 2]).unwrap();
        let e = batch.step(&[0.0; 4], &[3, 4]).unwrap_err().to_string();
        assert!(e.contains("need 8 action values"), "{e}");
    }
}
