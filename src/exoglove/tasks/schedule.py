"""A reference motion resampled at the environment's control steps.

References come at the recording's frame rate (DexYCB: 30 fps); the environment steps every 20 ms.
Positions, keypoints and joint angles are interpolated linearly, orientations by slerp, once, so that
a step only indexes arrays.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from exoglove.errors import UserError
from exoglove.references.motion import ReferenceMotion


@dataclasses.dataclass(frozen=True, eq=False)
class ReferenceSchedule:
    """Per control step targets of one reference; step ``k`` is at ``time_s[0] + k·dt``.

    Attributes:
        dt_s: Control step (s).
        keypoints_m: (N, K, 3) all reference keypoints (the observation's reference block).
        tracked_m: (N, 6, 3) wrist and fingertips (R_demo's targets).
        hand_qpos: (N, 29) retargeted arm-mount and hand joints (reference state initialisation).
        object_pos_m: (N, 3) object body origin.
        object_quat_wxyz: (N, 4) object orientation.
        pregrasp_step: The step of the reference's pregrasp frame.
    """

    dt_s: float
    keypoints_m: np.ndarray
    tracked_m: np.ndarray
    hand_qpos: np.ndarray
    object_pos_m: np.ndarray
    object_quat_wxyz: np.ndarray
    pregrasp_step: int

    @property
    def steps(self) -> int:
        """Number of control steps the reference covers (its last step holds the last frame)."""
        return len(self.hand_qpos)


def _interpolate(times: np.ndarray, source_times: np.ndarray, values: np.ndarray) -> np.ndarray:
    flat = values.reshape(len(source_times), -1)
    columns = [np.interp(times, source_times, flat[:, i]) for i in range(flat.shape[1])]
    return np.stack(columns, axis=-1).reshape((len(times),) + values.shape[1:])


def _same_hemisphere(quat_wxyz: np.ndarray, times: np.ndarray, reference: ReferenceMotion) -> np.ndarray:
    """Give each interpolated quaternion the sign of the source frame before it (slerp may flip it)."""
    before = np.clip(np.searchsorted(reference.time_s, times, side="right") - 1, 0, reference.frames - 1)
    signs = np.sign(np.einsum("ij,ij->i", quat_wxyz, reference.object_quat_wxyz[before]))
    return quat_wxyz * np.where(signs == 0, 1.0, signs)[:, None]


def schedule_reference(reference: ReferenceMotion, dt_s: float) -> ReferenceSchedule:
    """Resample ``reference`` at every ``dt_s`` from its first to its last frame."""
    t0 = reference.time_s[0]
    steps = int(np.floor((reference.time_s[-1] - t0) / dt_s + 1e-9)) + 1
    # The last step may land a rounding error past the last frame (e.g. 2.3000000000000003 s): slerp refuses that.
    times = np.minimum(t0 + dt_s * np.arange(steps), reference.time_s[-1])
    slerp = Slerp(reference.time_s, Rotation.from_quat(reference.object_quat_wxyz[:, [1, 2, 3, 0]]))
    quat_wxyz = _same_hemisphere(slerp(times).as_quat()[:, [3, 0, 1, 2]], times, reference)
    pregrasp_time = reference.time_s[reference.pregrasp_frame] - t0
    return ReferenceSchedule(
        dt_s=dt_s,
        keypoints_m=_interpolate(times, reference.time_s, reference.keypoints_m),
        tracked_m=_interpolate(times, reference.time_s, reference.tracked_keypoints_m()),
        hand_qpos=_interpolate(times, reference.time_s, reference.hand_qpos),
        object_pos_m=_interpolate(times, reference.time_s, reference.object_pos_m),
        object_quat_wxyz=quat_wxyz,
        pregrasp_step=min(int(round(pregrasp_time / dt_s)), steps - 1),
    )


def positional_encoding(steps: int, dim: int) -> np.ndarray:
    """(steps, dim) sinusoidal encoding of the step index (Vaswani et al.): sin/cos pairs."""
    if dim % 2:
        raise UserError(f"time_encoding_dim must be even, got {dim}")
    frequencies = 1.0 / 10000.0 ** (np.arange(dim // 2) * 2.0 / dim)
    angles = np.arange(steps)[:, None] * frequencies[None, :]
    encoding = np.empty((steps, dim))
    encoding[:, 0::2], encoding[:, 1::2] = np.sin(angles), np.cos(angles)
    return encoding


def target_coms(schedule: ReferenceSchedule, object_target: str, com_offset_m: np.ndarray) -> np.ndarray:
    """(steps, 3) what the object's centre of mass is compared with per step (``TrackingConfig.score.object_target``): the
    centre of mass the reference body pose implies (``com_offset_m`` from the body origin, in its frame), or the
    reference position itself (``reference_position``)."""
    if object_target == "reference_position":
        return schedule.object_pos_m
    rotations = Rotation.from_quat(schedule.object_quat_wxyz[:, [1, 2, 3, 0]])
    return schedule.object_pos_m + rotations.apply(com_offset_m)


def reference_contact_steps(reference: ReferenceMotion, dt_s: float) -> np.ndarray:
    """Per control step of ``dt_s``, whether the reference hand touches the object (the nearest
    reference frame's contacts, hand and object at their reference poses)."""
    from exoglove.references.penetration import measure_penetration

    touching = measure_penetration(reference).in_contact
    times = reference.time_s[0] + dt_s * np.arange(schedule_reference(reference, dt_s).steps)
    nearest = np.abs(reference.time_s[None, :] - times[:, None]).argmin(axis=1)
    return touching[nearest]
