"""Offscreen rendering of the scene.

Set ``MUJOCO_GL`` before Python starts: ``egl`` with a GPU, ``osmesa`` (with
``PYOPENGL_PLATFORM=osmesa`` and Debian's ``libosmesa6``) on machines without one; on a machine without a
display and without ``MUJOCO_GL``, ``import exoglove`` sets ``osmesa``.

Renders show every geom group (the MyoHand's skin and bones are in groups the default option hides),
and never change the model they are given: they render a copy (:func:`renderable`), with a larger offscreen
buffer where needed and without the table's collision boxes (which z-fight with its visual ones) and myodm's
target sphere.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from exoglove.sim.scene import OBJECT_CAMERA, WRIST_BODY
from exoglove.sim.table import TABLE_BODY

#: Opacity of the reference object's ghost.
GHOST_ALPHA = 0.4
#: Colour of the ghost (RGB).
GHOST_RGB = (0.1, 0.9, 0.2)


def all_groups_option() -> mujoco.MjvOption:
    """A visual option with every geom group enabled (hand skin and bones visible)."""
    option = mujoco.MjvOption()
    option.geomgroup[:] = 1
    return option


#: Site of myodm's scene that marks the object's target (a green sphere at its default place: it hides what the
#: object should do; the reference object's ghost shows it instead).
TARGET_SITE = "target"


def hidden_in_renders(model: mujoco.MjModel) -> tuple[list[int], list[int]]:
    """(geoms, sites) a render leaves out: the table's collision boxes, which lie exactly where its visual boxes are
    (drawn with every group on, the two faces fight for the same depth and the top shatters and flickers), and
    myodm's :data:`TARGET_SITE`."""
    table = model.body(TABLE_BODY).id
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == table and (model.geom_contype[g] or model.geom_conaffinity[g])]
    sites = [s for s in range(model.nsite) if model.site(s).name == TARGET_SITE]
    return geoms, sites


def renderable(model: mujoco.MjModel, width: int, height: int) -> mujoco.MjModel:
    """A copy of ``model`` to render: its offscreen buffer at least ``width`` × ``height``, and what
    :func:`hidden_in_renders` names transparent (the simulated model is never changed)."""
    out = copy.copy(model)
    out.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    out.vis.global_.offheight = max(model.vis.global_.offheight, height)
    geoms, sites = hidden_in_renders(model)
    out.geom_rgba[geoms, 3] = 0.0
    out.site_rgba[sites, 3] = 0.0
    return out


def hand_and_object_camera(model: mujoco.MjModel, data: mujoco.MjData, object_body: str | None,
                           distance_m: float = 0.5, azimuth_deg: float = 135.0,
                           elevation_deg: float = -25.0) -> mujoco.MjvCamera:
    """A free camera looking at the midpoint of the wrist and the object (the wrist alone without
    an object), so both stay in the frame while the arm reaches and lifts."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    wrist = data.xpos[model.body(WRIST_BODY).id]
    target = wrist if object_body is None else 0.5 * (wrist + data.xipos[model.body(object_body).id])
    camera.lookat[:] = target
    camera.distance, camera.azimuth, camera.elevation = distance_m, azimuth_deg, elevation_deg
    return camera


def add_ghost(scene: mujoco.MjvScene, model: mujoco.MjModel, ghost: mujoco.MjData, geoms: np.ndarray) -> int:
    """Draw the visual ones of ``geoms`` (those without collisions) translucent at their poses in
    ``ghost`` (a data whose kinematics hold the reference object pose); returns how many were added."""
    added = 0
    visual = [g for g in geoms if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0]
    for geom in visual or geoms:
        if scene.ngeom >= scene.maxgeom:
            break
        target = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(target, int(model.geom_type[geom]), model.geom_size[geom], ghost.geom_xpos[geom],
                            ghost.geom_xmat[geom], np.array([*GHOST_RGB, GHOST_ALPHA], dtype=np.float32))
        if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH:
            target.dataid = 2 * int(model.geom_dataid[geom])  # mjvGeom mesh ids: 2·mesh (2·mesh + 1: its hull)
        target.category = mujoco.mjtCatBit.mjCAT_DECOR
        target.segid = -1  # not an object of the model: no segmentation id
        scene.ngeom += 1
        added += 1
    return added


def render_frame(model: mujoco.MjModel, qpos: np.ndarray, width: int = 480, height: int = 360,
                 camera: str | mujoco.MjvCamera = OBJECT_CAMERA, all_groups: bool = False) -> np.ndarray:
    """(height, width, 3) uint8 image of ``model`` at joint positions ``qpos``."""
    model = renderable(model, width, height)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    option = all_groups_option() if all_groups else mujoco.MjvOption()
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, camera=camera, scene_option=option)
        return renderer.render().copy()
