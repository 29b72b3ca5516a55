"""The tracking task's reward, termination and truncation terms on one :class:`Measurement` of the state, for one
environment or, with arrays over environments, for a batch (``TrackingEnv.step`` and the batched vec env share them)."""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco
import numpy as np

from exoglove.tasks import rewards
from exoglove.tasks.config import TrackingConfig
from exoglove.tasks.rewards import RewardConfig

#: The ``info`` key of each term of :func:`weighted_reward_terms`.
REWARD_INFO_KEYS = {name: f"reward_{name}" for name in ("demo", "object", "wrist_object", "contact", "lift_bonus",
                                                         "termination")}


@dataclasses.dataclass(slots=True)
class Measurement:
    """What the rewards and metrics read from one state (metres, radians); in the batched vec env,
    each field is an array over its environments (one more leading axis)."""

    object_com_m: np.ndarray
    object_quat_wxyz: np.ndarray
    object_inertia_frame: np.ndarray
    """(9,) rotation matrix of the object's principal axes of inertia (what MyoSuite's TrackEnv compares)."""
    target_com_m: np.ndarray
    target_quat_wxyz: np.ndarray
    wrist_com_m: np.ndarray
    keypoint_errors_m: np.ndarray
    object_error_m: float
    wrist_object_m: float
    rotation_error_rad: float
    """Geodesic angle between object and reference orientation."""
    touching_digits: int = 0
    """Digits (of five) with a contact on the object (measured only when a reward term needs it)."""
    object_on_table: bool = False
    """Whether the object touches the table (measured only when a reward term needs it)."""


def weighted_reward_terms(weights: RewardConfig, m: Measurement, rotation_error: Any, lift_z_m: Any,
                          terminated: Any, remaining_steps: Any) -> dict[str, Any]:
    """Each weighted reward term at ``m`` (the reward is their sum), for one environment or, with
    arrays over environments, for a batch; ``rotation_error`` is measured by ``weights.rotation_error``."""
    demo = rewards.demo_reward(m.keypoint_errors_m, weights)
    contact_gate = np.asarray(m.touching_digits) > 0 if weights.object_reward_needs_contact else 1.0
    lift_off_gate = np.logical_not(m.object_on_table) if weights.lift_bonus_needs_lift_off else 1.0
    return {
        "demo": demo,
        "object": rewards.object_reward(m.object_error_m, rotation_error, weights) * contact_gate,
        "wrist_object": rewards.wrist_object_reward(m.wrist_object_m, weights),
        "contact": weights.contact_bonus_weight * m.touching_digits,
        "lift_bonus": rewards.lift_bonus(m.object_com_m[..., 2], m.target_com_m[..., 2], lift_z_m, weights) * lift_off_gate,
        "termination": rewards.termination_penalty(terminated, demo, remaining_steps, weights),
    }


def myodex_failure(m: Measurement, reference_wrist_object_m: Any, far_object_m: float | None,
                   far_wrist_m: float | None) -> Any:
    """MyoDex's failure conditions at ``m`` (one environment, or arrays over a batch); a threshold of
    ``None`` is off. The wrist-to-object condition applies only while the reference's own wrist
    (``reference_wrist_object_m`` from the object) is within its threshold."""
    object_lost = np.asarray(m.object_error_m) >= far_object_m if far_object_m is not None else False
    wrist_away = False
    if far_wrist_m is not None:
        wrist_away = (np.asarray(m.wrist_object_m) >= far_wrist_m) & (np.asarray(reference_wrist_object_m) < far_wrist_m)
    return object_lost | wrist_away


def out_of_time(config: TrackingConfig, step: Any, episode_step: Any, reference_steps: Any) -> Any:
    """Whether an episode at reference ``step`` after ``episode_step`` steps is truncated (one
    environment, or arrays over a batch)."""
    reference_over = np.asarray(step) >= np.asarray(reference_steps) - 1
    if config.episode.episode_steps is None:
        return reference_over
    return (np.asarray(episode_step) >= config.episode.episode_steps) | (reference_over & (not config.episode.hold_last_frame))


def inertia_quat_wxyz(frame: np.ndarray) -> np.ndarray:
    """The quaternion of a (9,) rotation matrix (the object's principal axes, MyoSuite's convention)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, frame)
    return quat
