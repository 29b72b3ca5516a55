"""``exoglove evaluate``: the paper's Table I for a trained run (30 deterministic trials per reference),
each success rate beside its floors (zero action, static object) on the same reference and settings."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

from exoglove.envs.tracking import TrackingEnv
from exoglove.files import write_json
from exoglove.evaluation.recovery import describe_recovery, percent, zero_action_floor
from exoglove.envs.trials import Setup, evaluation_config, play
from exoglove.training.policies import load_run_policy
from exoglove.references.motion import ReferenceMotion
from exoglove.training.runs import RunFolder
from exoglove.sim.scene import PhysicsConfig


def run_setups(run_dir: str, which: str, physics: PhysicsConfig | None) -> dict[str, Setup]:
    """The run's policy on each of its references as evaluated, by reference file (what :func:`play`'s workers call)."""
    config = RunFolder(run_dir).load_config()
    tracking = config.tracking if physics is None else config.tracking.with_fields(physics=physics)
    policy, _, _ = load_run_policy(run_dir, which)
    return {path: functools.partial(_tracking_setup, path, tracking, policy) for path in config.references}


def _tracking_setup(path: str, tracking, policy):
    return TrackingEnv(ReferenceMotion.load(path), evaluation_config(tracking)), policy


def evaluate_run(run_dir: str | Path, trials: int = 30, first_seed: int = 0, which: str = "final",
                 physics: PhysicsConfig | None = None) -> dict:
    """Success rate and lift-phase success rate (mean, std, per trial) of the run's policy on each of
    its references, with their ``floors`` (zero action, static object), and ``env_steps``: the policy's
    own plus its share of the prior it was fine-tuned from (:func:`prior_share_env_steps`); ``which`` policy: ``final``
    (the default; an unfinished run is refused), ``latest`` (newest intact checkpoint) or a checkpoint path;
    ``physics``: evaluate on these physics options instead of the run's own (a check of an option).

    The result is also written to ``RUN_DIR/evaluation.json`` (not with ``physics``: it is then in the
    result, as ``physics``). With one reference the object's summary is the top level; with several, they
    are listed under ``references``.
    """
    folder = RunFolder(run_dir)
    config = folder.load_config()
    _, env_steps, model = load_run_policy(folder.path, which)  # refused here, before any worker, when missing
    env_steps += prior_share_env_steps(config.init_from)
    played = play(functools.partial(run_setups, str(folder.path), which, physics), trials, first_seed)
    summaries = []
    for path, outcome in played.items():
        reference = ReferenceMotion.load(path)
        summaries.append({"object": reference.object_name, "reference": reference.name, **outcome.summary,
                          "floors": outcome.floors, "env_steps": env_steps, "model": model})
    result = summaries[0] if len(summaries) == 1 else {"references": summaries, "env_steps": env_steps, "model": model}
    if physics is not None:
        return {**result, "physics": dataclasses.asdict(physics)}
    write_json(folder.path / "evaluation.json", result)
    return result


def prior_share_env_steps(prior_run: str | None) -> int:
    """The env steps of the behaviour prior a policy was fine-tuned from that count against one object:
    the prior's own steps (its share of its own prior, recursively, included) divided by the number of
    objects it was trained on (reference files are named ``<object>-<sequence>.npz``); 0 without a prior."""
    if not prior_run:
        return 0
    prior = RunFolder(prior_run)
    config = prior.load_config()
    _, steps, _ = load_run_policy(prior.path)
    objects = {Path(path).stem.split("-")[0] for path in config.references}
    return (steps + prior_share_env_steps(config.init_from)) // len(objects)


def _describe_summary(label: str, summary: dict) -> str:
    success, lift, floors = summary["success_rate"], summary["lift_success_rate"], summary["floors"]
    return (f"{label}: success {percent(success['mean'])} ± {percent(success['std'])} (zero action "
            f"{zero_action_floor(floors, 'success_rate')}, static {percent(floors['static'])}); lift-phase "
            f"{percent(lift['mean'])} ± {percent(lift['std'])} (zero action {zero_action_floor(floors, 'lift_success_rate')}); "
            f"at 1 cm {percent(summary['success_rate_1cm']['mean'])} / lift-phase {percent(summary['lift_success_rate_1cm']['mean'])} "
            f"(zero action {zero_action_floor(floors, 'success_rate_1cm')} / {zero_action_floor(floors, 'lift_success_rate_1cm')}); "
            f"{summary['trials']} trials, {summary['physics_diverged']} diverged")


def describe(result: dict) -> list[str]:
    """Lines for a person: each success rate beside its floors; for a glove run, each condition and
    the recovery with its validity."""
    header = f"policy: {result['model']}, {result['env_steps']} env steps"
    if "conditions" not in result:
        return [header] + [_describe_summary(f"{e['object']} ({e['reference']})", e)
                           for e in result.get("references", [result])]
    lines = [header] + [_describe_summary(name, summary) for name, summary in result["conditions"].items()]
    if result.get("recovery"):
        lines.append(describe_recovery(result["recovery"]))
    return lines
