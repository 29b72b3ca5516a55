"""Computed muscle control (CMC): the 39 muscle excitations that drive the MyoHand along a reference.

The method of MyoSuite's tutorials "Inverse dynamics" and "Computed muscle control" (Thelen and
Anderson's CMC, static optimisation per step):

1. desired joint torques on the 23 hand joints: a PD toward the reference plus gravity and Coriolis
   compensation, ``τ = Kp (q_ref − q) + Kd (q̇_ref − q̇) + qfrc_bias``;
2. muscle forces are linear in activation at the current state, ``F = G ∘ a + b`` (``G`` and ``b``
   from MuJoCo's own muscle model by ``mj_fwdActuation`` at activation 1 and 0), their joint torques
   ``Rᵀ F`` with the moment arms ``R``;
3. a bounded least-squares problem, ``min ‖W (Rᵀ (G ∘ a + b) − τ)‖² + λ ‖a‖²`` with each row
   weighted ``1 / Kp`` of its joint and ``a`` within what MuJoCo's activation dynamics (10 ms up,
   40 ms down) can reach in one control step, solved as a box-constrained QP by daqp (0.06 ms; scipy's
   ``lsq_linear`` gives the same solution to 1e-13 in 1.4 ms);
4. the excitation that takes the activation to ``a`` in one control step.

The arm mount follows the reference on its position actuators, as in the environment with action 0.
What the muscles cannot supply (e.g. an independent torque per finger joint, supination) stays
unmet: ``unmet_torque_nm`` reports it. This is the controller of the muscle-level oracle
(``exoglove.envs.oracles.cmc``) and the feed-forward of residual control (``TrackingConfig.action.feedforward``).
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import mujoco
import numpy as np
import daqp

from exoglove.sim.moments import actuator_moments, muscle_linear_forces
from exoglove.sim.scene import ARM_JOINTS, HAND_QPOS_DIM

#: The hand's degrees of freedom (after the arm mount), which the muscles move.
HAND_DOFS = slice(len(ARM_JOINTS), HAND_QPOS_DIM)
#: The wrist's three joints (pro_sup, deviation, flexion), first among the hand's.
WRIST_JOINTS = 3


@dataclasses.dataclass(frozen=True)
class CMCConfig:
    """Gains and regularisation of computed muscle control (N·m/rad, N·m·s/rad)."""

    finger_kp: float = 5.0
    """Stiffness of the finger and thumb joints' desired torque."""
    finger_kd: float = 0.02
    """Damping of the finger and thumb joints."""
    wrist_kp: float = 50.0
    """Stiffness of the three wrist joints."""
    wrist_kd: float = 1.0
    """Damping of the wrist joints."""
    activation_cost: float = 1e-4
    """λ: weight of ‖a‖² (the muscles' effort), against the torque error weighted 1/Kp."""
    strength: Literal["scene", "healthy"] = "scene"
    """The muscle strength CMC plans with on an impaired hand: the scene's own (a controller that knows the
    weakness and raises its excitations against it) or the healthy hand's (the healthy hand's controller,
    frozen, on the weakened muscles: what the glove stage's hand is when the weakness is the glove's to
    give back)."""


@dataclasses.dataclass(frozen=True)
class MuscleProblem:
    """One control step's box-constrained QP, ``min ½ aᵀ H a + fᵀ a`` with ``low ≤ a ≤ high``, and what it is made of."""

    hessian: np.ndarray
    """H (39, 39)."""
    linear: np.ndarray
    """f (39,)."""
    low: np.ndarray
    """The activations reachable in one control step: lowest (39,)."""
    high: np.ndarray
    """Highest (39,)."""
    desired_torque_nm: np.ndarray
    """The hand joints' desired torque (23,)."""
    moment: np.ndarray
    """Joint torque per unit muscle force (23, 39)."""
    gain: np.ndarray
    """Muscle force per unit activation (39,)."""
    bias: np.ndarray
    """Muscle force at activation 0 (39,)."""


class ComputedMuscleControl:
    """CMC on one model: call :meth:`excitations` each control step with the reference's target.

    Args:
        model: The scene (healthy or impaired: the muscle model is read from it).
        config: Gains and regularisation.
        control_dt_s: The control step the excitation is held for.
        muscle_factors: Each muscle's active force in ``model`` relative to the healthy hand's (the
            impairment's factors, in actuator order; ``exoglove.sim.impairment.muscle_factors``): with
            ``config.strength == "healthy"`` CMC plans with the healthy forces.
    """

    def __init__(self, model: mujoco.MjModel, config: CMCConfig = CMCConfig(), control_dt_s: float = 0.02,
                 muscle_factors: np.ndarray | None = None):
        self.model, self.config, self.dt = model, config, control_dt_s
        self.muscles = np.flatnonzero(model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE)
        self.act_index = model.actuator_actadr[self.muscles]
        hand = HAND_QPOS_DIM - len(ARM_JOINTS)
        self.kp = np.r_[np.full(WRIST_JOINTS, config.wrist_kp), np.full(hand - WRIST_JOINTS, config.finger_kp)]
        self.kd = np.r_[np.full(WRIST_JOINTS, config.wrist_kd), np.full(hand - WRIST_JOINTS, config.finger_kd)]
        self.tau_act, self.tau_deact = model.actuator_dynprm[self.muscles, 0], model.actuator_dynprm[self.muscles, 1]
        self._moment = np.zeros((model.nu, model.nv))
        self._no_constraints = np.zeros((0, len(self.muscles)))
        self.unmet_torque_nm = np.zeros(hand)
        """The desired hand torque the last solution could not supply."""
        self.last_activation = np.zeros(len(self.muscles))
        """The activation the last solution asks for by the end of the control step."""
        healthy = config.strength == "healthy" and muscle_factors is not None
        self.planned_strength = 1.0 / np.asarray(muscle_factors) if healthy else np.ones(len(self.muscles))
        """Each muscle's active force as CMC plans with it, relative to the model's."""

    def linear_forces(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(G, b): muscle force = G · activation + b at the current state (N; MuJoCo's sign: pulling is negative)."""
        return muscle_linear_forces(self.model, data, self.muscles, self.act_index)

    def _reachable(self, act: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Activation bounds one control step ahead (full excitation / none, MuJoCo's time constants)."""
        up = self.tau_act * (0.5 + 1.5 * act)
        down = self.tau_deact / (0.5 + 1.5 * act)
        high = 1.0 - (1.0 - act) * np.exp(-self.dt / up)
        low = act * np.exp(-self.dt / down)
        return low, np.maximum(high, low + 1e-9)

    def desired_torque(self, data: mujoco.MjData, q_ref: np.ndarray, qvel_ref: np.ndarray) -> np.ndarray:
        """PD + bias torque on the hand joints toward ``q_ref`` (29,) moving at ``qvel_ref`` (29,)."""
        hand = HAND_DOFS
        return (self.kp * (q_ref[hand] - data.qpos[hand]) + self.kd * (qvel_ref[hand] - data.qvel[hand])
                + data.qfrc_bias[hand])

    def problem(self, data: mujoco.MjData, q_ref: np.ndarray, qvel_ref: np.ndarray) -> MuscleProblem:
        """This control step's bounded least squares (step 3 of the module docstring) at ``data``'s state (needs
        ``mj_forward``)."""
        tau = self.desired_torque(data, q_ref, qvel_ref)
        gain, bias = self.linear_forces(data)
        gain = gain * self.planned_strength
        moment = actuator_moments(self.model, data, self._moment)[self.muscles][:, HAND_DOFS].T  # (23, 39): joint torque per unit muscle force
        weight = 1.0 / self.kp
        rows = weight[:, None] * moment * gain[None, :]
        target = weight * (tau - moment @ bias)
        low, high = self._reachable(data.act[self.act_index])
        hessian = rows.T @ rows + self.config.activation_cost * np.eye(len(self.muscles))
        return MuscleProblem(hessian, -rows.T @ target, low, high, tau, moment, gain, bias)

    def excitations(self, data: mujoco.MjData, q_ref: np.ndarray, qvel_ref: np.ndarray) -> np.ndarray:
        """The 39 muscle excitations (controls in [0, 1]) for the next control step (needs ``mj_forward``)."""
        qp = self.problem(data, q_ref, qvel_ref)
        solution, _, status, _ = daqp.solve(qp.hessian, qp.linear, self._no_constraints, qp.high, qp.low)
        if status < 1:  # daqp: 1 optimal, 2 soft-optimal; below that, no solution (not seen on these problems)
            raise RuntimeError(f"CMC's bounded least squares failed (daqp exit flag {status})")
        self.unmet_torque_nm = qp.desired_torque_nm - qp.moment @ (qp.gain * solution + qp.bias)
        self.last_activation = solution
        return self._excitation_for(data.act[self.act_index], solution)

    def _excitation_for(self, act: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Excitation that takes ``act`` to ``goal`` in one control step (first-order dynamics)."""
        rising = goal > act
        tau = np.where(rising, self.tau_act * (0.5 + 1.5 * act), self.tau_deact / (0.5 + 1.5 * act))
        fraction = 1.0 - np.exp(-self.dt / tau)
        return np.clip(act + (goal - act) / fraction, 0.0, 1.0)
