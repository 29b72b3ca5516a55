"""A trained run's policy as a function: the deterministic action of its PPO model on its own
normalised observations (what evaluation, the glove stage and the report's videos play)."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecNormalize

from exoglove.training.runs import RunFolder


def load_normalizer(path: str | Path) -> VecNormalize:
    """The observation statistics saved with a policy (frozen: no further updates)."""
    with open(path, "rb") as handle:
        normalizer: VecNormalize = pickle.load(handle)
    normalizer.training = False
    return normalizer


class RunPolicy:
    """The deterministic action of a PPO model on its own normalised observations: call it on one
    observation (what :data:`~exoglove.envs.trials.Policy` is), or :meth:`batch` on many at once (one
    network evaluation for all environments of a vec env: the glove stage's frozen hand)."""

    def __init__(self, model: BaseAlgorithm, normalizer: VecNormalize):
        self.model, self.normalizer = model, normalizer

    def batch(self, observations: np.ndarray) -> np.ndarray:
        """(n, actions) for (n, observation) observations."""
        normalized = self.normalizer.normalize_obs(observations.astype(np.float32))
        return self.model.predict(normalized, deterministic=True)[0]

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        return self.batch(observation[None])[0]


def policy_from(model: BaseAlgorithm, normalizer: VecNormalize) -> RunPolicy:
    """The deterministic action of ``model`` on normalised observations."""
    return RunPolicy(model, normalizer)


def load_run_policy(run_dir: str | Path, which: str = "final") -> tuple[RunPolicy, int, str]:
    """The deterministic policy of a trained run with its normalisation, the environment steps it
    was trained for, and which policy it is (``which``: ``final``, ``latest`` or a checkpoint path)."""
    from stable_baselines3 import PPO

    model_file, stats, description = RunFolder(run_dir).policy_files(which)
    model = PPO.load(model_file, device="cpu")
    return policy_from(model, load_normalizer(stats)), int(model.num_timesteps), description
