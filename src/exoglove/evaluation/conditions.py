"""Healthy, impaired and assisted hands on the same task: the paper's glove evaluation.

``healthy``: the manipulation policy on the healthy scene; ``impaired``: the same policy on the
weakened hand without a glove; ``assisted``: the weakened hand wearing the glove, driven by the glove
policy. Each condition comes with its zero-action floor (for ``assisted``: the hand policy with the
glove at zero action, i.e. no pull — the impaired hand wearing an idle glove) and the recovery
ratios of :mod:`exoglove.evaluation.recovery` (paper and normalised, with their validity).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path

import numpy as np

from exoglove.errors import UserError
from exoglove.envs.glove import GloveEnv
from exoglove.envs.tracking import TrackingEnv
from exoglove.evaluation.recovery import recovery
from exoglove.files import atomic_path, write_json
from exoglove.envs.trials import Policy, TrialResult, evaluation_config, play
from exoglove.training.policies import load_run_policy
from exoglove.references.motion import ReferenceMotion
from exoglove.training.runs import RunConfig, RunFolder

CONDITIONS = ("healthy", "impaired", "assisted")
SERIES_FILE = "condition_series.npz"


def _stacked(results: list[TrialResult], key: str) -> np.ndarray:
    """trials × reference steps (every trial's series covers the whole reference)."""
    return np.stack([r.series[key] for r in results])


EnvAndPolicy = Callable[[], tuple[TrackingEnv, Policy]]


@dataclasses.dataclass(frozen=True)
class GloveRun:
    """A trained glove run, ready to play each condition on its reference."""

    config: RunConfig
    reference: ReferenceMotion
    setups: dict[str, EnvAndPolicy]
    """Per condition, a builder of (environment, deterministic policy), the task as evaluated."""
    glove_steps: int
    glove_model: str
    """Which glove policy: ``final`` or ``checkpoint N``."""


def load_glove_run(glove_run: str | Path, which: str = "final") -> GloveRun:
    """The glove run's config, reference, glove policy (``which``: final, latest or a checkpoint path)
    and its hand run's final policy, per condition."""
    config = RunFolder(glove_run).load_config()
    if config.stage != "glove":
        raise UserError(f"{glove_run} is a {config.stage} run; --conditions needs a glove run")
    reference = ReferenceMotion.load(config.references[0])
    task = evaluation_config(config.tracking)
    hand_policy, _, _ = load_run_policy(config.hand_run)
    glove_policy, glove_steps, glove_model = load_run_policy(glove_run, which)
    setups = {
        "healthy": lambda: (TrackingEnv(reference, task), hand_policy),
        "impaired": lambda: (TrackingEnv(reference, task, impairment=config.impairment), hand_policy),
        "assisted": lambda: (GloveEnv(reference, task, hand_policy, config.impairment, config.glove), glove_policy),
    }
    return GloveRun(config, reference, setups, glove_steps, glove_model)


def condition_setups(glove_run: str, which: str, conditions: tuple[str, ...]) -> dict[str, EnvAndPolicy]:
    """The builders of ``conditions`` on the glove run (picklable by name: what :func:`play`'s workers call)."""
    setups = load_glove_run(glove_run, which).setups
    return {condition: setups[condition] for condition in conditions}


def evaluate_conditions(glove_run: str | Path, trials: int = 30, conditions: tuple[str, ...] = CONDITIONS,
                        which: str = "final", workers: int | None = None) -> dict:
    """Evaluate ``conditions`` on the glove run's reference, each with its floors, and the recovery
    when all three are evaluated; writes ``conditions.json`` and the per-step series
    (``condition_series.npz``: ``<condition>/<series>`` arrays of shape trials × reference steps). The trials run
    in ``workers`` processes (:func:`~exoglove.envs.trials.play`)."""
    unknown = [c for c in conditions if c not in CONDITIONS]
    if unknown:
        raise UserError(f"unknown conditions {unknown}; valid conditions are: {', '.join(CONDITIONS)}")
    run = load_glove_run(glove_run, which)
    config, reference = run.config, run.reference
    played = play(functools.partial(condition_setups, str(glove_run), which, conditions), trials, workers=workers)
    summaries = {condition: {**p.summary, "floors": p.floors} for condition, p in played.items()}
    series = {f"{condition}/{key}": _stacked(p.trials, key) for condition, p in played.items() for key in p.trials[0].series}
    result = {"object": reference.object_name, "reference": reference.name, "impairment": config.impairment.name,
              "conditions": summaries, "env_steps": run.glove_steps, "model": run.glove_model,
              "dt_s": played[conditions[-1]].dt_s,
              "recovery": (recovery(summaries, summaries["healthy"]["floors"])
                           if set(CONDITIONS) <= set(summaries) else None)}
    folder = Path(glove_run)
    write_json(folder / "conditions.json", result)
    with atomic_path(folder / SERIES_FILE) as temporary, temporary.open("wb") as handle:
        np.savez_compressed(handle, **series)
    return result


def condition_videos(glove_run: str | Path, folder: str | Path, seconds: float = 3.0, seed: int = 0) -> dict[str, Path]:
    """One WebM video per condition (healthy, impaired, assisted) of the glove run's reference, trial
    ``seed``, into ``folder`` as ``<condition>.webm``."""
    from exoglove.evaluation.videos import record_episode

    setups = load_glove_run(glove_run).setups
    return {condition: record_episode(*setups[condition](), Path(folder) / f"{condition}.webm", seed=seed, seconds=seconds)
            for condition in CONDITIONS}
