"""A frame of a trial, rendered headless with MuJoCo (EGL): the arm at the end of a 20 s
left-hand squiggly trial, drawn in ``models/scene.xml`` (base plate, floor, light), the
target path (green) and the stylus tip's path (red).

    python examples/render_arm.py --out docs/images/arm.png   # MUJOCO_GL=egl unless set
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless; read when mujoco is first imported

import argparse
from pathlib import Path

import mujoco
import numpy as np

from skillsim.envs.guidance_env import CAMERA
from skillsim.outputs import writing
from skillsim.resources import model_path
from skillsim.session import Session, trial_config

#: the path's and the tip's markers: small spheres, colour RGBA 0-1 and radius m
PATH_RGBA, PATH_RADIUS_M = (0.2, 0.8, 0.3, 1.0), 0.0008
TIP_RGBA, TIP_RADIUS_M = (0.9, 0.1, 0.1, 1.0), 0.0011
#: the camera: on the point between the device's origin and the path, closer and higher than
#: the env's (distance m, angles deg)
DISTANCE_M, ELEVATION_DEG = 0.45, -35.0


def add_spheres(scene: mujoco.MjvScene, points: np.ndarray, rgba: tuple, radius: float) -> None:
    """``points`` (n, 3) m as spheres of ``radius`` m in ``scene``, as many as it has room
    for."""
    for point in points:
        if scene.ngeom >= scene.maxgeom:
            return
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.full(3, radius),
            point,
            np.eye(3).ravel(),
            np.array(rgba, dtype=np.float32),
        )
        scene.ngeom += 1


def render(seconds: float, width: int, height: int) -> np.ndarray:
    """The frame, (height, width, 3) uint8, after ``seconds`` of an unguided left-hand trial:
    the session's joint angles set on ``models/scene.xml``."""
    config = trial_config("squiggly", "left", seed=1, duration_s=seconds, guidance="none")
    session = Session(config)
    trace = session.run()
    scene = mujoco.MjModel.from_xml_path(str(model_path().parent / "scene.xml"))
    data = mujoco.MjData(scene)
    for joint in ("yaw", "shoulder", "elbow"):
        address = scene.joint(joint).qposadr[0]
        data.qpos[address] = session.data.qpos[session.model.joint(joint).qposadr[0]]
    mujoco.mj_forward(scene, data)
    scene.vis.global_.offwidth = max(scene.vis.global_.offwidth, width)
    scene.vis.global_.offheight = max(scene.vis.global_.offheight, height)
    path = config.scenario.path_points(400)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = 0.5 * path.mean(0)
    camera.distance, camera.azimuth = DISTANCE_M, CAMERA["azimuth"]
    camera.elevation = ELEVATION_DEG
    with mujoco.Renderer(scene, height, width, max_geom=4000) as renderer:
        renderer.update_scene(data, camera)
        add_spheres(renderer.scene, path, PATH_RGBA, PATH_RADIUS_M)
        add_spheres(renderer.scene, trace.true[::3], TIP_RGBA, TIP_RADIUS_M)
        return renderer.render()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/images/arm.png"))
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=640)
    args = parser.parse_args()
    frame = render(args.seconds, args.width, args.height)
    import matplotlib.image

    with writing(args.out) as target:
        matplotlib.image.imsave(target, frame, format="png")
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()
