"""Trials: episodes of a policy, one seed per trial, per-step metrics kept for figures.

Success rate of a trial = successful steps / steps (object centre of mass within 2.5 cm of the
reference), as in the paper's Table I, and at TCDM's and ViViDex's 1 cm (``success_rate_1cm``); the lift-phase success rate counts only the steps where the
reference object has left its 2.5 cm start ball (the part a policy must earn: an object left on the
table scores the static floor on the paper's metric and 0 on this one). Trials differ by their seed,
which draws a small perturbation of the initial finger joints (``reset_noise_std``).

Every trial's series has one value per reference step: after an early end (termination, divergence)
the state is carried forward as it was (:meth:`TrackingEnv.lost_steps`), so figures average over all
trials for the whole reference, and lost steps count as failures, as in the success rates.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from typing import NamedTuple

import gymnasium as gym
import numpy as np

from exoglove.errors import UserError
from exoglove.sim.glove import ALL_GLOVE_ACTUATORS
from exoglove.tasks.config import TrackingConfig
from exoglove.tasks.curriculum import CurriculumConfig

#: Per-step ``info`` values recorded for every trial.
SERIES = ("object_error_m", "accumulated_error_m", "pip_wrist_m", "mean_activation", "reward_demo", "success",
          "lift_phase")
#: Recorded too when the environment reports them (the glove environment does).
OPTIONAL_SERIES = ("glove_force_n", "glove_power_w") + tuple(f"{name}_force_n" for name in ALL_GLOVE_ACTUATORS)

#: The success threshold of TCDM and ViViDex (metres), reported beside the paper's 2.5 cm (``*_1cm`` rates).
TIGHT_SUCCESS_THRESHOLD_M = 0.01

Policy = Callable[[np.ndarray], np.ndarray]
"""observation -> action."""


@dataclasses.dataclass(frozen=True)
class TrialResult:
    """One evaluation episode."""

    seed: int
    success_rate: float
    lift_success_rate: float
    """NaN when the reference has no lift phase."""
    steps: int
    """Steps the episode ran (before an early end)."""
    episode_return: float
    physics_diverged: bool
    series: dict[str, np.ndarray]

    def success_steps_1cm(self) -> np.ndarray:
        """Per reference step, whether the object is within 1 cm of its reference (TCDM's and ViViDex's
        threshold; a step lost after an early end fails, as at 2.5 cm)."""
        return self.series["success"].astype(bool) & (self.series["object_error_m"] <= TIGHT_SUCCESS_THRESHOLD_M)

    @property
    def success_rate_1cm(self) -> float:
        """The paper's success rate at TCDM's and ViViDex's 1 cm threshold."""
        return float(self.success_steps_1cm().mean())

    @property
    def lift_success_rate_1cm(self) -> float:
        """The lift-phase success rate at 1 cm (NaN when the reference has no lift phase)."""
        lifting = self.series["lift_phase"].astype(bool)
        return float(self.success_steps_1cm()[lifting].mean()) if lifting.any() else float("nan")

    @property
    def demo_error(self) -> float:
        """The paper's trajectory-following error: |mean R_demo| over the episode."""
        return float(abs(np.mean(self.series["reward_demo"])))


def evaluation_config(config: TrackingConfig, reset_noise_std: float = 0.01) -> TrackingConfig:
    """The task as evaluated: no observation noise, the nominal physics, from the first frame, no curriculum help,
    distinct trials by seed."""
    return config.with_fields(obs_noise_std=0.0, physics_perturbation=0.0, start="first_frame",
                              reset_noise_std=reset_noise_std, curriculum=CurriculumConfig())


def _record(records: dict[str, list[float]], info: dict) -> None:
    for key in SERIES + tuple(k for k in OPTIONAL_SERIES if k in info):
        records.setdefault(key, []).append(float(info[key]))


def run_trial(env: gym.Env, policy: Policy, seed: int) -> TrialResult:
    """Play one episode of ``env`` from ``seed`` with ``policy``; series cover the whole reference."""
    observation, _ = env.reset(seed=seed)
    records: dict[str, list[float]] = {}
    total, done, info = 0.0, False, {}
    while not done:
        observation, reward, terminated, truncated, info = env.step(policy(observation))
        total += reward
        _record(records, info)
        done = terminated or truncated
    steps = len(records["success"])
    for lost in env.unwrapped.lost_steps(info):
        _record(records, lost)
    return TrialResult(seed=seed, success_rate=float(info["success_rate"]),
                       lift_success_rate=float(info["lift_success_rate"]), steps=steps,
                       episode_return=total, physics_diverged=bool(info["physics_diverged"]),
                       series={key: np.asarray(values) for key, values in records.items()})


def zero_action(env: gym.Env) -> Policy:
    """The do-nothing policy of ``env``: action 0 everywhere (hand: arm on the reference path,
    muscles at MyoSuite's sigmoid of 0; glove: no pull)."""
    zeros = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    return lambda observation: zeros


def run_trials(env: gym.Env, policy: Policy, trials: int, first_seed: int = 0) -> list[TrialResult]:
    """``trials`` episodes with seeds ``first_seed``, ``first_seed + 1``, ..."""
    return [run_trial(env, policy, first_seed + i) for i in range(trials)]


def rate_summary(rates: list[float]) -> dict:
    """Mean, standard deviation and per-trial values of a rate (``None`` where undefined, i.e. NaN)."""
    values = np.asarray(rates, dtype=float)
    if np.isnan(values).all():
        return {"mean": None, "std": None, "per_trial": [None] * len(rates)}
    return {"mean": float(np.nanmean(values)), "std": float(np.nanstd(values)),
            "per_trial": [None if np.isnan(v) else float(v) for v in values]}


def _cable_use(results: list[TrialResult], key: str) -> dict:
    """One cable's mean force (N) over the whole reference, before the lift and during it (which
    cable the glove uses when)."""
    force = np.concatenate([r.series[key] for r in results])
    lifting = np.concatenate([r.series["lift_phase"] for r in results]).astype(bool)
    part = lambda mask: float(force[mask].mean()) if mask.any() else None  # noqa: E731
    return {"mean": float(force.mean()), "before_lift": part(~lifting), "lift_phase": part(lifting)}


def summarize(results: list[TrialResult], dt_s: float | None = None) -> dict:
    """Success rate (the paper's) and lift-phase success rate: mean, spread and per trial; plus
    divergences, demo error and muscle activation; with glove series and the control step ``dt_s``,
    the mean cable force and work per trial."""
    extra = {}
    if dt_s is not None and results and "glove_force_n" in results[0].series:
        extra = {"glove_force_n": float(np.mean([r.series["glove_force_n"].mean() for r in results])),
                 "glove_work_j": float(np.mean([r.series["glove_power_w"].sum() * dt_s for r in results])),
                 "glove_cable_force_n": {name: _cable_use(results, f"{name}_force_n") for name in ALL_GLOVE_ACTUATORS
                                         if f"{name}_force_n" in results[0].series}}
    return {
        "mean_activation": float(np.mean([r.series["mean_activation"].mean() for r in results])),
        **extra,
        "success_rate": rate_summary([r.success_rate for r in results]),
        "lift_success_rate": rate_summary([r.lift_success_rate for r in results]),
        "success_rate_1cm": rate_summary([r.success_rate_1cm for r in results]),
        "lift_success_rate_1cm": rate_summary([r.lift_success_rate_1cm for r in results]),
        "physics_diverged": sum(r.physics_diverged for r in results),
        "demo_error": float(np.mean([r.demo_error for r in results])),
        "episode_return": float(np.mean([r.episode_return for r in results])),
        "trials": len(results),
    }


#: The rates every evaluation and condition reports: at the paper's 2.5 cm and at 1 cm, whole episode and lift phase.
RATES = ("success_rate", "lift_success_rate", "success_rate_1cm", "lift_success_rate_1cm")


def floor_trials(env: gym.Env, trials: int, first_seed: int = 0) -> dict[str, list[TrialResult]]:
    """The trials of doing nothing on ``env`` (see :func:`floors`): ``zero_action``, and ``no_feedforward`` when the
    task has a feed-forward."""
    result = {"zero_action": run_trials(env, zero_action(env), trials, first_seed)}
    at_rest = env.unwrapped.at_rest()
    if at_rest is not None:
        result["no_feedforward"] = run_trials(at_rest, zero_action(at_rest), trials, first_seed)
    return result


def floor_summary(trials: dict[str, list[TrialResult]], static: float) -> dict:
    """:func:`floors` from the trials of :func:`floor_trials` and the static object's success rate."""
    rates = lambda results: {key: value for key, value in summarize(results).items() if key in RATES}  # noqa: E731
    result = {"zero_action": rates(trials["zero_action"]), "static": static}
    if "no_feedforward" in trials:
        result["no_feedforward"] = rates(trials["no_feedforward"])
    return result


def floors(env: gym.Env, trials: int, first_seed: int = 0) -> dict:
    """What doing nothing scores on ``env`` as evaluated: ``zero_action`` (the same trials with
    :func:`zero_action`: success and lift-phase success) and ``static`` (an object that never moves).
    A task with a muscle feed-forward has a controller at action 0 (the feed-forward alone); its floors
    add ``no_feedforward``: action 0 on the same scene and trials with the feed-forward off — the hand
    at rest (muscles at MyoSuite's sigmoid of 0, arm on the reference path), as the plain task's zero action."""
    trials_run = floor_trials(env, trials, first_seed)
    return floor_summary(trials_run, env.unwrapped.static_floor())


Setup = Callable[[], tuple[gym.Env, Policy]]
"""Builds an (environment, policy) pair to evaluate."""
Setups = Callable[[], dict[str, Setup]]
"""Gives the named setups :func:`play` evaluates; with several workers it must pickle (a module-level function, or
a ``functools.partial`` of one, with plain arguments such as run folders): each worker calls it once."""


@dataclasses.dataclass(frozen=True)
class Played:
    """What :func:`play` ran on one setup: the policy's trials, their summary and the floors."""

    trials: list[TrialResult]
    summary: dict
    """:func:`summarize` of ``trials`` (with the control step, so glove use is included)."""
    floors: dict
    """:func:`floors` of the setup."""
    dt_s: float


class _Block(NamedTuple):
    """One setup's trials on one block of seeds (what a worker returns)."""

    trials: list[TrialResult]
    floor_trials: dict[str, list[TrialResult]]
    static: float
    dt_s: float


def _play_block(setups: Setups, first_seed: int, trials: int) -> dict[str, _Block]:
    """Every setup's trials and floor trials on one block of seeds, its static floor and control step."""
    played = {}
    for name, setup in setups().items():
        env, policy = setup()
        played[name] = _Block(run_trials(env, policy, trials, first_seed), floor_trials(env, trials, first_seed),
                              env.unwrapped.static_floor(), env.dt)
    return played


def _one_torch_thread() -> None:
    import torch

    torch.set_num_threads(1)  # one worker a core; the policies are small


#: Sets how many processes evaluations use (default: every core this process may run on; 1: none spawned).
WORKERS_VARIABLE = "EXOGLOVE_EVALUATION_WORKERS"


def evaluation_workers() -> int:
    """How many processes :func:`play` and :func:`in_processes` use by default: ``$EXOGLOVE_EVALUATION_WORKERS``, else
    the cores this process may run on."""
    given = os.environ.get(WORKERS_VARIABLE)
    if given is None:
        return len(os.sched_getaffinity(0))
    if not given.isdigit() or int(given) < 1:
        raise UserError(f"{WORKERS_VARIABLE}={given!r} is not valid; give a whole number >= 1")
    return int(given)


def in_processes(function: Callable, calls: list[tuple], workers: int | None = None) -> list:
    """``[function(*arguments) for arguments in calls]``, spread over ``workers`` spawned processes (default
    :func:`evaluation_workers`, one torch thread each; with one call or one worker: in this process). ``function``
    and the arguments must pickle: a module-level function and plain values."""
    workers = min(evaluation_workers() if workers is None else workers, len(calls))
    if workers <= 1:
        return [function(*arguments) for arguments in calls]
    import concurrent.futures
    import multiprocessing

    # spawned, not forked: the parent may hold torch's and MuJoCo's threads
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                                initializer=_one_torch_thread) as pool:
        return list(pool.map(function, *zip(*calls)))


def play(setups: Setups, trials: int, first_seed: int = 0, workers: int | None = None) -> dict[str, Played]:
    """Each setup's policy and floors over the trials with seeds ``first_seed`` … ``first_seed + trials - 1``, the
    seeds split into one block a worker process (``workers``, default :func:`evaluation_workers`; 1: in this
    process), each worker building every setup once. A trial is its seed's (every episode starts from
    ``reset(seed)``), so the results do not depend on the split."""
    workers = evaluation_workers() if workers is None else workers
    seeds = np.array_split(np.arange(first_seed, first_seed + trials), max(min(workers, trials), 1))
    outcomes = in_processes(_play_block, [(setups, int(block[0]), len(block)) for block in seeds if len(block)], workers)
    played = {}
    for name, first in outcomes[0].items():
        blocks = [outcome[name] for outcome in outcomes]
        results = [trial for block in blocks for trial in block.trials]
        floor_results = {key: [trial for block in blocks for trial in block.floor_trials[key]] for key in first.floor_trials}
        played[name] = Played(results, summarize(results, first.dt_s), floor_summary(floor_results, first.static), first.dt_s)
    return played
