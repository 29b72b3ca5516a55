"""Offscreen rendering of the scene.

Set ``MUJOCO_GL`` before Python starts: ``egl`` with a GPU, ``osmesa`` (with
``PYOPENGL_PLATFORM=osmesa`` and Debian's ``libosmesa6``) on machines without one.
"""

from __future__ import annotations

import mujoco
import numpy as np

from exoglove.sim.scene import OBJECT_CAMERA


def render_frame(model: mujoco.MjModel, qpos: np.ndarray, width: int = 480, height: int = 360,
                 camera: str | mujoco.MjvCamera = OBJECT_CAMERA) -> np.ndarray:
    """(height, width, 3) uint8 image of ``model`` at joint positions ``qpos``."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, camera=camera)
        return renderer.render().copy()
