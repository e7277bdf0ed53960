"""Benchmark-only: the same throw as safethrow's, written as an SB3 user would write it on the
official MuJoCo Python bindings (pure Python and numpy around mj_step), on the same MJCF.

What it takes from safethrow is set-up data, never per-throw work: the fitted kernel's knots,
the action box and the simulation settings (`safethrow._native.Env.throw_setup()`). Per throw it
does what safethrow's Rust loop does (src/task/env.rs run_throw): pose basket and obstacles
(mocap), put the arm at the kernel's start and weld the object into the gripper, then per 2 ms
step the kernel setpoint (cubic Hermite over the knots), the 180 °/s rate limit, the release,
mj_step, the contact scan and the stop rules; then the reward. `PyThrowEnv` wraps it as a
Gymnasium EPR environment with its own scene sampler (the Rust sampler's ranges and gaps; it
skips the fixture and held-object clearances, which changes which scenes, not the cost of one).
`scripts/bench_python.py` checks it against the Rust outcome on seeded scenes before timing it.
"""
from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np

ARM = ["left_shoulder_pan", "left_shoulder_lift", "left_elbow", "left_wrist_1", "left_wrist_2", "left_wrist_3"]
FINGERS = ["left_finger_a", "left_finger_b"]
SLOTS = 8
FLOOR, OBSTACLE, OBJECT, ARM_KIND, BASKET, FIXTURE = range(6)
BASKET_INNER_HALF = (0.225, 0.225)
BASKET_OUTER_HALF = 0.245
BASKET_FLOOR_Z, BASKET_RIM_Z = 0.02, 0.27


def reward(collision, landed, d_g, d_g_start):
    if collision:
        return 0.0
    if landed:
        return 1.0
    rho = 0.9 * np.exp(-100.0 * d_g * d_g) + 0.1 * np.exp(-2.0 * d_g * d_g)
    d_r = max(d_g - d_g_start, 0.0)
    return float(rho - (1.0 - np.exp(-10.0 * d_r * d_r)))


class Kernel:
    def __init__(self, knots):
        self.k = np.asarray(knots, dtype=np.float64)
        n = len(self.k)
        self.segments = float(n - 1)
        t = np.zeros_like(self.k)
        t[1:-1] = 0.5 * (self.k[2:] - self.k[:-2])
        self.tan = t

    def setpoint(self, p, t):
        """(q, qd) at time t for params p = (pan_start, pan_end, release_time, duration)."""
        pan_start, pan_end, _, duration = p
        x = min(max(t / duration, 0.0), 1.0) * self.segments
        i = min(int(np.floor(x)), len(self.k) - 2)
        u = x - i
        u2, u3 = u * u, u * u * u
        h00, h10, h01, h11 = 2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2
        d00, d10, d01, d11 = 6.0 * u2 - 6.0 * u, 3.0 * u2 - 4.0 * u + 1.0, -6.0 * u2 + 6.0 * u, 3.0 * u2 - 2.0 * u
        p0, p1, m0, m1 = self.k[i], self.k[i + 1], self.tan[i], self.tan[i + 1]
        value = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
        rate = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) * self.segments
        span = pan_end - pan_start
        q = value.copy()
        q[0] = pan_start + span * value[0]
        qd = np.zeros(6)
        if 0.0 < t < duration:
            qd[0] = span * rate[0] / duration
            qd[1:] = rate[1:] / duration
        return q, qd


class PyThrow:
    """One MuJoCo model + data and the throw loop."""

    def __init__(self, setup: dict):
        self.s = setup
        self.kernel = Kernel(setup["knots"])
        m = mujoco.MjModel.from_xml_path(str(setup["mjcf_file"]))
        m.opt.timestep = setup["timestep"]
        self.m, self.d = m, mujoco.MjData(m)
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        aid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
        bid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)
        self.arm_qpos = np.array([m.jnt_qposadr[jid(n)] for n in ARM])
        self.arm_dof = np.array([m.jnt_dofadr[jid(n)] for n in ARM])
        self.pos_act = np.array([aid(n + "_pos") for n in ARM])
        self.vel_act = np.array([aid(n + "_vel") for n in ARM])
        self.finger_qpos = np.array([m.jnt_qposadr[jid(n)] for n in FINGERS])
        self.finger_dof = np.array([m.jnt_dofadr[jid(n)] for n in FINGERS])
        self.finger_act = np.array([aid(n + "_pos") for n in FINGERS])
        obj_joint = jid("object_free")
        self.oq, self.od = m.jnt_qposadr[obj_joint], m.jnt_dofadr[obj_joint]
        self.object_body, self.gripper = bid("object"), bid("left_gripper")
        self.grasp = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "grasp")
        self.relpos = m.eq_data[self.grasp][3:6].copy()
        self.relquat = m.eq_data[self.grasp][6:10].copy()
        self.basket_mocap = m.body_mocapid[bid("basket")]
        self.obstacle_bodies = [bid(f"obstacle_{k}") for k in range(SLOTS)]
        self.obstacle_mocap = [m.body_mocapid[b] for b in self.obstacle_bodies]
        floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        left_base, basket = bid("left_base"), bid("basket")

        def descends(b, root):
            while True:
                if b == root:
                    return True
                if b == 0:
                    return False
                b = m.body_parentid[b]

        kinds = []
        for g in range(m.ngeom):
            b = m.geom_bodyid[g]
            if g == floor:
                kinds.append(FLOOR)
            elif b in self.obstacle_bodies:
                kinds.append(OBSTACLE)
            elif b == self.object_body:
                kinds.append(OBJECT)
            elif b == basket:
                kinds.append(BASKET)
            elif b != left_base and descends(b, left_base):
                kinds.append(ARM_KIND)
            else:
                kinds.append(FIXTURE)
        self.kinds = np.array(kinds, dtype=np.int8)
        self.wmin, self.wmax = np.array(setup["workspace_min"]), np.array(setup["workspace_max"])
        self.held = self._held_position()

    def params(self, a):
        demo, hw = self.s["demo"], self.s["halfwidths"]
        duration = demo[3] + a[3] * hw[3]
        fraction = self.s["demo_fraction"] + a[2] * hw[2]
        return (demo[0] + a[0] * hw[0], demo[1] + a[1] * hw[1], fraction * duration, duration)

    def _arm_at_rest(self, q):
        d, fc = self.d, self.s["finger_closed"]
        d.qpos[self.arm_qpos] = q
        d.qpos[self.finger_qpos] = fc
        d.qvel[self.arm_dof] = 0.0
        d.qvel[self.finger_dof] = 0.0
        d.ctrl[self.pos_act] = q
        d.ctrl[self.vel_act] = 0.0
        d.ctrl[self.finger_act] = fc

    def _grasp(self):
        m, d = self.m, self.d
        mujoco.mj_kinematics(m, d)
        gq = d.xquat[self.gripper]
        off = np.zeros(3)
        mujoco.mju_rotVecQuat(off, self.relpos, gq)
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, gq, self.relquat)
        d.qpos[self.oq : self.oq + 3] = d.xpos[self.gripper] + off
        d.qpos[self.oq + 3 : self.oq + 7] = quat
        d.qvel[self.od : self.od + 6] = 0.0
        d.eq_active[self.grasp] = 1
        mujoco.mj_kinematics(m, d)

    def _held_position(self):
        mujoco.mj_resetData(self.m, self.d)
        self._arm_at_rest(self.kernel.setpoint(self.s["demo"], 0.0)[0])
        self._grasp()
        return self.d.qpos[self.oq : self.oq + 3].copy()

    def throw(self, scene: dict, a) -> dict:
        """One throw at `scene` ({basket, obstacles: [{centre, half_size}]}) with action a."""
        m, d, s = self.m, self.d, self.s
        p = self.params(a)
        mujoco.mj_resetData(m, d)
        basket = np.asarray(scene["basket"], dtype=np.float64)
        d.mocap_pos[self.basket_mocap] = basket
        obstacles = scene["obstacles"]
        for k in range(SLOTS):
            if k < len(obstacles):
                d.mocap_pos[self.obstacle_mocap[k]] = obstacles[k]["centre"]
            else:
                d.mocap_pos[self.obstacle_mocap[k]] = (20.0, float(k), -5.0)
        q_cmd = self.kernel.setpoint(p, 0.0)[0]
        self._arm_at_rest(q_cmd)
        self._grasp()
        d_g_start = float(np.hypot(*(self.held[:2] - basket[:2])))
        dt = m.opt.timestep
        vmax = s["max_joint_speed"]
        max_step = vmax * dt
        released_t = None
        collision = False
        resting_for = 0.0
        kinds = self.kinds
        end = None
        while True:
            t = d.time
            q, qd = self.kernel.setpoint(p, t)
            q_cmd = q_cmd + np.clip(q - q_cmd, -max_step, max_step)
            d.ctrl[self.pos_act] = q_cmd
            d.ctrl[self.vel_act] = np.clip(qd, -vmax, vmax)
            if released_t is None and t >= p[2] - 0.5 * dt:
                released_t = t
                d.eq_active[self.grasp] = 0
                d.ctrl[self.finger_act] = s["finger_open"]
            mujoco.mj_step(m, d)
            t = d.time
            if d.warning.number.sum() > 0:
                end = "mujoco_warning"
                break
            on_floor = False
            if d.ncon:
                g = d.contact.geom
                ka, kb = kinds[g[:, 0]], kinds[g[:, 1]]
                obj = (ka == OBJECT) | (kb == OBJECT)
                obst = (ka == OBSTACLE) | (kb == OBSTACLE)
                arm = (ka == ARM_KIND) | (kb == ARM_KIND)
                collision |= bool(np.any(obst & (obj | arm)))
                on_floor = bool(np.any(obj & ((ka == FLOOR) | (kb == FLOOR))))
            if released_t is None:
                continue
            pos = d.qpos[self.oq : self.oq + 3]
            vel = d.qvel[self.od : self.od + 3]
            resting_for = resting_for + dt if np.sqrt(vel @ vel) < s["rest_speed"] else 0.0
            if t < p[3]:
                continue
            if collision:
                end = "collision"
                break
            if resting_for >= s["rest_time"]:
                end = "rest"
                break
            over = abs(pos[0] - basket[0]) <= BASKET_OUTER_HALF and abs(pos[1] - basket[1]) <= BASKET_OUTER_HALF
            if on_floor and not over:
                end = "floor"
                break
            if np.any(pos < self.wmin) or np.any(pos > self.wmax):
                end = "left_workspace"
                break
            if t - released_t >= s["post_release_cap"]:
                end = "time_cap"
                break
        final = d.qpos[self.oq : self.oq + 3].copy()
        valid = end != "mujoco_warning"
        landed = valid and abs(final[0] - basket[0]) <= BASKET_INNER_HALF[0] and abs(final[1] - basket[1]) <= BASKET_INNER_HALF[1] and BASKET_FLOOR_Z <= final[2] <= BASKET_RIM_Z
        d_g = float(np.hypot(final[0] - basket[0], final[1] - basket[1]))
        return {
            "reward": reward(collision, landed, d_g, d_g_start),
            "success": bool(landed and not collision),
            "landed": bool(landed),
            "collision": collision,
            "valid": valid,
            "end": end,
            "final_pos": final,
        }


class PyThrowEnv(gym.Env):
    """The EPR task on PyThrow: 13 + 6K observations, one throw per episode."""

    def __init__(self, setup: dict, obstacles: int):
        self.t = PyThrow(setup)
        self.k = obstacles
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (13 + 6 * obstacles,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.scene = None

    def _sample(self):
        s, rng = self.t.s, self.np_random
        while True:
            basket = np.array([rng.uniform(*s["basket_x"]), rng.uniform(*s["basket_y"]), 0.0])
            half = np.asarray(s["obstacle_half_size"])
            placed = []
            for _ in range(self.k):
                for _ in range(200):
                    c = np.array([rng.uniform(s["region_x"][0] + half[0], s["region_x"][1] - half[0]), rng.uniform(s["region_y"][0] + half[1], s["region_y"][1] - half[1]), half[2]])
                    clear_basket = np.any(np.abs(c[:2] - basket[:2]) >= half[:2] + BASKET_OUTER_HALF + s["basket_gap"])
                    clear_others = all(np.any(np.abs(c[:2] - o[:2]) >= 2 * half[:2] + s["obstacle_gap"]) for o in placed)
                    if clear_basket and clear_others:
                        placed.append(c)
                        break
                else:
                    break
            if len(placed) == self.k:
                return {"basket": basket, "obstacles": [{"centre": c, "half_size": half} for c in placed]}

    def _obs(self):
        sc, held = self.scene, self.t.held
        b = sc["basket"]
        dx, dy = b[0] - held[0], b[1] - held[1]
        v = list(self.t.s["demo"]) + list(held) + list(b) + [np.hypot(dx, dy), dx, dy]
        for o in sorted(sc["obstacles"], key=lambda o: np.hypot(o["centre"][0], o["centre"][1])):
            x, y, z = o["centre"]
            v += [x, y, z, np.hypot(x, y), x, y]
        return np.asarray(v, dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.scene = self._sample()
        return self._obs(), {}

    def step(self, action):
        o = self.t.throw(self.scene, np.asarray(action, dtype=np.float64))
        return self._obs(), o["reward"], True, False, {"is_success": o["success"]}
