//! Every MJCF name the simulator uses, resolved to an id once when the model is loaded.
use anyhow::{Context, Result, bail};
use mujoco_rs::prelude::*;

/// UR joint names of the throwing arm, in UR order (pan, lift, elbow, wrist 1-3).
pub const ARM_JOINTS: [&str; 6] =
    ["left_shoulder_pan", "left_shoulder_lift", "left_elbow", "left_wrist_1", "left_wrist_2", "left_wrist_3"];
const FINGER_JOINTS: [&str; 2] = ["left_finger_a", "left_finger_b"];
/// Obstacle slots preallocated in scene.xml (`obstacle_0` ...).
pub const OBSTACLE_SLOTS: usize = 8;

/// What a geom is, for the contact scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeomKind {
    Floor,
    Obstacle,
    Object,
    /// The throwing arm and its gripper.
    Arm,
    Basket,
    /// Torso, table, the static right arm.
    Fixture,
}

#[derive(Debug, Clone)]
pub struct SceneIds {
    pub arm_qpos: [usize; 6],
    pub arm_dof: [usize; 6],
    /// Each arm joint's actuator force limit (N·m: the upper end of its actuatorfrcrange).
    pub arm_force_limit: [f64; 6],
    pub finger_qpos: [usize; 2],
    pub finger_dof: [usize; 2],
    pub arm_pos_actuator: [usize; 6],
    pub arm_vel_actuator: [usize; 6],
    pub finger_actuator: [usize; 2],
    pub object_body: usize,
    /// Farthest any point of the object lies from its body origin (m): |geom offset| + the
    /// geom's bounding radius, over its geoms.
    pub object_radius: f64,
    pub object_qpos: usize,
    pub object_dof: usize,
    pub gripper_body: usize,
    pub grasp_eq: usize,
    pub basket_mocap: usize,
    pub obstacle_body: [usize; OBSTACLE_SLOTS],
    pub obstacle_mocap: [usize; OBSTACLE_SLOTS],
    pub obstacle_geom: [usize; OBSTACLE_SLOTS],
    pub geom_kind: Vec<GeomKind>,
}

fn id(model: &MjModel, kind: MjtObjBase, name: &str) -> Result<usize> {
    model.name_to_id(kind, name).with_context(|| format!("the MJCF model has no {kind:?} named '{name}'"))
}

fn mocap_of(model: &MjModel, body_name: &str) -> Result<usize> {
    let body = id(model, MjtObjBase::mjOBJ_BODY, body_name)?;
    let mid = model.body_mocapid()[body];
    if mid < 0 {
        bail!("body '{body_name}' must be a mocap body");
    }
    Ok(mid as usize)
}

impl SceneIds {
    pub fn resolve(model: &MjModel) -> Result<Self> {
        let joint = |name: &str| id(model, MjtObjBase::mjOBJ_JOINT, name);
        let actuator = |name: &str| id(model, MjtObjBase::mjOBJ_ACTUATOR, name);
        let qpos_of = |j: usize| model.jnt_qposadr()[j] as usize;
        let dof_of = |j: usize| model.jnt_dofadr()[j] as usize;

        let mut arm_qpos = [0; 6];
        let mut arm_dof = [0; 6];
        let mut arm_force_limit = [0.0; 6];
        let mut arm_pos_actuator = [0; 6];
        let mut arm_vel_actuator = [0; 6];
        for (k, name) in ARM_JOINTS.iter().enumerate() {
            let j = joint(name)?;
            arm_qpos[k] = qpos_of(j);
            arm_dof[k] = dof_of(j);
            arm_force_limit[k] = model.jnt_actfrcrange()[j][1];
            arm_pos_actuator[k] = actuator(&format!("{name}_pos"))?;
            arm_vel_actuator[k] = actuator(&format!("{name}_vel"))?;
        }
        let mut finger_qpos = [0; 2];
        let mut finger_dof = [0; 2];
        let mut finger_actuator = [0; 2];
        for (k, name) in FINGER_JOINTS.iter().enumerate() {
            let j = joint(name)?;
            finger_qpos[k] = qpos_of(j);
            finger_dof[k] = dof_of(j);
            finger_actuator[k] = actuator(&format!("{name}_pos"))?;
        }
        let object_joint = joint("object_free")?;
        let object_body = id(model, MjtObjBase::mjOBJ_BODY, "object")?;
        let gripper_body = id(model, MjtObjBase::mjOBJ_BODY, "left_gripper")?;
        let grasp_eq = id(model, MjtObjBase::mjOBJ_EQUALITY, "grasp")?;
        let basket_body = id(model, MjtObjBase::mjOBJ_BODY, "basket")?;
        let basket_mocap = mocap_of(model, "basket")?;

        let mut obstacle_mocap = [0; OBSTACLE_SLOTS];
        let mut obstacle_geom = [0; OBSTACLE_SLOTS];
        let mut obstacle_bodies = [0; OBSTACLE_SLOTS];
        for k in 0..OBSTACLE_SLOTS {
            let name = format!("obstacle_{k}");
            obstacle_bodies[k] = id(model, MjtObjBase::mjOBJ_BODY, &name)?;
            obstacle_mocap[k] = mocap_of(model, &name)?;
            obstacle_geom[k] = id(model, MjtObjBase::mjOBJ_GEOM, &name)?;
        }
        let floor = id(model, MjtObjBase::mjOBJ_GEOM, "floor")?;
        let left_base = id(model, MjtObjBase::mjOBJ_BODY, "left_base")?;

        // A geom belongs to the throwing arm if its body descends from left_base.
        let parent = model.body_parentid();
        let descends_from = |mut b: usize, root: usize| loop {
            if b == root {
                return true;
            }
            if b == 0 {
                return false;
            }
            b = parent[b] as usize;
        };
        let geom_kind = model
            .geom_bodyid()
            .iter()
            .enumerate()
            .map(|(g, &b)| {
                let b = b as usize;
                if g == floor {
                    GeomKind::Floor
                } else if obstacle_bodies.contains(&b) {
                    GeomKind::Obstacle
                } else if b == object_body {
                    GeomKind::Object
                } else if b == basket_body {
                    GeomKind::Basket
                } else if b != left_base && descends_from(b, left_base) {
                    GeomKind::Arm
                } else {
                    GeomKind::Fixture
                }
            })
            .collect();

        Ok(Self {
            arm_qpos,
            arm_dof,
            arm_force_limit,
            finger_qpos,
            finger_dof,
            arm_pos_actuator,
            arm_vel_actuator,
            finger_actuator,
            object_body,
            object_radius: model
                .geom_bodyid()
                .iter()
                .enumerate()
                .filter(|&(_, &b)| b as usize == object_body)
                .map(|(g, _)| {
                    let p = model.geom_pos()[g];
                    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() + model.geom_rbound()[g]
                })
                .fold(0.0, f64::max),
            object_qpos: qpos_of(object_joint),
            object_dof: dof_of(object_joint),
            gripper_body,
            grasp_eq,
            basket_mocap,
            obstacle_body: obstacle_bodies,
            obstacle_mocap,
            obstacle_geom,
            geom_kind,
        })
    }
}
