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

/// The names every model of the throwing scene has, with or without the arm: the object, the
/// basket, the obstacle slots and what each geom is.
#[derive(Debug, Clone)]
pub struct WorldIds {
    pub object_body: usize,
    /// The object's geoms.
    pub object_geoms: Vec<usize>,
    /// Farthest any point of the object lies from its body origin (m): |geom offset| + the
    /// geom's bounding radius, over its geoms.
    pub object_radius: f64,
    pub object_qpos: usize,
    pub object_dof: usize,
    pub basket_mocap: usize,
    pub obstacle_body: [usize; OBSTACLE_SLOTS],
    pub obstacle_mocap: [usize; OBSTACLE_SLOTS],
    pub obstacle_geom: [usize; OBSTACLE_SLOTS],
    pub geom_kind: Vec<GeomKind>,
}

/// The full scene's names: the world's and the throwing arm's.
#[derive(Debug, Clone)]
pub struct SceneIds {
    pub world: WorldIds,
    pub arm_qpos: [usize; 6],
    pub arm_dof: [usize; 6],
    /// Each arm joint's actuator force limit (N·m: the upper end of its actuatorfrcrange).
    pub arm_force_limit: [f64; 6],
    pub finger_qpos: [usize; 2],
    pub finger_dof: [usize; 2],
    pub arm_pos_actuator: [usize; 6],
    pub arm_vel_actuator: [usize; 6],
    pub finger_actuator: [usize; 2],
    /// The arm's joints (pan first), for their anchors.
    pub arm_joint: [usize; 6],
    /// The throwing arm's collision geoms (the gripper's included), and which ride on a finger.
    pub arm_geoms: Vec<usize>,
    pub arm_geom_on_finger: Vec<bool>,
    pub gripper_body: usize,
    pub grasp_eq: usize,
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

impl WorldIds {
    /// Resolves the world's names; geoms of bodies under `arm_root` (the throwing arm's base,
    /// absent from a model of the object alone) are the arm's.
    pub fn resolve(model: &MjModel, arm_root: Option<usize>) -> Result<Self> {
        let object_joint = id(model, MjtObjBase::mjOBJ_JOINT, "object_free")?;
        let object_body = id(model, MjtObjBase::mjOBJ_BODY, "object")?;
        let basket_body = id(model, MjtObjBase::mjOBJ_BODY, "basket")?;
        let basket_mocap = mocap_of(model, "basket")?;
        let mut obstacle_mocap = [0; OBSTACLE_SLOTS];
        let mut obstacle_geom = [0; OBSTACLE_SLOTS];
        let mut obstacle_body = [0; OBSTACLE_SLOTS];
        for k in 0..OBSTACLE_SLOTS {
            let name = format!("obstacle_{k}");
            obstacle_body[k] = id(model, MjtObjBase::mjOBJ_BODY, &name)?;
            obstacle_mocap[k] = mocap_of(model, &name)?;
            obstacle_geom[k] = id(model, MjtObjBase::mjOBJ_GEOM, &name)?;
        }
        let floor = id(model, MjtObjBase::mjOBJ_GEOM, "floor")?;
        // A geom belongs to the throwing arm if its body descends from the arm's base.
        let parent = model.body_parentid();
        let in_arm = |mut b: usize| {
            let Some(root) = arm_root else { return false };
            if b == root {
                return false;
            }
            loop {
                if b == root {
                    return true;
                }
                if b == 0 {
                    return false;
                }
                b = parent[b] as usize;
            }
        };
        let geom_kind = model
            .geom_bodyid()
            .iter()
            .enumerate()
            .map(|(g, &b)| {
                let b = b as usize;
                if g == floor {
                    GeomKind::Floor
                } else if obstacle_body.contains(&b) {
                    GeomKind::Obstacle
                } else if b == object_body {
                    GeomKind::Object
                } else if b == basket_body {
                    GeomKind::Basket
                } else if in_arm(b) {
                    GeomKind::Arm
                } else {
                    GeomKind::Fixture
                }
            })
            .collect();
        let object_geoms: Vec<usize> = (0..model.ngeom() as usize).filter(|&g| model.geom_bodyid()[g] as usize == object_body).collect();
        let object_radius = object_geoms
            .iter()
            .map(|&g| {
                let p = model.geom_pos()[g];
                (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() + model.geom_rbound()[g]
            })
            .fold(0.0, f64::max);
        Ok(Self {
            object_body,
            object_geoms,
            object_radius,
            object_qpos: model.jnt_qposadr()[object_joint] as usize,
            object_dof: model.jnt_dofadr()[object_joint] as usize,
            basket_mocap,
            obstacle_body,
            obstacle_mocap,
            obstacle_geom,
            geom_kind,
        })
    }
}

impl SceneIds {
    pub fn resolve(model: &MjModel) -> Result<Self> {
        let joint = |name: &str| id(model, MjtObjBase::mjOBJ_JOINT, name);
        let actuator = |name: &str| id(model, MjtObjBase::mjOBJ_ACTUATOR, name);
        let qpos_of = |j: usize| model.jnt_qposadr()[j] as usize;
        let dof_of = |j: usize| model.jnt_dofadr()[j] as usize;

        let mut arm_qpos = [0; 6];
        let mut arm_dof = [0; 6];
        let mut arm_joint = [0; 6];
        let mut arm_force_limit = [0.0; 6];
        let mut arm_pos_actuator = [0; 6];
        let mut arm_vel_actuator = [0; 6];
        for (k, name) in ARM_JOINTS.iter().enumerate() {
            let j = joint(name)?;
            arm_joint[k] = j;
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
        let left_base = id(model, MjtObjBase::mjOBJ_BODY, "left_base")?;
        let world = WorldIds::resolve(model, Some(left_base))?;
        let arm_geoms: Vec<usize> = (0..model.ngeom() as usize)
            .filter(|&g| world.geom_kind[g] == GeomKind::Arm && (model.geom_contype()[g] != 0 || model.geom_conaffinity()[g] != 0))
            .collect();
        let finger_bodies: Vec<usize> = FINGER_JOINTS.iter().map(|n| joint(n).map(|j| model.jnt_bodyid()[j] as usize)).collect::<Result<_>>()?;
        let arm_geom_on_finger = arm_geoms.iter().map(|&g| finger_bodies.contains(&(model.geom_bodyid()[g] as usize))).collect();
        Ok(Self {
            world,
            arm_qpos,
            arm_dof,
            arm_force_limit,
            finger_qpos,
            finger_dof,
            arm_pos_actuator,
            arm_vel_actuator,
            finger_actuator,
            arm_joint,
            arm_geoms,
            arm_geom_on_finger,
            gripper_body: id(model, MjtObjBase::mjOBJ_BODY, "left_gripper")?,
            grasp_eq: id(model, MjtObjBase::mjOBJ_EQUALITY, "grasp")?,
        })
    }
}
