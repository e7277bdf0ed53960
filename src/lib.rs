//! safethrow: a MuJoCo-backed trainer for robots that learn to throw objects safely.
//!
//! Layers, each depending only on those above it:
//! - [`config`]: the one resolved configuration that flows from a JSON file and CLI overrides.
//! - [`sim`]: MuJoCo (through mujoco-rs): the scene model, names resolved to ids once, stepping, contacts.
//! - [`task`]: the throwing task: demonstration, kernel, action box, scenes, observations, reward, env.
//! - [`learning`]: replay buffer, networks, the off-policy core, SAC/TD3/DDPG losses (no MuJoCo).
//! - [`pipeline`]: tasks for the learner, the worker pool and learner loop, evaluation, run files.
//! - [`experiments`]: what runs many throws: the solvability oracle, benchmarks, the baseline survey.
//! - [`report`]: pictures (the PFR heatmap).
//! - [`cli`]: the command line.
//!
//! Beside them, [`fuzz_counters`]: the coverage counters' registry a fuzzing build needs.
// Checks written `!(x > 0.0)` reject NaN as well, which `x <= 0.0` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Joint loops index several fixed-size arrays (qpos, command, limits) by the same joint number.
#![allow(clippy::needless_range_loop)]

pub mod cli;
pub mod config;
pub mod experiments;
pub mod fuzz_counters;
pub mod learning;
pub mod pipeline;
pub mod report;
pub mod sim;
pub mod task;
