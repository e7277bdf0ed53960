//! Work made of many throws: the solvability oracle, the environment benchmark and the
//! demonstration-kernel baseline survey.
pub mod arcs;
pub mod baseline;
pub mod bench;
pub mod claims;
pub mod drop;
pub mod failures;
pub mod fast_path_check;
pub mod fidelity;
pub mod grid_ablation;
pub mod handover;
pub mod levels;
pub mod oracle;
pub mod presets;
pub mod robust_throw;
pub mod saturation;
pub mod scene_capacity;
pub mod slurm;
pub mod sweep;
pub mod table1;
pub mod task_check;
pub mod bench_floor;
pub mod bench_learner;
pub mod bench_precision;
