"""Synthetic references for objects without a recording: approach, grasp, lift 0.2 m, hold.

The keypoints follow a script built from a hand-shape template (wrist and fingertips relative to the
object centre) measured once on the DexYCB subject-01 tomato soup can grasp and scaled to the object's
size; the MyoHand then follows them through the same retargeting as recorded motions.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np

from exoglove.errors import UserError
from exoglove.references.align import align_to_scene
from exoglove.references.keypoints import TRACKED_KEYPOINTS
from exoglove.references.motion import Demonstration, ReferenceMotion
from exoglove.references.retarget import RetargetConfig, retarget
from exoglove.sim.objects import check_object_name, object_centre_offset_m, object_collision_geoms
from exoglove.sim.scene import shared_scene

Grasp = Literal["power", "precision"]
GRASPS = ("power", "precision")
FPS = 30.0
LIFT_M = 0.2
#: Phase durations (seconds): approach, close the hand, lift, hold.
PHASES_S = (1.0, 0.5, 1.0, 0.5)

# Wrist, thumb, index, middle, ring, little tip relative to the object centre (metres), subject-01
# tomato soup can (radius 3.3 cm, half-height 5 cm), hand coming from -y.
_TEMPLATE_RADIUS_M, _TEMPLATE_HALF_HEIGHT_M, _PAD_M = 0.033, 0.05, 0.005
#: Keypoints of the script never go lower than this above the table top (metres).
_FINGERTIP_ABOVE_TABLE_M = 0.008
_START = np.array([[0.195, -0.468, 0.056], [0.185, -0.339, 0.03], [0.22, -0.301, 0.012],
                   [0.228, -0.32, -0.013], [0.229, -0.334, -0.022], [0.218, -0.354, -0.041]])
_OPEN = np.array([[0.027, -0.156, 0.038], [-0.028, -0.044, -0.001], [0.053, 0.025, -0.005],
                  [0.054, 0.016, -0.029], [0.053, -0.001, -0.047], [0.043, -0.022, -0.063]])
_POWER = np.array([[0.013, -0.135, 0.029], [-0.035, -0.021, -0.003], [0.023, 0.035, -0.005],
                   [0.026, 0.03, -0.026], [0.03, 0.02, -0.038], [0.021, 0.003, -0.054]])


def _object_size_m(object_name: str) -> tuple[float, float]:
    """Horizontal radius and half height of the object's collision box, upright at spawn."""
    model = shared_scene(object_name)
    half = model.geom_aabb[object_collision_geoms(model, object_name), 3:]
    return float(np.max(half[:, :2])), float(np.max(half[:, 2]))


def _scaled(template: np.ndarray, radius_m: float, half_height_m: float) -> np.ndarray:
    """Template keypoints moved out radially by the size difference and squeezed vertically."""
    out = template.copy()
    xy = out[:, :2]
    distance = np.linalg.norm(xy, axis=1, keepdims=True)
    out[:, :2] = xy / distance * (distance + radius_m - _TEMPLATE_RADIUS_M)
    out[:, 2] *= min(1.0, half_height_m / _TEMPLATE_HALF_HEIGHT_M)
    return out


def _precision(radius_m: float, half_height_m: float) -> np.ndarray:
    """Thumb and index pinch the upper part of the object; the other fingers curl toward the palm."""
    power = _scaled(_POWER, radius_m, half_height_m)
    reach, up = radius_m + _PAD_M, 0.6 * half_height_m
    wrist = power[0] + [0.0, 0.0, up]
    pinch = np.array([[-0.7 * reach, -0.7 * reach, up], [0.7 * reach, 0.7 * reach, up],
                      [0.75 * reach, 0.6 * reach, 0.25 * half_height_m]])
    curled = wrist + 0.6 * (power[4:] + [0.0, 0.0, up] - wrist)
    return np.vstack([wrist, pinch, curled])


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def synthesize_demonstration(object_name: str, grasp: Grasp = "power") -> Demonstration:
    """The scripted grasp of ``object_name`` as keypoints and object poses in the scene frame."""
    check_object_name(object_name)
    if grasp not in GRASPS:
        raise UserError(f"unknown grasp {grasp!r}; valid grasps are: {', '.join(GRASPS)}")
    radius, half_height = _object_size_m(object_name)
    held = _scaled(_POWER, radius, half_height) if grasp == "power" else _precision(radius, half_height)
    keyframes = [_scaled(_START, radius, half_height), _scaled(_OPEN, radius, half_height), held]
    ends = np.cumsum(PHASES_S)
    time_s = np.arange(int(round(ends[-1] * FPS)) + 1) / FPS
    approach = _smoothstep(time_s / ends[0])[:, None, None]
    close = _smoothstep((time_s - ends[0]) / PHASES_S[1])[:, None, None]
    lift = LIFT_M * _smoothstep((time_s - ends[1]) / PHASES_S[2])
    relative = keyframes[0] + approach * (keyframes[1] - keyframes[0]) + close * (keyframes[2] - keyframes[1])

    model = shared_scene(object_name)
    centre = object_centre_offset_m(model, object_name)
    object_pos = np.zeros((len(time_s), 3))
    object_pos[:, 2] = lift
    keypoints = relative + (object_pos + centre)[:, None, :]
    keypoints[..., 2] = np.maximum(keypoints[..., 2], _FINGERTIP_ABOVE_TABLE_M)
    demo = Demonstration(
        name=f"{object_name}-synthetic-{grasp}", object_name=object_name, time_s=time_s,
        keypoint_names=TRACKED_KEYPOINTS, keypoints_m=keypoints,
        object_pos_m=object_pos, object_quat_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (len(time_s), 1)),
        pregrasp_frame=int(round(ends[0] * FPS)),
        provenance={"dataset": "synthetic", "subject": "none", "sequence": f"scripted {grasp} grasp",
                    "licence": "Apache-2.0 (generated by exoglove)", "synthetic": True,
                    "script": {"phases_s": list(PHASES_S), "lift_m": LIFT_M, "grasp": grasp,
                               "template": "DexYCB subject-01 tomato soup can grasp, scaled"}},
    )
    return align_to_scene(demo)


def synthesize(object_name: str, grasp: Grasp = "power",
               config: RetargetConfig = RetargetConfig()) -> ReferenceMotion:
    """A synthetic :class:`ReferenceMotion` for ``object_name``: the scripted grasp, retargeted."""
    return retarget(synthesize_demonstration(object_name, grasp), config)


#: Synthetic grasps shipped made executable (``exoglove.data``): what :func:`synthesize` and the default grasp settings
#: (``exoglove.references.grasp.GraspConfig()``) made on the developers' machine, the demo's reference. The solve turns
#: another CPU's rounding into another grasp (this one: 3.0 mm deep here, 73% of the lift replayed on another machine),
#: so the demo ships the grasp its budget was sized on.
SHIPPED_GRASPS = {("005_tomato_soup_can", "power"): "005_tomato_soup_can-synthetic-power.npz"}


def shipped_grasp(object_name: str, grasp: Grasp = "power") -> Path | None:
    """The shipped executable synthetic grasp of ``object_name`` (:data:`SHIPPED_GRASPS`), or ``None``."""
    name = SHIPPED_GRASPS.get((object_name, grasp))
    return Path(str(resources.files("exoglove.data").joinpath(name))) if name else None
