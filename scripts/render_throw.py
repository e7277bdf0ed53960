"""Renders one throw in 3D for a person to check by looking: the scene of a `safethrow episode`
(basket, obstacles) with the object's flight drawn as a dotted line from release to the end.

    python3 -m pip install mujoco==3.17.0 pillow   # and an OpenGL: e.g. apt-get install libosmesa6
    cargo run --release -- episode --seed 3 --obstacles 3 --trace --json > /tmp/ep.json
    MUJOCO_GL=osmesa python3 scripts/render_throw.py /tmp/ep.json results/throw.png

Uses MuJoCo's official Python bindings only; safethrow's JSON gives the scene and the trace.
"""
import json
import pathlib
import sys

import mujoco
import numpy as np
from PIL import Image


def main(episode_json: str, out_png: str) -> None:
    ep = json.loads(pathlib.Path(episode_json).read_text())
    mjcf = pathlib.Path(__file__).resolve().parent.parent / "mjcf" / f"throw_{ep['object']}.xml"
    model = mujoco.MjModel.from_xml_path(str(mjcf))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    data.mocap_pos[model.body("basket").mocapid[0]] = ep["basket"]
    for slot, obstacle in enumerate(ep["obstacles"]):
        model.geom(f"obstacle_{slot}").size = obstacle["half_size"]
        data.mocap_pos[model.body(f"obstacle_{slot}").mocapid[0]] = obstacle["centre"]
    mujoco.mj_forward(model, data)

    renderer = mujoco.Renderer(model, 600, 900)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = [0.8, 0.3, 0.7]
    camera.distance, camera.azimuth, camera.elevation = 4.0, 145.0, -22.0
    renderer.update_scene(data, camera)
    scene = renderer.scene
    for point in ep.get("trace") or []:
        if scene.ngeom >= scene.maxgeom:
            break
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([0.015, 0, 0]),
                            np.array(point["pos"], dtype=float), np.eye(3).flatten(), np.array([1, 0.8, 0, 1], dtype=np.float32))
        scene.ngeom += 1
    Image.fromarray(renderer.render()).save(out_png)
    print(f"wrote {out_png}: {ep['object']}, seed {ep['seed']}, {len(ep['obstacles'])} obstacles, "
          f"success {ep['success']}, collision {ep['collision']}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
