"""Retargeting: human wrist and fingertip keypoints -> MyoHand joint positions, by IK with mink.

Per frame, position tasks pull the MyoHand wrist body and fingertip sites onto the keypoints (the
thumb tip weighted up, as the paper does for the reward), a weak posture task keeps the unobserved
finger joints near the rest pose, and joint limits are enforced. Each frame starts from the previous
frame's solution.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from exoglove.references.keypoints import TRACKED_KEYPOINTS
from exoglove.references.motion import Demonstration, ReferenceMotion
from exoglove.sim.scene import FINGERTIP_SITES, WRIST_BODY, build_scene, shared_scene


@dataclasses.dataclass(frozen=True)
class RetargetConfig:
    """Weights and solver settings of the retargeting IK."""

    wrist_cost: float = 1.0
    """Position cost of the wrist task."""
    fingertip_cost: float = 1.0
    """Position cost of the index to little fingertip tasks."""
    thumb_cost: float = 2.0
    """Position cost of the thumb tip task (weighted up, as in the paper)."""
    posture_cost: float = 1e-3
    """Cost pulling every joint toward the model's rest pose (fixes the unobserved posture)."""
    step_s: float = 0.2
    """Integration step of the IK velocity (a damped Gauss-Newton step length)."""
    damping: float = 1e-4
    """Levenberg-Marquardt damping of the QP."""
    first_frame_iterations: int = 400
    """IK iterations for the first frame (starting from the rest pose)."""
    iterations: int = 60
    """Maximum IK iterations per later frame (warm-started)."""
    tolerance_m: float = 1e-5
    """Stop iterating a frame once the largest keypoint moves less than this per iteration."""
    solver: str = "daqp"
    """QP solver used by mink."""


def _frames() -> list[tuple[str, str]]:
    return [(WRIST_BODY, "body")] + [(site, "site") for site in FINGERTIP_SITES]


def tracked_points_m(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(6, 3) world positions of the MyoHand wrist and fingertips in ``data`` (after kinematics)."""
    return np.array([data.xpos[model.body(name).id] if kind == "body" else data.site_xpos[model.site(name).id]
                     for name, kind in _frames()])


def forward_keypoints_m(hand_qpos: np.ndarray) -> np.ndarray:
    """(T, 6, 3) wrist and fingertip positions of the MyoHand at each row of ``hand_qpos`` (T, 29)."""
    model = shared_scene(None)
    data = mujoco.MjData(model)
    out = np.empty((len(hand_qpos), len(TRACKED_KEYPOINTS), 3))
    for t, qpos in enumerate(hand_qpos):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        out[t] = tracked_points_m(model, data)
    return out


class Retargeter:
    """Solves the IK for one demonstration after another on a hand-only MyoHand model."""

    def __init__(self, config: RetargetConfig = RetargetConfig()):
        import mink  # deferred: through qpsolvers it imports every QP solver it finds, JAX among them (2.3 s)

        self.config = config
        self.model = build_scene(None)
        self.configuration = mink.Configuration(self.model)
        costs = [config.wrist_cost, config.thumb_cost] + [config.fingertip_cost] * 4
        self.tasks = [mink.FrameTask(name, kind, position_cost=cost, orientation_cost=0.0)
                      for (name, kind), cost in zip(_frames(), costs)]
        posture = mink.PostureTask(self.model, cost=config.posture_cost)
        posture.set_target(self.model.qpos0.copy())
        self.all_tasks = [*self.tasks, posture]
        self.limits = [mink.ConfigurationLimit(self.model)]

    def solve_frame(self, targets_m: np.ndarray, iterations: int) -> np.ndarray:
        """Move the hand toward the (6, 3) targets from its current pose; return the (6,) errors."""
        import mink  # deferred, as in __init__

        for task, target in zip(self.tasks, targets_m):
            task.set_target(mink.SE3.from_translation(target))
        previous = self._points()
        for _ in range(iterations):
            velocity = mink.solve_ik(self.configuration, self.all_tasks, self.config.step_s,
                                     self.config.solver, damping=self.config.damping, limits=self.limits)
            self.configuration.integrate_inplace(velocity, self.config.step_s)
            points = self._points()
            if np.max(np.linalg.norm(points - previous, axis=1)) < self.config.tolerance_m:
                break
            previous = points
        return np.linalg.norm(self._points() - targets_m, axis=1)

    def _points(self) -> np.ndarray:
        return tracked_points_m(self.model, self.configuration.data)

    def retarget(self, demo: Demonstration) -> ReferenceMotion:
        """Return ``demo`` with MyoHand qpos per frame and the per-keypoint error of the fit."""
        targets = demo.tracked_keypoints_m()
        self.configuration.update(self.model.qpos0.copy())
        qpos = np.empty((demo.frames, self.model.nq))
        error = np.empty((demo.frames, len(TRACKED_KEYPOINTS)))
        for t in range(demo.frames):
            iterations = self.config.first_frame_iterations if t == 0 else self.config.iterations
            error[t] = self.solve_frame(targets[t], iterations)
            qpos[t] = self.configuration.q
        return ReferenceMotion.from_demonstration(demo, qpos, error)


def retarget(demo: Demonstration, config: RetargetConfig = RetargetConfig()) -> ReferenceMotion:
    """Retarget one demonstration with a fresh :class:`Retargeter`."""
    return Retargeter(config).retarget(demo)
