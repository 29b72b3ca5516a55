"""Can the muscles make the torque computed muscle control asks for? At chosen control steps of the CMC
oracle (``exoglove.envs.oracles.cmc``, the residual task's feed-forward on its scene), each hand joint's
desired torque (CMC's PD toward the reference plus bias) beside the range of torque the 39 muscles can
make there (every muscle that helps fully active, every one that hinders off, at the current state),
and the joint's error toward the reference.

    .venv/bin/python benchmarks/probes/muscle_capacity.py REFERENCE.npz [--steps 40 60 80] [--joints cmc_abduction ...]

Found (session 12, BENCHMARKS.md "Why computed muscle control drops the synthetic can"): on the synthetic
tomato-can grasp the thumb's IP joint is asked for +2.0 to +4.2 N·m of flexion while its muscles can make at
most +0.3 to +0.44 N·m, with MP extension asked at the same time (the long flexor flexes both): the thumb
gives way and the can drops, whatever the gains.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import tyro

from exoglove.envs.oracles import cmc
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.moments import actuator_moments
from exoglove.tasks.cmc import HAND_DOFS, ComputedMuscleControl
from exoglove.tasks.config import task_scene
from exoglove.training.tasks import TASKS


@dataclasses.dataclass(frozen=True)
class Args:
    reference: tyro.conf.Positional[Path]
    """Reference npz file."""
    steps: tuple[int, ...] = (40, 60, 80)
    """Control steps to read."""
    joints: tuple[str, ...] = ("cmc_abduction", "cmc_flexion", "mp_flexion", "ip_flexion", "mcp2_flexion", "pm2_flexion")
    """Hand joints to print."""


def torque_range(control: ComputedMuscleControl, model, data) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest torque (N·m) the muscles can make on each hand joint at ``data``'s state."""
    gain, bias = control.linear_forces(data)
    moment = actuator_moments(model, data, np.zeros((model.nu, model.nv)))[control.muscles][:, HAND_DOFS].T
    per_muscle = moment * gain[None, :]
    return np.clip(per_muscle, None, 0).sum(1) + moment @ bias, np.clip(per_muscle, 0, None).sum(1) + moment @ bias


def main(args: Args) -> None:
    reference, task = ReferenceMotion.load(args.reference), TASKS["residual"].tracking
    model = task_scene(reference.object_name, task)
    names = [model.joint(model.dof_jntid[i]).name for i in range(HAND_DOFS.start, HAND_DOFS.stop)]
    rows = []

    def observe(model, data, step, target):
        if step in args.steps:
            control = ComputedMuscleControl(model, task.action.feedforward_cmc)
            low, high = torque_range(control, model, data)
            desired = control.desired_torque(data, target, np.zeros_like(target))
            error = target[HAND_DOFS] - data.qpos[HAND_DOFS]
            for joint in args.joints:
                i = names.index(joint)
                rows.append(f"| {step} | {joint} | {desired[i]:+.2f} | [{low[i]:+.2f}, {high[i]:+.2f}] | {error[i]:+.3f} |")

    result = cmc(reference, None, task, observe=observe)
    print(f"CMC oracle: success {100 * result['success_rate']:.1f}%, lift phase {100 * result['lift_success_rate']:.1f}%\n")
    print("| step | joint | desired (N·m) | muscles can make (N·m) | error (rad) |\n| --- | --- | --- | --- | --- |")
    print("\n".join(rows))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
