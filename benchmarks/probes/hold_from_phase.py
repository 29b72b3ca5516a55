"""Does the hand hold the object once it is in the air? Episodes started at random phases of the reference (reference
state initialisation: the executable reference's hand on the object, the object at its reference pose, at rest),
scored from there on — the level below "does it pick the object up from the table".

    .venv/bin/python benchmarks/probes/hold_from_phase.py FILE [--run RUN] [--task residual] [--trials 30]

Prints one Markdown row per policy (action 0 = the task's feed-forward alone; ``--run``: a trained policy): trials started
inside the lift phase, the share of them holding ≥ 90% of their remaining lift steps within 2.5 cm, and the mean
lift-phase success of those trials; and the same from the first frame for comparison.
"""

import dataclasses

import numpy as np
import tyro

from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import evaluation_config, run_trial, zero_action
from exoglove.references.motion import ReferenceMotion
from exoglove.training.tasks import TASKS, TaskName


@dataclasses.dataclass(frozen=True)
class Args:
    reference: tyro.conf.Positional[str]
    """Reference npz file."""
    run: str | None = None
    """A trained run whose policy is scored beside action 0."""
    task: TaskName = "residual"
    """The named task whose scene and feed-forward the episodes run (its evaluation settings)."""
    trials: int = 30
    """Episodes per policy and start."""


def episodes(env: TrackingEnv, policy, trials: int) -> list[tuple[int, float]]:
    """(start step, lift-phase success of the episode) per trial; NaN where it has no lift step."""
    results = []
    for seed in range(trials):
        result = run_trial(env, policy, seed)
        start = int(env.planned_reference_steps[0]) - 1  # the episode's first planned step follows its start
        results.append((start, result.lift_success_rate))
    return results


def main(args: Args) -> None:
    from exoglove.training.policies import load_run_policy

    reference = ReferenceMotion.load(args.reference)
    task = evaluation_config(TASKS[args.task].tracking)
    policies = {"action 0 (feed-forward alone)": None}
    if args.run:
        policies[f"policy of {args.run}"] = load_run_policy(args.run)[0]
    print("| reference | policy | from the first frame: lift phase | starts in the lift phase | holding ≥ 90% | their mean lift phase |")
    print("| --- | --- | --- | --- | --- | --- |")
    for label, policy in policies.items():
        first = TrackingEnv(reference, task)
        act = policy or zero_action(first)
        from_first = np.nanmean([rate for _, rate in episodes(first, act, min(args.trials, 5))])
        phased = TrackingEnv(reference, task.with_fields(start="random_phase"))
        rows = [(start, rate) for start, rate in episodes(phased, act, args.trials) if phased.lift_phase[start]]
        held = sum(rate >= 0.9 for _, rate in rows)
        mean = np.mean([rate for _, rate in rows]) if rows else float("nan")
        print(f"| {reference.name} | {label} | {100 * from_first:.1f}% | {len(rows)} of {args.trials} | {held} | {100 * mean:.1f}% |")


if __name__ == "__main__":
    main(tyro.cli(Args))
