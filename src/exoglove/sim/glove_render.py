"""A picture of the exoglove on the hand: relaxed, and with the contraction cable pulled."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402

from exoglove.sim.glove import GLOVE_ACTUATORS, GloveConfig  # noqa: E402
from exoglove.sim.render import render_frame  # noqa: E402
from exoglove.sim.scene import build_scene  # noqa: E402

HAND_CAMERA_DISTANCE_M = 0.35


def render_glove(png: str | Path, command: float = 1.0, glove: GloveConfig = GloveConfig()) -> Path:
    """Write ``png``: the relaxed gloved hand beside the hand after 1 s of contraction ``command``."""
    model = build_scene(None, None, glove)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    relaxed = data.qpos.copy()
    data.ctrl[model.actuator(GLOVE_ACTUATORS[0]).id] = command
    mujoco.mj_step(model, data, nstep=500)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = data.xpos[model.body("thirdmc").id]
    camera.distance, camera.azimuth, camera.elevation = HAND_CAMERA_DISTANCE_M, 180.0, -20.0
    images = [render_frame(model, qpos, camera=camera) for qpos in (relaxed, data.qpos.copy())]
    figure, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for axis, image, title in zip(axes, images, ("relaxed", f"contraction {command:g}")):
        axis.imshow(image)
        axis.set_title(title)
        axis.axis("off")
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(png, dpi=100, bbox_inches="tight")
    plt.close(figure)
    return png
