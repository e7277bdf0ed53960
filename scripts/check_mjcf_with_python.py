"""Loads every MJCF scene with MuJoCo's official Python bindings and steps it from the home
keyframe, to show the files are plain MuJoCo (no safethrow code needed).

    python3 -m pip install mujoco==3.17.0 && python3 scripts/check_mjcf_with_python.py

Then `python3 -m mujoco.viewer --mjcf=mjcf/throw_milk.xml` shows the scene.
"""
import pathlib
import sys

import mujoco

root = pathlib.Path(__file__).resolve().parent.parent / "mjcf"
failed = False
for path in [root / "scene.xml", *sorted(root.glob("throw_*.xml"))]:
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    for _ in range(int(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    warnings = sum(w.number for w in data.warning)
    failed |= warnings > 0
    print(f"{path.name}: nq {model.nq}, nv {model.nv}, ngeom {model.ngeom}, 1 s stepped, {warnings} warnings")
sys.exit(1 if failed else 0)
