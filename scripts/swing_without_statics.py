"""Diagnostic for the throw-cost issue (official MuJoCo bindings, benchmark-only): is the swing
before the release the same, bit for bit, in a model without the static bodies it never touches,
and how much cheaper is a step there?

Steps throw_milk.xml and a copy without the right arm, the table and the basket (and, with
--no-obstacles, without the obstacle slots) through the same 0.6 s swing of the throwing arm with
the object welded in the hand, then compares qpos and qvel exactly and times mj_step in
mujoco.rollout (best of 7 rounds of 2000 steps). No contact occurs on this swing; a throw whose
arm or held object can reach a removed body would have to stay in the full model. It also times
both models with contact detection switched off (mjDSBL_CONTACT), which changes nothing on a
swing where detection finds no contact: the cheapest a bit-exact swing step can be without
changing MuJoCo itself, the bound on both levers together.

    pip install mujoco==3.17.0 && python scripts/swing_without_statics.py [--no-obstacles]
"""
import argparse
import time

import mujoco
import numpy as np
from mujoco import rollout

ARM = ["left_shoulder_pan", "left_shoulder_lift", "left_elbow", "left_wrist_1", "left_wrist_2", "left_wrist_3"]


def load(path, removed):
    spec = mujoco.MjSpec.from_file(path)
    for name in removed:
        spec.delete(spec.body(name))
    for pair in list(spec.pairs):  # the object's explicit pairs name removed geoms
        spec.delete(pair)
    return spec.compile()


def start(m):
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.eq_active[:] = 1
    joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ARM]
    qpos = [m.jnt_qposadr[j] for j in joints]
    pos = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n + "_pos") for n in ARM]
    vel = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n + "_vel") for n in ARM]
    d.ctrl[pos] = d.qpos[qpos]
    mujoco.mj_forward(m, d)
    return d, qpos, pos, vel


def step_cost(m, d):
    n = 2000
    ctrl = np.tile(d.ctrl.copy(), (n, 1))[None]
    state = np.zeros((1, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(m, d, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    best = float("inf")
    for _ in range(7):
        t = time.perf_counter()
        rollout.rollout(m, d, state, ctrl)
        best = min(best, (time.perf_counter() - t) / n)
    return best * 1e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mjcf", default="mjcf/throw_milk.xml")
    ap.add_argument("--no-obstacles", action="store_true", help="also remove the obstacle slots")
    args = ap.parse_args()
    removed = ["right_base", "table", "basket"] + ([f"obstacle_{k}" for k in range(8)] if args.no_obstacles else [])
    models = [mujoco.MjModel.from_xml_path(args.mjcf), load(args.mjcf, removed)]
    runs = [(m, *start(m)) for m in models]
    q0 = runs[0][1].qpos[runs[0][2]].copy()
    amp, duration = np.array([0.8, -0.6, 1.0, -0.5, 0.3, 0.0]), 0.6
    contacts = 0
    for _ in range(300):
        t = runs[0][1].time
        s = min(t / duration, 1.0)
        q = q0 + amp * (0.5 - 0.5 * np.cos(np.pi * s))
        qd = amp * 0.5 * np.pi / duration * np.sin(np.pi * s) if t < duration else 0 * amp
        for m, d, _, pos, vel in runs:
            d.ctrl[pos], d.ctrl[vel] = q, qd
            mujoco.mj_step(m, d)
            contacts += d.ncon
    (mf, a, *_), (mr, b, *_) = runs
    same = np.array_equal(a.qpos, b.qpos) and np.array_equal(a.qvel, b.qvel)
    print(f"removed: {', '.join(removed)}; bodies {mf.nbody} -> {mr.nbody}, geoms {mf.ngeom} -> {mr.ngeom}")
    print(f"300 swing steps, {contacts} contacts: qpos and qvel {'identical, bit for bit' if same else 'DIFFER'} (max |dq| {np.abs(a.qpos - b.qpos).max():.3g})")
    full, lean = step_cost(mf, a), step_cost(mr, b)
    print(f"mj_step: {full:.2f} us full model, {lean:.2f} us without them ({lean / full:.2f})")
    for m in (mf, mr):
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    full_nc, lean_nc = step_cost(mf, a), step_cost(mr, b)
    print(f"mj_step without contact detection: {full_nc:.2f} us full model ({full_nc / full:.2f}), "
          f"{lean_nc:.2f} us without them ({lean_nc / full:.2f} of the full model's step)")


if __name__ == "__main__":
    main()
