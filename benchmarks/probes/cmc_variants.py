"""Is computed muscle control's formulation what drops the recorded grasps? The muscle-level oracle
(``exoglove.envs.oracles.cmc``, the residual task's feed-forward settings) on each reference with today's CMC beside
three variants, each testing one explanation of why the MyoHand falls behind its reference:

- ``acceleration``: the bounded least squares in the acceleration metric, ``‖Lᵀ (Rᵀ F − τ)‖²`` with ``L Lᵀ`` the hand
  block of ``M⁻¹`` (scaled to today's mean weight), instead of per-joint ``1 / Kp`` weights — a torque cone projected
  in the torque metric need not move the coupled thumb chain toward its target;
- ``passive``: the desired torque also cancels the joints' passive forces (``− qfrc_passive``: the MyoHand's finger
  damping, 0.05 N·m·s/rad, is above CMC's own Kd of 0.02, and up to 0.9 N·m during the approach);
- ``slowed``: today's CMC on the reference played ``--slow-factor`` times slower (the muscles' lag).

    .venv/bin/python benchmarks/probes/cmc_variants.py REFERENCE.npz [...] [--slow-factor 4] [--json]

Found (session 14, BENCHMARKS.md "Why computed muscle control drops the recorded grasps"): none of the three
carries a grasp. On the 22 searched development references the acceleration metric gives 0% lift phase on 21 (2.4%
on chef 103554; today's gives ≥ 2% on 3), median joint error better on 9 and worse on 13; cancelling the passive
forces (five references) or playing the reference 2× / 4× slower (four) leaves the lift phase at 0–2.7% and the median
hand-joint error at 0.05–0.18 rad. The failing level stays the thumb's muscles (session 12: with the thumb's joints
ideal, CMC lifts).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import tyro

from exoglove.envs.oracles import cmc
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.moments import actuator_moments
from exoglove.tasks.cmc import HAND_DOFS, ComputedMuscleControl, MuscleProblem
from exoglove.training.tasks import TASKS


class AccelerationMetricCMC(ComputedMuscleControl):
    """CMC whose least squares weighs the torque error by the hand block of ``M⁻¹`` (the accelerations it causes)."""

    def problem(self, data: mujoco.MjData, q_ref: np.ndarray, qvel_ref: np.ndarray) -> MuscleProblem:
        tau = self.desired_torque(data, q_ref, qvel_ref)
        gain, bias = self.linear_forces(data)
        moment = actuator_moments(self.model, data)[self.muscles][:, HAND_DOFS].T
        inverse_mass = np.empty((self.model.nv, self.model.nv))
        mujoco.mj_solveM(self.model, data, inverse_mass, np.eye(self.model.nv))
        block = inverse_mass[HAND_DOFS, HAND_DOFS]
        block = 0.5 * (block + block.T)
        block *= np.mean((1.0 / self.kp) ** 2) / np.mean(np.diag(block))
        factor = np.linalg.cholesky(block).T
        rows = factor @ (moment * gain[None, :])
        low, high = self._reachable(data.act[self.act_index])
        hessian = rows.T @ rows + self.config.activation_cost * np.eye(len(self.muscles))
        return MuscleProblem(hessian, -rows.T @ (factor @ (tau - moment @ bias)), low, high, tau, moment, gain, bias)


class PassiveCancellingCMC(ComputedMuscleControl):
    """CMC whose desired torque also cancels the joints' passive forces."""

    def desired_torque(self, data: mujoco.MjData, q_ref: np.ndarray, qvel_ref: np.ndarray) -> np.ndarray:
        return super().desired_torque(data, q_ref, qvel_ref) - data.qfrc_passive[HAND_DOFS]


@dataclasses.dataclass(frozen=True)
class Args:
    references: tyro.conf.Positional[tuple[Path, ...]]
    """Reference npz files."""
    slow_factor: float = 4.0
    """How many times slower the ``slowed`` variant plays each reference."""
    json: bool = False
    """One JSON line per reference instead of a table row."""


def _scores(result: dict) -> dict:
    return {"success": round(100 * result["success_rate"], 1), "lift": round(100 * (result["lift_success_rate"] or 0.0), 1),
            "joint_error_rad": round(result["hand_joint_error_rad"]["median"], 3)}


def main(args: Args) -> None:
    task = TASKS["residual"].tracking
    for path in args.references:
        reference = ReferenceMotion.load(path)
        slowed = dataclasses.replace(reference, time_s=reference.time_s * args.slow_factor, source=str(path))
        row = {"reference": reference.name,
               "today": _scores(cmc(reference, task=task)),
               "acceleration": _scores(cmc(reference, task=task, controller=AccelerationMetricCMC)),
               "passive": _scores(cmc(reference, task=task, controller=PassiveCancellingCMC)),
               f"slowed_{args.slow_factor:g}x": _scores(cmc(slowed, task=task))}
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            print(reference.name, *(f"{k} {v['success']}/{v['lift']} ({v['joint_error_rad']} rad)"
                                    for k, v in row.items() if k != "reference"), sep=" · ", flush=True)


if __name__ == "__main__":
    main(tyro.cli(Args))
