"""What another machine, another object or another day does to a task: the object's mass and every contact's
friction changed, keypoints and IK postures jittered (a CPU's rounding, magnified). The grasp search accepts
a grasp only where it survives them; ``exoglove evaluate --robustness`` scores a policy under them."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np

from exoglove.references.motion import ReferenceMotion
from exoglove.sim.objects import ObjectPhysics
from exoglove.tasks.config import TrackingConfig, task_scene


def perturbed_model(object_name: str, task: TrackingConfig, mass_scale: float = 1.0, friction_scale: float = 1.0) -> mujoco.MjModel:
    """A private copy of the task's scene with the object's mass (and inertia) and every geom's friction scaled
    (:class:`~exoglove.sim.objects.ObjectPhysics`)."""
    model = copy.copy(task_scene(object_name, task))
    ObjectPhysics(model, object_name).scale(mass_scale, friction_scale)
    return model


def jittered(reference: ReferenceMotion, seed: int, std: float) -> ReferenceMotion:
    """``reference`` with its keypoints (m) and IK postures jittered by ``std`` (a CPU's rounding, magnified)."""
    rng = np.random.default_rng(seed)
    return dataclasses.replace(reference, keypoints_m=reference.keypoints_m + rng.normal(0, std, reference.keypoints_m.shape),
                               hand_qpos=reference.hand_qpos + rng.normal(0, std, reference.hand_qpos.shape))
