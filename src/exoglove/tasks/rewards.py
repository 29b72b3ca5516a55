"""The paper's reward terms, as pure functions of positions and orientations (metres, radians).

``R_obj = λ1·exp(−α1‖x_p − x̂_p‖ − β·|∠x_o − ∠x̂_o|)`` rewards the object's centre of mass and
orientation for following the reference; ``R_demo = −λ2·α2·Σ_k w_k‖x_k − q_k(t)‖`` penalises the
distance of the wrist and the five fingertips from the human keypoints, the thumb tip weighted up.
MyoDex's TrackEnv adds a wrist-to-object term and a lift bonus; they are here as named terms too.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

#: How the rotation error is measured. ``geodesic``: the smallest angle between the two orientations,
#: in [0, π]. ``myosuite``: MyoSuite 2.12.2's ``2·atan2(‖v‖, w)`` of ``q ⊗ q̂*`` with the current
#: quaternion taken with w ≥ 0 and the reference quaternion as given; it is 2π − θ instead of θ when
#: the two quaternions lie in opposite hemispheres, which MyoDex's own references often do. MyoSuite
#: also takes the current orientation of the object's principal axes of inertia (``ximat``), not of
#: its body frame; the environment passes that frame with this convention.
RotationError = Literal["geodesic", "myosuite"]

_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """Constants of the reward terms (MyoDex's TrackEnv values where it has them)."""

    object_weight: float = 1.0
    """λ1, weight of R_obj."""
    object_position_scale: float = 50.0
    """α1 (1/m): MyoDex's ``obj_err_scale``."""
    object_rotation_scale: float = 50.0 * 0.1 / np.pi
    """β (1/rad): MyoDex weighs the rotation error by 0.1/π inside the same exp(−50·…)."""
    rotation_error: RotationError = "geodesic"
    """How the orientation error is measured; ``myosuite`` reproduces MyoSuite's quaternion convention."""
    demo_weight: float = 1.0
    """λ2, weight of R_demo."""
    demo_scale: float = 5.0
    """α2 (1/m): penalty per metre of keypoint error."""
    demo_targets: Literal["human", "reference_hand"] = "human"
    """R_demo's keypoint targets: the human's (the paper), or those of the reference's own hand pose
    (forward kinematics of its ``hand_qpos``: wrist and fingertip sites), which differ from the human's
    where the reference was made executable (fingers on the object, not inside it)."""
    thumb_tip_weight: float = 2.0
    """w of the thumb tip in R_demo (wrist and other fingertips weigh 1)."""
    wrist_object_weight: float = 0.0
    """Weight of MyoDex's wrist-to-object term exp(−scale·‖wrist − object‖) (MyoDex: 1)."""
    wrist_object_scale: float = 40.0
    """MyoDex's ``base_err_scale`` (1/m)."""
    object_reward_needs_contact: bool = False
    """Count R_obj only while a digit touches the object (ViViDex): an object resting where its
    reference starts earns nothing, so "never grasp" stops being a stable optimum."""
    contact_bonus_weight: float = 0.0
    """Reward per digit (thumb, index, middle, ring, little) touching the object (ViViDex: 0.5)."""
    lift_bonus_needs_lift_off: bool = False
    """Pay the lift bonus only while the object does not touch the table (ViViDex)."""
    lift_bonus_weight: float = 1.0
    """Reward when the object and its reference are both ``lift_height_m`` above the resting height."""
    lift_height_m: float = 0.02
    """MyoDex's ``lift_bonus_thresh``."""
    glove_effort_weight: float = 0.0
    """Glove stage: reward per newton of the summed cable force (negative, e.g. −0.01, penalises the
    glove's effort; 0: the paper's glove reward, the tracking reward alone)."""
    termination_weight: float = -2.0
    """Added once on the step an episode terminates (MyoDex's ``penalty`` weight)."""
    charge_remaining_on_termination: bool = True
    """On termination also charge the steps the episode loses at the current R_demo. R_demo is
    negative, so without this an agent earns more by ending the episode early (it learns to pull the
    hand away until MyoDex's wrist-to-object termination fires)."""


def rotation_error_rad(quat_wxyz: np.ndarray, target_quat_wxyz: np.ndarray,
                       convention: RotationError = "geodesic") -> float | np.ndarray:
    """Angle between the object's orientation and its reference (radians), see :data:`RotationError`.

    Both are unit quaternions, (4,) or (n, 4) (one angle per row). Like every term here, it takes
    one environment's values or arrays of many (the batched vec env's).
    """
    current, target = np.asarray(quat_wxyz, dtype=np.float64), np.asarray(target_quat_wxyz, dtype=np.float64)
    if convention == "geodesic":
        return 2.0 * np.arccos(np.minimum(1.0, np.abs(np.sum(current * target, axis=-1))))
    a = np.where(current[..., :1] >= 0, current, -current)
    b = target * _CONJUGATE
    # mju_mulQuat(a, b): the vector part and the scalar part of the difference rotation
    vector = np.stack([a[..., 0] * b[..., 1] + a[..., 1] * b[..., 0] + a[..., 2] * b[..., 3] - a[..., 3] * b[..., 2],
                       a[..., 0] * b[..., 2] - a[..., 1] * b[..., 3] + a[..., 2] * b[..., 0] + a[..., 3] * b[..., 1],
                       a[..., 0] * b[..., 3] + a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1] + a[..., 3] * b[..., 0]], -1)
    scalar = a[..., 0] * b[..., 0] - a[..., 1] * b[..., 1] - a[..., 2] * b[..., 2] - a[..., 3] * b[..., 3]
    return 2.0 * np.arctan2(np.sqrt(np.sum(vector * vector, axis=-1)), scalar)


def object_reward(position_error_m, rotation_error, config: RewardConfig, exp=np.exp):
    """R_obj: λ1·exp(−α1·position error − β·rotation error).

    The terms are plain arithmetic on their arguments: scalars or (n,) arrays (the batched vec env's),
    and with ``exp=jax.numpy.exp`` JAX arrays (the MJX task's) — one definition for every backend."""
    exponent = config.object_position_scale * position_error_m + config.object_rotation_scale * rotation_error
    return config.object_weight * exp(-exponent)


def keypoint_weights(config: RewardConfig) -> np.ndarray:
    """Per-keypoint weights of R_demo, in :data:`exoglove.references.keypoints.TRACKED_KEYPOINTS` order."""
    return np.array([1.0, config.thumb_tip_weight, 1.0, 1.0, 1.0, 1.0])


def demo_reward(keypoint_errors_m, config: RewardConfig):
    """R_demo: −λ2·α2·Σ_k w_k·error_k over the wrist and the five fingertips (the last axis)."""
    weighted = keypoint_errors_m @ keypoint_weights(config)
    return -config.demo_weight * config.demo_scale * weighted


def wrist_object_reward(wrist_object_distance_m, config: RewardConfig, exp=np.exp):
    """MyoDex's pre-grasp term: exp(−scale·‖object − wrist‖), weighted."""
    return config.wrist_object_weight * exp(-config.wrist_object_scale * wrist_object_distance_m)


def termination_penalty(terminated, demo, remaining_steps, config: RewardConfig):
    """MyoDex's termination penalty, plus the lost steps charged at ``demo`` (see ``RewardConfig``);
    0 where not ``terminated``."""
    return np.where(terminated, termination_charge(demo, remaining_steps, config), 0.0)[()]


def termination_charge(demo, remaining_steps, config: RewardConfig):
    """What :func:`termination_penalty` adds on the step an episode terminates."""
    charge = demo * remaining_steps if config.charge_remaining_on_termination else 0.0
    return config.termination_weight + charge


def lift_bonus(object_z_m, target_z_m, lift_z_m, config: RewardConfig):
    """MyoDex's lift bonus: paid when object and reference are both at or above ``lift_z_m``."""
    lifted = (object_z_m >= lift_z_m) & (target_z_m >= lift_z_m)
    return config.lift_bonus_weight * lifted
