"""The myodm tabletop scene built with ``mujoco.MjSpec``: MyoHand, arm mount, table, one object.

Nothing is written to disk: the tabletop model is read from the installed myosuite package and
extended in memory.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from exoglove.sim.assets import tabletop_xml
from exoglove.sim.glove import GloveConfig, add_glove
from exoglove.sim.impairment import Impairment, apply_impairment
from exoglove.sim.objects import add_object

#: The arm mount's joints (position actuators kp 175 / 150), first in qpos.
ARM_JOINTS = ("ARTx", "ARTy", "ARTz", "ARRx", "ARRy", "ARRz")
#: Arm mount + hand degrees of freedom: 6 + 23.
HAND_QPOS_DIM = 29
#: The MyoHand body whose origin is the wrist keypoint.
WRIST_BODY = "lunate"
#: Fingertip sites, thumb to little finger.
FINGERTIP_SITES = ("THtip", "IFtip", "MFtip", "RFtip", "LFtip")
#: The middle finger's proximal interphalangeal joint (the paper's Fig. 6 measures it to the wrist).
MIDDLE_PIP_JOINT = "pm3_flexion"
#: Camera close to the object spawn point, added for renders (myodm's cameras are far away).
OBJECT_CAMERA = "object_cam"


def compensate_arm_gravity(spec: mujoco.MjSpec) -> int:
    """Give every body carried by the arm mount full gravity compensation; returns how many.

    The myodm mount carries MyoSuite's 77 kg ``full_body`` skeleton mesh as well as the arm and hand,
    and its position actuators (kp 175 N/m) cannot hold that against gravity: in MyoSuite's own
    TrackEnv the mount falls to ARTz's lower limit and the hand cannot be lifted by it. Here the mount
    is a gravity-compensated positioner, as a human arm holds the hand up; the object is not
    compensated, so the hand still has to grip against the object's weight.
    """
    stack = [spec.joint(ARM_JOINTS[0]).parent]
    count = 0
    while stack:
        body = stack.pop()
        body.gravcomp = 1.0
        count += 1
        stack.extend(body.bodies)
    return count


def build_scene_spec(object_name: str | None, impairment: Impairment | None = None,
                     glove: GloveConfig | None = None) -> mujoco.MjSpec:
    """Return the editable scene: myodm's tabletop with ``object_name`` (or no object if ``None``),
    the arm mount gravity-compensated (:func:`compensate_arm_gravity`), the muscles weakened by
    ``impairment`` and the exoglove added if ``glove`` is given."""
    spec = mujoco.MjSpec.from_file(str(tabletop_xml()))
    spec.modelname = f"exoglove {object_name or 'hand only'}"
    compensate_arm_gravity(spec)
    if impairment is not None:
        apply_impairment(spec, impairment)
    if glove is not None:
        add_glove(spec, glove)
    if object_name is not None:
        add_object(spec, object_name)
    spec.worldbody.add_camera(
        name=OBJECT_CAMERA, pos=[0.32, -0.32, 0.22], xyaxes=[0.632, 0.775, 0.0, -0.31, 0.253, 0.916]
    )
    return spec


def build_scene(object_name: str | None, impairment: Impairment | None = None,
                glove: GloveConfig | None = None) -> mujoco.MjModel:
    """Compile the scene for ``object_name``: 35 qpos (29 without object), 45 actuators (+3 with the
    glove), 39 muscles."""
    return build_scene_spec(object_name, impairment, glove).compile()


@functools.cache
def shared_scene(object_name: str | None, impairment: Impairment | None = None,
                 glove: GloveConfig | None = None) -> mujoco.MjModel:
    """A compiled scene shared by read-only users (geometry queries, kinematics, environments):
    never modify it."""
    return build_scene(object_name, impairment, glove)


def pip_wrist_distance_m(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Distance from the middle finger's PIP joint to the wrist (the paper's Fig. 6), from kinematics."""
    pip = data.xanchor[model.joint(MIDDLE_PIP_JOINT).id]
    return float(np.linalg.norm(pip - data.xpos[model.body(WRIST_BODY).id]))
