"""Ids and offsets of the scene elements the tracking task reads (object, wrist, fingertips, actuators, contact
geoms), looked up once per model: :class:`SceneIndex`."""

from __future__ import annotations

import mujoco
import numpy as np

from exoglove.sim.glove import ALL_GLOVE_ACTUATORS
from exoglove.sim.objects import OBJECT_JOINTS, object_collision_geoms
from exoglove.sim.scene import ARM_JOINTS, DIGIT_BODIES, FINGERTIP_SITES, MIDDLE_PIP_JOINT, WRIST_BODY
from exoglove.sim.table import TABLE_BODY


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """Consecutive indices as a slice (a view, faster than fancy indexing), else unchanged."""
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


class SceneIndex:
    """Ids and offsets of the scene elements the environment reads, looked up once."""

    @staticmethod
    def _glove_ids(model: mujoco.MjModel) -> np.ndarray:
        names = {model.actuator(i).name: i for i in range(model.nu)}
        return np.array([names[n] for n in ALL_GLOVE_ACTUATORS if n in names], dtype=int)

    def __init__(self, model: mujoco.MjModel, object_name: str):
        try:
            self.object_root = model.body(object_name).id
        except KeyError:
            raise ValueError(f"the model has no object body {object_name!r}") from None
        in_object = np.flatnonzero(model.body_rootid == model.body_rootid[self.object_root])
        self.object_com = int(in_object[np.argmax(model.body_mass[in_object])])
        self.object_qpos = np.array([model.jnt_qposadr[model.joint(j).id] for j in OBJECT_JOINTS])
        self.object_dof = np.array([model.jnt_dofadr[model.joint(j).id] for j in OBJECT_JOINTS])
        self.wrist = model.body(WRIST_BODY).id
        self.middle_pip = model.joint(MIDDLE_PIP_JOINT).id
        self.tips = np.array([model.site(s).id for s in FINGERTIP_SITES])
        muscle = model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE
        arm_joints = {model.joint(j).id for j in ARM_JOINTS}
        arm = np.array([model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[i, 0] in arm_joints
                        for i in range(model.nu)], dtype=bool)
        if arm.sum() + muscle.sum() + len(self._glove_ids(model)) != model.nu:
            raise ValueError("the model has actuators that are neither arm mount, muscle nor glove")
        self.muscles, self.position_actuators = _as_slice(np.flatnonzero(muscle)), _as_slice(np.flatnonzero(arm))
        self.position_count = int(arm.sum())
        self.hand_actuators = int(arm.sum() + muscle.sum())
        self.glove = self._glove_ids(model)
        self.is_object_geom = np.zeros(model.ngeom, dtype=bool)
        self.is_object_geom[object_collision_geoms(model, object_name)] = True
        self.is_table_geom = model.geom_bodyid == model.body(TABLE_BODY).id
        self.digit_of_geom = np.full(model.ngeom, -1)
        for digit, bodies in enumerate(DIGIT_BODIES.values()):
            for body in bodies:
                self.digit_of_geom[model.geom_bodyid == model.body(body).id] = digit
        self.object_rotation_qpos, self.object_translation_dof = _as_slice(self.object_qpos[3:]), _as_slice(self.object_dof[:3])
        self.position_low, self.position_high = model.actuator_ctrlrange[self.position_actuators].T
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        root_rotation = data.xmat[self.object_root].reshape(3, 3)
        self.com_offset_m = root_rotation.T @ (data.xipos[self.object_com] - data.xpos[self.object_root])
        self.resting_com_z_m = float(data.xipos[self.object_com][2])

    def contacts(self, data: mujoco.MjData) -> tuple[int, bool]:
        """(digits touching the object, whether the object touches the table) in the contacts of ``data``."""
        digits, on_table = set(), False
        for contact in data.contact[:data.ncon]:
            first, second = int(contact.geom1), int(contact.geom2)
            if self.is_object_geom[second]:
                first, second = second, first
            if not self.is_object_geom[first] or contact.dist > 0:
                continue
            digit = self.digit_of_geom[second]
            if digit >= 0:
                digits.add(digit)
            on_table |= bool(self.is_table_geom[second])
        return len(digits), on_table
