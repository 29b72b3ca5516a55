"""Bring a demonstration recorded in a table frame into the scene.

The object's first pose is moved onto the scene's spawn point and lowered (or raised) until it rests
on the table top; the same translation moves the hand keypoints and every later object pose, so the
hand–object relation of the recording is kept exactly. Orientation is left as recorded.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from exoglove.references.motion import Demonstration
from exoglove.sim.objects import SPAWN_XY_M, object_centre_offset_m
from exoglove.sim.scene import shared_scene
from exoglove.sim.table import object_clearance_m


def body_origin_from_centre(object_name: str, centre_m: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(T, 3) object body origins for poses given at the object's bounding-box centre (DexYCB)."""
    offset = object_centre_offset_m(shared_scene(object_name), object_name)
    rotation = Rotation.from_quat(np.asarray(quat_wxyz)[:, [1, 2, 3, 0]])
    return np.asarray(centre_m) - rotation.apply(offset)


_GAP_M = 1e-6


def scene_translation_m(object_name: str, pos_m: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """Translation that puts the object pose (``pos_m``, ``quat_wxyz``) at the spawn point, resting."""
    model = shared_scene(object_name)
    shift = np.array([SPAWN_XY_M[0] - pos_m[0], SPAWN_XY_M[1] - pos_m[1], 0.0])
    # Separation distances are exact, penetration depths of curved shapes are not: lift the object
    # clear of the table, then lower it by the measured gap, leaving 1 micrometre.
    for _ in range(10):
        clearance = object_clearance_m(model, object_name, pos_m + shift, quat_wxyz)
        if 0 <= clearance - _GAP_M < 1e-7:
            break
        shift[2] += -clearance + 0.01 if clearance < 0 else -(clearance - _GAP_M)
    return shift


def align_to_scene(demo: Demonstration) -> Demonstration:
    """Translate ``demo`` (object poses at the body origin) so its first object pose rests at spawn."""
    shift = scene_translation_m(demo.object_name, demo.object_pos_m[0], demo.object_quat_wxyz[0])
    provenance = {**demo.provenance, "scene_translation_m": [round(float(v), 6) for v in shift]}
    return dataclasses.replace(demo, keypoints_m=demo.keypoints_m + shift,
                               object_pos_m=demo.object_pos_m + shift, provenance=provenance)

#: An object counts as moved (grasp begun) once it is this far from its first position.
MOTION_ONSET_M = 0.005


def motion_onset_frame(object_pos_m: np.ndarray, threshold_m: float = MOTION_ONSET_M) -> int | None:
    """The first frame whose object is more than ``threshold_m`` from its first position (``None``: never)."""
    moved = np.linalg.norm(object_pos_m - object_pos_m[0], axis=1) > threshold_m
    return int(np.argmax(moved)) if moved.any() else None


def pregrasp_from_object_motion(object_pos_m: np.ndarray) -> int:
    """Estimated pregrasp frame: the last frame before the object moves :data:`MOTION_ONSET_M`."""
    onset = motion_onset_frame(object_pos_m)
    return len(object_pos_m) - 1 if onset is None else max(onset - 1, 0)
