//! What one throw produced, scored as the paper scores it.
use super::impact::ImpactStats;
use super::kernel::KernelParams;
use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Release {
    /// Release time after the motion started (s).
    pub t: f64,
    pub pos: [f64; 3],
    pub vel: [f64; 3],
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TracePoint {
    pub t: f64,
    pub pos: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThrowOutcome {
    pub reward: f64,
    /// Landed and no collision: the paper's safe successful throw.
    pub success: bool,
    /// The object or the arm touched an obstacle at some time.
    pub collision: bool,
    /// False if MuJoCo raised a warning (or, on the fast path, a saved state could not be put
    /// back): such a throw is never scored.
    pub valid: bool,
    /// The object's centre is inside the basket's inner box when the episode ends (at rest, or
    /// still rolling there when the time cap arrives). Once a collision is known the episode
    /// stops after θ (the reward is 0 whatever follows), so a colliding throw that would still
    /// have landed reports false.
    pub landed: bool,
    pub d_g: f64,
    pub d_g_start: f64,
    pub d_r: f64,
    /// Largest gap between a commanded and the actual joint angle during the motion (rad): how
    /// well the servos track the kernel (until the throw left the full model, on the fast path).
    pub max_tracking_error: f64,
    /// Seconds after release during which the object still touched the arm or gripper (a clean
    /// release leaves the hand at once).
    pub arm_contact_after_release: f64,
    /// During the motion: the arm's fastest joint (rad/s; the UR5e allows π) and its largest
    /// actuator force as a fraction of that joint's limit (1 = saturated).
    pub peak_joint_speed: f64,
    pub peak_torque_fraction: f64,
    /// Where the object first touched something after release (its final position if never).
    pub landing: [f64; 3],
    /// When that first touch happened (s after the motion started; the end time if never).
    pub landing_t: f64,
    pub final_pos: [f64; 3],
    pub release: Release,
    pub params: KernelParams,
    /// Why the simulation stopped.
    pub end: &'static str,
    pub sim_time: f64,
    pub steps: usize,
    /// Of those, the steps of the full dual-arm model (the rest: the object alone).
    pub full_steps: usize,
    /// Of the full model's steps, those that skipped contact detection (`sim.contact_gate`).
    pub skipped_detections: usize,
    /// When the throw left the full model for the object alone (None: it never did, or it came
    /// back because the commanded arm neared the object, `fell_back`).
    pub handoff_t: Option<f64>,
    pub fell_back: bool,
    pub warnings: i64,
    /// The first impact and the settling after it.
    pub impact: ImpactStats,
    /// Where the object first touched an obstacle after its release (None if it never did;
    /// the arm's own obstacle contacts count as collisions but not here).
    pub first_obstacle_contact: Option<TracePoint>,
    /// When the object's centre last entered the basket's inner box (simulated time; None if
    /// never): its landing in the basket, whatever it touched before (a rim, the table).
    pub basket_entry_t: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trace: Option<Vec<TracePoint>>,
}
