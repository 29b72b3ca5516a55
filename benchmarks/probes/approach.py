"""Where is the hand lost before it picks the object up? Computed muscle control alone (the residual task's action 0)
from the first frame and from the pregrasp frame (TCDM's start: the hand at the reference's last pose before it touches
the object, the object at rest), and what the hand and object do during the approach.

    .venv/bin/python benchmarks/probes/approach.py FILE_OR_FOLDER [--trials 3] [--approach]

Prints a Markdown row per reference: success / lift phase (2.5 cm) from the first frame (1 trial) and from the pregrasp
frame (``--trials``). With ``--approach``, also per reference: at control steps 10–60 of the first-frame run how far the
object has moved and the finger joints' error from their targets (the worst four named), and the oracle with the
fingers held in their pregrasp shape through the approach (the reference's finger joints before the pregrasp frame
replaced by those of it).
"""

import dataclasses
from pathlib import Path

import numpy as np
import tyro

from exoglove.envs.oracles import cmc
from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import evaluation_config, run_trials, zero_action
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.scene import ARM_JOINTS, HAND_QPOS_DIM, shared_scene
from exoglove.training.tasks import TASKS

#: The hand's finger and thumb joints in ``hand_qpos`` (after the arm mount and the wrist's three joints).
FINGERS = slice(len(ARM_JOINTS) + 3, HAND_QPOS_DIM)


@dataclasses.dataclass(frozen=True)
class Args:
    references: tyro.conf.Positional[Path]
    """A reference npz file or a folder of them."""
    trials: int = 3
    """Trials from the pregrasp frame."""
    approach: bool = False
    """Also trace the approach and try the pregrasp-shaped one."""


def action_zero(reference: ReferenceMotion, start: str, trials: int) -> tuple[float, float]:
    """Mean success and lift-phase success of CMC alone from ``start``."""
    env = TrackingEnv(reference, evaluation_config(TASKS["residual"].tracking).with_fields(start=start))
    results = run_trials(env, zero_action(env), trials)
    return tuple(np.nanmean([(r.success_rate, r.lift_success_rate) for r in results], axis=0))


def trace_approach(reference: ReferenceMotion) -> None:
    """The first-frame CMC run's object displacement and finger errors, and the pregrasp-shaped approach's oracle."""
    states = {}
    task = TASKS["residual"].tracking
    model = shared_scene(reference.object_name)
    body = model.body(reference.object_name).id

    def observe(model, data, step, target):
        states[step] = (data.qpos[FINGERS] - target[FINGERS], data.xpos[body].copy())

    cmc(reference, task=task, observe=observe)
    names = [model.joint(j).name for j in range(FINGERS.start, FINGERS.stop)]
    start = states[min(states)][1]
    for step in (10, 20, 30, 40, 50, 60):
        if step in states:
            error, position = states[step]
            worst = ", ".join(f"{names[i]} {error[i]:+.2f}" for i in np.argsort(-np.abs(error))[:4])
            print(f"- {reference.name} step {step}: object moved {1000 * np.linalg.norm(position - start):.1f} mm; finger "
                  f"error median {np.median(np.abs(error)):.3f} rad; worst {worst}")
    shaped = reference.hand_qpos.copy()
    shaped[:reference.pregrasp_frame, FINGERS] = reference.hand_qpos[reference.pregrasp_frame, FINGERS]
    result = cmc(dataclasses.replace(reference, hand_qpos=shaped), task=task)
    print(f"- {reference.name}, the fingers in their pregrasp shape through the approach: CMC "
          f"{100 * result['success_rate']:.1f} / {100 * result['lift_success_rate']:.1f}")


def main(args: Args) -> None:
    files = sorted(args.references.glob("*.npz")) if args.references.is_dir() else [args.references]
    print("| reference | from the first frame: success / lift | from the pregrasp frame: success / lift |")
    print("| --- | --- | --- |")
    for path in files:
        reference = ReferenceMotion.load(path)
        first, pregrasp = action_zero(reference, "first_frame", 1), action_zero(reference, "pregrasp", args.trials)
        print(f"| {reference.name} | {100 * first[0]:.1f} / {100 * first[1]:.1f} | "
              f"{100 * pregrasp[0]:.1f} / {100 * pregrasp[1]:.1f} |", flush=True)
        if args.approach:
            trace_approach(reference)


if __name__ == "__main__":
    main(tyro.cli(Args))
