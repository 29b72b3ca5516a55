"""The thumb's holding torque: how much of what a grasp asks of the thumb its muscles cannot make.

Computed muscle control (the residual task's feed-forward) drops most development grasps at the thumb: with an
ideal torque on the thumb's four joints alone it lifts 12 of 22, with the muscles 3 (BENCHMARKS.md, session 19).
The MyoHand's thumb has five muscles (EPL, EPB, FPL, APL, OP) and no adductor or short flexor, so the joint
torques it can make at a posture are a cone in the four-joint torque space, and a grasp whose thumb contact
needs a torque outside it (e.g. CMC flexion with MP extension) is one the muscles cannot hold, however the
controller is tuned. This measures it at a posture: the joint torque ``Jᵀ n F`` that pushes each thumb contact
:data:`HOLDING_FORCE_N` along its normal into the object, and the share of it on the thumb's joints that no
activation in [0, 1] of the 39 muscles (their moment arms and force–length at that posture, passive forces
included) supplies. It is ~0 on the grasps CMC carries best (chef 20200903_103554: 0.02) and 0.4–0.86 on most it
drops; the grasp solve can pull it down (:attr:`~exoglove.references.grasp_config.GraspConfig.thumb_torque_weight`).
"""

from __future__ import annotations

import daqp
import mujoco
import numpy as np

from exoglove.references.motion import ReferenceMotion
from exoglove.sim.moments import actuator_moments, muscle_linear_forces
from exoglove.sim.objects import object_collision_geoms
from exoglove.sim.scene import DIGIT_BODIES, HAND_JOINT_GROUPS, hand_geoms, shared_scene

#: The normal force (newtons) each thumb contact pushes with. The share unmet is nearly the same from 2 to 10 N
#: (the passive forces are small beside it): what binds is the torque's direction, not its size.
HOLDING_FORCE_N = 5.0


class ThumbTorque:
    """The unmet share of the thumb's holding torque at ``data``'s posture (placed by ``mj_kinematics``).

    Args:
        model, data: The scene (the data is the grasp solve's own; only its derived quantities are changed).
        thumb_groups: Geom ids of each thumb phalanx that has a contact target.
        object_geoms: The object's collision geoms.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, thumb_groups: list[list[int]],
                 object_geoms: list[int] | np.ndarray):
        self.model, self.data, self.groups, self.object_geoms = model, data, thumb_groups, [int(g) for g in object_geoms]
        self.dofs = np.array([model.jnt_dofadr[model.joint(name).id] for name in HAND_JOINT_GROUPS["thumb"]])
        self.muscles = np.flatnonzero(model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE)
        self._jacobian, self._fromto = np.zeros((3, model.nv)), np.zeros(6)
        self._moment = np.zeros((model.nu, model.nv))
        self._no_constraints = np.zeros((0, len(self.muscles)))

    def _contact(self, group: list[int]) -> tuple[np.ndarray, np.ndarray, int] | None:
        """The point of ``group`` nearest the object, the unit normal there into the object, and its body."""
        best, found = np.inf, None
        for geom in group:
            for other in self.object_geoms:
                distance = mujoco.mj_geomDistance(self.model, self.data, int(geom), other, 0.05, self._fromto)
                if distance < best:
                    best, found = distance, (self._fromto.copy(), int(self.model.geom_bodyid[geom]))
        if found is None:
            return None
        fromto, body = found
        direction = (fromto[3:] - fromto[:3]) * (1.0 if best >= 0 else -1.0)  # penetrating: the points swap sides
        length = np.linalg.norm(direction)
        return (fromto[:3], direction / length, body) if length > 1e-9 else None

    def holding_torque_nm(self) -> np.ndarray:
        """The torque on the thumb's four joints that pushes every thumb contact :data:`HOLDING_FORCE_N` into the object."""
        mujoco.mj_comPos(self.model, self.data)  # the Jacobians' joint axes
        torque = np.zeros(len(self.dofs))
        for group in self.groups:
            contact = self._contact(group)
            if contact is None:
                continue
            point, normal, body = contact
            mujoco.mj_jac(self.model, self.data, self._jacobian, None, point, body)
            torque += self._jacobian[:, self.dofs].T @ normal * HOLDING_FORCE_N
        return torque

    def unmet_share(self) -> float:
        """‖holding torque − the nearest one the muscles make‖ / ‖holding torque‖ (0: the muscles make it; 1: none
        of it; 0 where no thumb contact needs a torque)."""
        torque = self.holding_torque_nm()
        size = np.linalg.norm(torque)
        if size < 1e-9:
            return 0.0
        model, data = self.model, self.data
        mujoco.mj_tendon(model, data)
        mujoco.mj_transmission(model, data)
        gain, bias = muscle_linear_forces(model, data, self.muscles, model.actuator_actadr[self.muscles])
        moment = actuator_moments(model, data, self._moment)[self.muscles][:, self.dofs].T  # (4, 39)
        rows, target = moment * gain[None, :], torque - moment @ bias
        hessian = rows.T @ rows + 1e-9 * np.eye(len(self.muscles))
        activation, _, status, _ = daqp.solve(hessian, -rows.T @ target, self._no_constraints,
                                              np.ones(len(self.muscles)), np.zeros(len(self.muscles)))
        if status < 1:
            return 1.0
        return float(np.linalg.norm(target - rows @ activation) / size)


#: A thumb phalanx this close to the object (metres) at the grasp frame counts as one of its contacts.
THUMB_CONTACT_M = 0.005


def unmet_share_at_grasp(reference: ReferenceMotion) -> float:
    """:meth:`ThumbTorque.unmet_share` of an executable ``reference`` at its grasp frame, with every thumb phalanx
    within :data:`THUMB_CONTACT_M` of the object as a contact (the scene its grasp was solved in)."""
    record = reference.provenance["executable_grasp"]
    model = shared_scene(reference.object_name, mount_reach=record["mount_reach"])
    data = mujoco.MjData(model)
    data.qpos[:] = reference.scene_qpos(record["grasp_frame"])
    mujoco.mj_kinematics(model, data)
    objects = object_collision_geoms(model, reference.object_name)
    thumb = {model.body(name).id for name in DIGIT_BODIES["thumb"]}
    groups = [[g for g in hand_geoms(model) if model.geom_bodyid[g] == body] for body in sorted(thumb)]
    near = [group for group in groups if min(mujoco.mj_geomDistance(model, data, int(g), int(o), 0.05, None)
                                             for g in group for o in objects) <= THUMB_CONTACT_M]
    return ThumbTorque(model, data, near, objects).unmet_share()
