"""How far the retargeted hand sits inside the object: contacts between the hand's and the object's
collision geoms with hand and object placed at each reference frame (no physics).

A reference a simulator can execute has its fingers *on* the object (a few millimetres of squeeze at
most, hand geoms are soft), not through it.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from exoglove.references.motion import ReferenceMotion
from exoglove.sim.objects import OBJECT_JOINTS, object_qpos
from exoglove.sim.scene import HAND_QPOS_DIM, hand_geoms, shared_scene, subtree_geoms

#: Penetration a checked reference may have during contact (``reference check``, ``reference import``).
MAX_PENETRATION_M = 0.003


@dataclasses.dataclass(frozen=True)
class Penetration:
    """Hand–object penetration of a reference, over its frames."""

    depth_m: np.ndarray
    """(T,) deepest hand–object penetration per frame (0 without contact)."""
    contacts: np.ndarray
    """(T,) hand–object contacts per frame (signed distance ≤ 0)."""

    @property
    def in_contact(self) -> np.ndarray:
        return self.contacts > 0

    @property
    def max_m(self) -> float:
        return float(self.depth_m.max())

    @property
    def p95_m(self) -> float:
        """95th percentile of the per-frame depth over the frames in contact (0 without any)."""
        touching = self.depth_m[self.in_contact]
        return float(np.percentile(touching, 95)) if touching.size else 0.0

    @property
    def contacts_per_step(self) -> float:
        """Mean number of contacts over the frames in contact (0 without any)."""
        return float(self.contacts[self.in_contact].mean()) if self.in_contact.any() else 0.0

    def summary(self) -> dict:
        return {"max": self.max_m, "p95": self.p95_m}


def measure_penetration(reference: ReferenceMotion, model: mujoco.MjModel | None = None) -> Penetration:
    """Place hand and object at every frame of ``reference`` and measure their contacts."""
    model = model if model is not None else shared_scene(reference.object_name)
    data = mujoco.MjData(model)
    hand = set(hand_geoms(model).tolist())
    target = set(subtree_geoms(model, reference.object_name, colliding=True).tolist())
    object_start = int(model.jnt_qposadr[model.joint(OBJECT_JOINTS[0]).id])
    depths, counts = np.zeros(reference.frames), np.zeros(reference.frames, dtype=int)
    poses = object_qpos(reference.object_pos_m, reference.object_quat_wxyz)
    for frame in range(reference.frames):
        data.qpos[:HAND_QPOS_DIM] = reference.hand_qpos[frame]
        data.qpos[object_start:object_start + 6] = poses[frame]
        mujoco.mj_forward(model, data)
        for contact in data.contact[:data.ncon]:
            pair = {int(contact.geom1), int(contact.geom2)}
            if contact.dist <= 0 and pair & hand and pair & target:
                counts[frame] += 1
                depths[frame] = max(depths[frame], -float(contact.dist))
    return Penetration(depths, counts)
