"""The reach: the hand's way to the object before it closes, synthesised from where it closes.

A DexYCB approach retargeted onto the MyoHand is not a motion the MyoHand's muscles follow: the IK's finger
joints jump by up to 0.5 rad between two frames (finger speeds of 14–32 rad/s), the forearm turns by up to
1.75 rad, and computed muscle control (the residual task's action 0) trails it by 0.2–0.9 rad, so the hand
arrives with its fingers off their pre-grasp shape, touches the object early and pushes it away (tomato can
20200709_142926: 30 mm by the pre-grasp frame; CMC alone then lifts 0% of the lift phase from the first frame
but 100% when started at the pre-grasp posture). The reach keeps what the study is about — where and how
the hand closes — and replaces the way there with the motion of a reach-to-grasp (Jeannerod): the hand in its
pre-grasp posture with the fingers opened wider than the object (:attr:`GraspConfig.reach_aperture_rad` on
each closing joint), arriving along a straight, minimum-jerk path from :attr:`GraspConfig.reach_distance_m`
away on the side the hand came from (never from below), then closing to the pre-grasp aperture over the
last :attr:`GraspConfig.reach_closing_frames` frames.
"""

from __future__ import annotations

import numpy as np

from exoglove.sim.scene import ARM_JOINTS

#: The arm mount's slides, in ``hand_qpos`` order: they translate the hand along the world's x, y and z axes.
MOUNT_SLIDES = slice(0, 3)
assert ARM_JOINTS[MOUNT_SLIDES] == ("ARTx", "ARTy", "ARTz")


def minimum_jerk(share: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile 10s³ − 15s⁴ + 6s⁵ of ``share`` (clipped to [0, 1]): 0 → 1 with zero speed
    and acceleration at both ends."""
    s = np.clip(share, 0.0, 1.0)
    return s ** 3 * (10.0 - 15.0 * s + 6.0 * s ** 2)


def reach_direction(wrist_m: np.ndarray, object_m: np.ndarray) -> np.ndarray:
    """Unit vector from the object to the wrist with its downward part removed (the hand arrives from the
    side it is on, or from above; straight above where the wrist is over the object's origin)."""
    away = np.asarray(wrist_m, float) - np.asarray(object_m, float)
    away[2] = max(away[2], 0.0)
    norm = np.linalg.norm(away)
    return away / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])


def synthesized_reach(pregrasp: np.ndarray, frames: int, away: np.ndarray, opening: np.ndarray,
                      distance_m: float, closing_frames: int) -> np.ndarray:
    """(``frames``, 29) hand qpos ending exactly at ``pregrasp`` (29,): the mount's slides start ``distance_m``
    along the unit vector ``away`` and arrive on a minimum-jerk path by the start of the closing; every joint
    is offset by ``opening`` (29,: the opened aperture) until the last ``closing_frames`` frames, where the
    offset closes to zero on a minimum-jerk ramp. With a single frame, ``pregrasp`` itself."""
    frame = np.arange(frames, dtype=float)
    last = frames - 1
    closing = min(closing_frames, last)
    arrival = max(last - closing, 1)
    travel = 1.0 - minimum_jerk(frame / arrival)  # 1 at the first frame, 0 from the arrival on
    opened = 1.0 - minimum_jerk((frame - (last - closing)) / max(closing, 1))  # 1 until the closing, 0 at the end
    if last == 0:
        travel, opened = np.zeros(1), np.zeros(1)
    out = np.repeat(np.asarray(pregrasp, float)[None, :], frames, axis=0) + opened[:, None] * opening[None, :]
    out[:, MOUNT_SLIDES] += travel[:, None] * distance_m * np.asarray(away, float)[None, :]
    return out
