"""The floors of references: what doing nothing scores on the paper's metric and in the lift phase.

    .venv/bin/python benchmarks/probes/floors.py REF.npz ... [--trials 30] [--json] [--mount positioner] [--contact grip]

For each reference, on the evaluation task (first frame, no observation noise, MyoDex terminations):
the zero-action floor (success and lift-phase success over ``--trials`` seeded trials), the static
floor (an object that never moves), and the reference's lift phase (steps where the reference object
is more than 2.5 cm from its start).

Found (session 3, docs/journal.md "Floors first: what doing nothing scores"): on the six subject-01 plain
keypoint-IK references of the paper's objects the static floor is 46.6–57.3% on the paper's metric (the
reference object rests on the table for about half of each sequence), zero action scores lower on five of
six (the wrist-away termination ends those episodes), and the lift-phase metric is 0% for both floors by
construction, so any lift-phase success is earned.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Literal

import tyro

from exoglove.envs.tracking import TrackingEnv
from exoglove.tasks.config import TrackingConfig
from exoglove.evaluation.recovery import percent
from exoglove.envs.trials import evaluation_config, floors
from exoglove.references.motion import ReferenceMotion


@dataclasses.dataclass(frozen=True)
class Args:
    references: tyro.conf.Positional[tuple[Path, ...]]
    """Reference npz files."""
    trials: int = 30
    """Seeded trials of the zero-action floor."""
    json: tyro.conf.FlagCreatePairsOff[bool] = False
    """Print JSON instead of a Markdown table."""
    mount: Literal["actuated", "positioner"] = "actuated"
    """Arm mount of the evaluation task."""
    contact: Literal["myodm", "grip"] = "myodm"
    """Contact settings of the evaluation task."""


def reference_floors(path: str | Path, trials: int, task: TrackingConfig = TrackingConfig()) -> dict:
    """Floors and lift phase of one reference file on ``task`` (as evaluated)."""
    reference = ReferenceMotion.load(path)
    env = TrackingEnv(reference, evaluation_config(task))
    env.reset(seed=0)
    lift_steps = env.lift_phase[env.planned_reference_steps]
    return {"reference": reference.name, "object": reference.object_name, "steps": int(len(lift_steps)),
            "lift_phase_starts_at_step": int(lift_steps.argmax()) + 1 if lift_steps.any() else None,
            **floors(env, trials)}


def main(args: Args) -> None:
    task = TrackingConfig().with_fields(mount=args.mount, contact=args.contact)
    rows = [reference_floors(path, args.trials, task) for path in args.references]
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print("| reference | steps | lift phase from step | static floor | zero action: success | zero action: lift-phase |")
    print("| --- | --- | --- | --- | --- | --- |")
    for row in rows:
        zero = row["zero_action"]
        print(f"| {row['reference']} | {row['steps']} | {row['lift_phase_starts_at_step']} | {percent(row['static'])} | "
              f"{percent(zero['success_rate']['mean'])} ± {percent(zero['success_rate']['std'])} | "
              f"{percent(zero['lift_success_rate']['mean'])} |")


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
