"""Can the muscles hold a grasp? The hand-joint torque the 39 muscles leave unmet when the object is held
squeezed in a reference's grasp posture — and whether that is why computed muscle control drops it.

A grasp posture is held when the muscles' joint torques balance what the object's contact forces do to the
hand: ``Rᵀ (G ∘ a + b) + Σ Jᵢ(pᵢ)ᵀ nᵢ fᵢ = 0`` on the 23 hand joints, with ``a`` the activations in [0, 1], ``G``
and ``b`` the muscles' force per activation and passive force at the posture (MuJoCo's muscle model,
:func:`exoglove.sim.moments.muscle_linear_forces`), ``R`` their moment arms, ``nᵢ`` the object's outward normal
at contact ``i`` (the nearest point of each contact phalanx the executable-grasp stage chose) and ``fᵢ`` its
normal force, at least 0.2 N each and adding up to twice the object's weight (friction 1, margin two), the
forces on the object balancing each other (a squeeze). Activations and forces are one constrained least
squares (daqp); what stays unmet is printed per joint.

    .venv/bin/python benchmarks/probes/grasp_holding.py REFERENCE.npz ...

Found (session 13, BENCHMARKS.md "Why computed muscle control drops the recorded grasps"): on the committed
tomato 142853 and the executable chef 141754 and sugar 142517 grasps the unmet torque (0.12–0.14 N·m) sits at the thumb
(CMC flexion, MP, IP): the MyoHand's five thumb muscles (EPL, EPB, FPL, APL, OP; no adductor, no short flexor or
abductor) make no MP flexion with IP extension (per newton of pull FPL flexes MP 0.71 and IP 0.88 cm, EPL
extends both, EPB extends MP alone). Sarcopenia leaves the same unmet torque (it is the direction, not the
strength). This residual added to the executable grasp's posture solve (weight 3 per N·m) met it (0.13 → 0.002
N·m) and the grasp passed replay and torque PD, yet CMC still lifted 0%; as a search candidate it made 0 of 5
failing development sequences executable (penetration 4.4–18 mm), a palm contact 0 of 5 (replay ≤ 4%). Holding
the grasp statically is not the level that fails: CMC loses the hand before it reaches the object
(``benchmarks/probes/cmc_reach.py``). Neither option is in the product.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import daqp
import mujoco
import numpy as np
import tyro

from exoglove.references.grasp import ExecutableGrasp
from exoglove.references.grasp_config import METHOD_GRASP
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.moments import actuator_moments, muscle_linear_forces
from exoglove.sim.scene import ARM_JOINTS, HAND_QPOS_DIM

#: The hand's degrees of freedom (after the arm mount), which the muscles move.
HAND_DOFS = slice(len(ARM_JOINTS), HAND_QPOS_DIM)


@dataclasses.dataclass(frozen=True)
class HoldingConfig:
    """The grip a held grasp is checked under."""

    grip_ratio: float = 2.0
    """The contacts' normal forces add up to at least this many times the object's weight: at friction 1 the
    grip then carries the object with a margin of two."""
    min_contact_force_n: float = 0.2
    """Least normal force (N) on each contact (every contact takes part)."""
    max_contact_force_n: float = 20.0
    """Most normal force (N) on a contact."""
    balance_m: float = 0.1
    """Metres per newton weighing the object's force imbalance beside the hand's unmet torque (N·m): the contact
    forces must squeeze the object, not push it (:meth:`MuscleHolding.unmet`)."""
    activation_cost: float = 1e-4
    """Weight of ‖a‖² (and ‖f‖², per N²) beside the squared unmet torque: the least effort among equal fits."""


class MuscleHolding:
    """The unmet holding torque of a grasp posture on one model (healthy or weakened: its muscles are read from it).

    The activations ``a`` in [0, 1] and each contact's normal force ``fᵢ`` within
    [:attr:`HoldingConfig.min_contact_force_n`, :attr:`HoldingConfig.max_contact_force_n`], adding up to
    :attr:`HoldingConfig.grip_ratio` times the object's weight, are chosen together, as one constrained least
    squares (daqp), to make the hand's joint torques balance:
    ``Rᵀ (G ∘ a + b) + Σ Jᵢᵀ nᵢ fᵢ = 0`` on the 23 hand joints, and the contacts' forces on the object balance
    each other, ``Σ nᵢ fᵢ = 0`` (a squeeze; weighted :attr:`HoldingConfig.balance_m`). What stays unmet is
    the answer: zero where the muscles can hold the object squeezed in this posture.
    """

    def __init__(self, model: mujoco.MjModel, object_body: int, config: HoldingConfig = HoldingConfig()):
        self.model, self.config = model, config
        weight_n = float(model.body_subtreemass[object_body]) * float(np.linalg.norm(model.opt.gravity))
        self.grip_n = config.grip_ratio * weight_n
        """The least sum of the contacts' normal forces (N)."""
        self.muscles = np.flatnonzero(model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE)
        self.act_index = model.actuator_actadr[self.muscles]
        self._moment = np.zeros((model.nu, model.nv))
        self._jacobian = np.zeros((3, model.nv))

    def contact_torques(self, data: mujoco.MjData, contacts: list[tuple[int, np.ndarray, np.ndarray]]) -> np.ndarray:
        """(23, k): the hand-joint torque (N·m) of a unit normal force at each ``(body, point, unit normal out of
        the object)`` of ``contacts``, pushing that body's point along the normal (``data`` needs its kinematics)."""
        mujoco.mj_comPos(self.model, data)  # the Jacobians' dof axes
        columns = []
        for body, point, normal in contacts:
            mujoco.mj_jac(self.model, data, self._jacobian, None, point, body)
            columns.append((self._jacobian.T @ normal)[HAND_DOFS])
        return np.array(columns).reshape(-1, HAND_DOFS.stop - HAND_DOFS.start).T

    def unmet(self, data: mujoco.MjData, contacts: list[tuple[int, np.ndarray, np.ndarray]]) -> np.ndarray:
        """The 23 hand joints' torque (N·m) the muscles leave unmet holding ``data``'s posture at rest with
        ``contacts`` squeezed (see the class), followed by the object's force imbalance (3, N, times
        :attr:`HoldingConfig.balance_m`). ``data`` needs its kinematics; the posture's tendon and transmission
        quantities are computed here (velocities taken as zero)."""
        return self.solve(data, contacts)[1]

    def solve(self, data: mujoco.MjData, contacts: list[tuple[int, np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        """(activations, unmet): the muscles' activations that hold ``data``'s posture best, and :meth:`unmet`."""
        model, config = self.model, self.config
        data.qvel[:] = 0.0
        torques = self.contact_torques(data, contacts)
        mujoco.mj_tendon(model, data)
        mujoco.mj_transmission(model, data)
        data.actuator_velocity[:] = 0.0
        gain, bias = muscle_linear_forces(model, data, self.muscles, self.act_index)
        moment = actuator_moments(model, data, self._moment)[self.muscles][:, HAND_DOFS].T
        normals = np.array([normal for _, _, normal in contacts]).reshape(-1, 3).T
        k, m = normals.shape[1], len(self.muscles)
        rows = np.block([[moment * gain[None, :], torques],
                         [np.zeros((3, m)), config.balance_m * normals]])
        target = np.r_[-moment @ bias, np.zeros(3)]
        hessian = rows.T @ rows + config.activation_cost * np.eye(m + k)
        # bounds on every variable first, then the grip's sum as daqp's one general constraint (none without contacts)
        grip = np.r_[np.zeros(m), np.ones(k)][None, :] if k else np.zeros((0, m))
        low = np.r_[np.zeros(m), np.full(k, config.min_contact_force_n), [self.grip_n] if k else []]
        high = np.r_[np.ones(m), np.full(k, config.max_contact_force_n), [1e30] if k else []]
        solution, _, status, _ = daqp.solve(hessian, -rows.T @ target, grip, high, low)
        if status < 1:
            raise RuntimeError(f"the holding torque's bounded least squares failed (daqp exit flag {status})")
        return solution[:m], rows @ solution - target


def grasp_contacts(builder: ExecutableGrasp, frame: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(body, point, unit normal out of the object) of each contact phalanx the executable-grasp stage chooses at
    ``frame``, at its nearest point of the object (the builder's scene placed there)."""
    scene, fromto, contacts = builder.scene, np.zeros(6), []
    builder.choose_contacts(frame)
    scene.place(builder.reference.hand_qpos[frame], builder.poses[frame])
    for group in builder.contact_groups:
        best = (np.inf, None)
        for geom in group:
            for other in scene.object_geoms:
                distance = mujoco.mj_geomDistance(scene.model, scene.data, int(geom), int(other), 0.05, fromto)
                if distance < best[0]:
                    gap = (fromto[:3] - fromto[3:]) * (1.0 if distance >= 0 else -1.0)  # inside: the other way
                    best = (distance, (int(scene.model.geom_bodyid[geom]), fromto[3:].copy(), gap / max(np.linalg.norm(gap), 1e-12)))
        contacts.append(best[1])
    return contacts


def main(references: tyro.conf.Positional[tuple[Path, ...]]) -> None:
    """Print each reference's unmet holding torque at its grasp frame (joints above 0.02 N·m)."""
    for path in references:
        reference = ReferenceMotion.load(path)
        grasp = reference.provenance["executable_grasp"]
        builder = ExecutableGrasp(reference, dataclasses.replace(METHOD_GRASP, mount_reach=grasp.get("mount_reach", "model")))
        contacts = grasp_contacts(builder, grasp["grasp_frame"])
        scene = builder.scene
        unmet = MuscleHolding(scene.model, scene.object_body).unmet(scene.data, contacts)
        names = [scene.model.joint(scene.model.dof_jntid[d]).name for d in range(HAND_DOFS.start, HAND_DOFS.stop)]
        joints = {n: round(float(u), 2) for n, u in zip(names, unmet) if abs(u) > 0.02}
        print(f"{reference.name}: unmet {np.linalg.norm(unmet[:len(names)]):.3f} N·m, object imbalance "
              f"{np.linalg.norm(unmet[len(names):]) / HoldingConfig().balance_m:.1f} N; {joints}")


if __name__ == "__main__":
    tyro.cli(main, description=__doc__)
