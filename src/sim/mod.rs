//! The simulator: MuJoCo through mujoco-rs. It loads the MJCF scene, resolves every name it needs
//! to ids once, and offers the operations a throw needs (pose the arm, grasp and release, place
//! basket and obstacles, step, read contacts), and a second model of the object and the static
//! scene alone that a throw may go on in once the arm no longer matters (`ObjectSim`). It knows
//! nothing of kernels, rewards or learners.
mod chain_kinematics;
mod contact_gate;
mod geometry;
mod ids;
pub mod log;
mod object_sim;
mod object_variant;
mod scene_model;
mod simulator;

pub use contact_gate::ContactGate;
pub use geometry::{Aabb, Obb, Sphere};
pub use ids::{GeomKind, SceneIds, WorldIds, ARM_JOINTS, OBSTACLE_SLOTS};
pub use object_sim::ObjectSim;
pub use object_variant::ObjectVariant;
pub use scene_model::ContactFlags;
pub use simulator::{BASKET_INNER_HALF_WIDTH, BASKET_WALL, GraspOffset, Simulator};
