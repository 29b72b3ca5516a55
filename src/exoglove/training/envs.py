"""Vectorised, normalised training environments over one or many reference motions."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from pathlib import Path

import gymnasium as gym
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

from exoglove.errors import UserError
from exoglove.envs.tracking import TrackingEnv
from exoglove.tasks.config import TrackingConfig
from exoglove.envs.vector import BatchedTrackingVecEnv
from exoglove.references.motion import ReferenceMotion


def tracking_env_fns(references: Sequence[ReferenceMotion], config: TrackingConfig,
                     n_envs: int) -> list[Callable[[], gym.Env]]:
    """``n_envs`` environment builders cycling through ``references`` (joint experience of all)."""
    if not references:
        raise UserError("training needs at least one reference motion")
    return [functools.partial(TrackingEnv, references[i % len(references)], config) for i in range(n_envs)]


def make_vec_env(env_fns: Sequence[Callable[[], gym.Env]], seed: int, n_threads: int | None = None) -> VecEnv:
    """Environments stepped together (see :class:`BatchedTrackingVecEnv`), seeded, under SB3's
    ``VecMonitor`` (episode return, length and final ``success_rate``)."""
    vec = BatchedTrackingVecEnv(env_fns, n_threads=n_threads)
    vec.seed(seed)
    return VecMonitor(vec, info_keywords=("success_rate",))


def normalized(vec: VecEnv, stats: Path | None = None, training: bool = True) -> VecNormalize:
    """Observation normalisation (rewards left as they are); statistics loaded from ``stats`` if given."""
    if stats is not None:
        normalizer = VecNormalize.load(str(stats), vec)
    else:
        normalizer = VecNormalize(vec, norm_obs=True, norm_reward=False, clip_obs=10.0)
    normalizer.training = training
    return normalizer
