//! safethrow: a MuJoCo-backed trainer for robots that learn to throw objects safely.
//!
//! Rooms, lowest first; a file names only its own room and those above it in this list
//! (`tests/layers.rs` checks it):
//! - [`config`]: the one resolved configuration that flows from a JSON file and CLI overrides. It
//!   composes the sections the rooms define (`learning::hyperparams`, `learning::precision`,
//!   `task::demo_format`, `pipeline::settings`), which never name it in turn.
//! - [`sim`]: MuJoCo (through mujoco-rs): the scene model, names resolved to ids once, stepping, contacts.
//! - [`learning`]: replay buffer, networks, the off-policy core, SAC/TD3/DDPG losses; names no
//!   other room (no MuJoCo, no task).
//! - [`task`]: the throwing task: demonstration, kernel, action box, scenes, observations, reward, env.
//! - [`pipeline`]: tasks for the learner, the worker pool and learner loop, evaluation, run files.
//! - [`experiments`]: what runs many throws and runs: the oracle, benchmarks, sweeps, reports' tables.
//! - [`report`]: pictures (plots, the PFR heatmap) and their font.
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
