"""What another machine, another object or another day does to a task: the object's mass and every contact's
friction changed, keypoints and IK postures jittered (a CPU's rounding, magnified). The grasp search accepts
a grasp only where it survives them; ``exoglove evaluate --robustness`` scores a policy under them."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np

from exoglove.envs.tracking import TrackingConfig, task_scene
from exoglove.references.motion import ReferenceMotion


def perturbed_model(object_name: str, task: TrackingConfig, mass_scale: float = 1.0, friction_scale: float = 1.0) -> mujoco.MjModel:
    """A private copy of the task's scene with the object's mass (and inertia) and every geom's friction scaled
    (a contact takes the larger friction of its two geoms: scaling them all scales every contact's)."""
    model = copy.copy(task_scene(object_name, task))
    root = model.body(object_name).id
    for body in range(root, model.nbody):
        if _descends(model, body, root):
            model.body_mass[body] *= mass_scale
            model.body_inertia[body] *= mass_scale
    model.geom_friction[:, 0] *= friction_scale
    return model


def _descends(model: mujoco.MjModel, body: int, root: int) -> bool:
    """Whether ``body`` is ``root`` or below it."""
    while body > root:
        body = int(model.body_parentid[body])
    return body == root


def jittered(reference: ReferenceMotion, seed: int, std: float) -> ReferenceMotion:
    """``reference`` with its keypoints (m) and IK postures jittered by ``std`` (a CPU's rounding, magnified)."""
    rng = np.random.default_rng(seed)
    return dataclasses.replace(reference, keypoints_m=reference.keypoints_m + rng.normal(0, std, reference.keypoints_m.shape),
                               hand_qpos=reference.hand_qpos + rng.normal(0, std, reference.hand_qpos.shape))
