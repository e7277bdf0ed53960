//! The simulator: MuJoCo through mujoco-rs. It loads the MJCF scene, resolves every name it needs
//! to ids once, and offers the operations a throw needs (pose the arm, grasp and release, place
//! basket and obstacles, step, read contacts). It knows nothing of kernels, rewards or learners.
mod ids;
pub mod log;
mod object_variant;
mod simulator;

pub use ids::{GeomKind, SceneIds, ARM_JOINTS, OBSTACLE_SLOTS};
pub use object_variant::ObjectVariant;
pub use simulator::{BASKET_INNER_HALF_WIDTH, BASKET_WALL, ContactFlags, GraspOffset, Simulator};
