"""A trained run's policy as a function: the deterministic action of its PPO model on its own
normalised observations (what evaluation, the glove stage and the report's videos play)."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecNormalize

from exoglove.envs.trials import Policy
from exoglove.training.runs import RunFolder


def load_normalizer(path: str | Path) -> VecNormalize:
    """The observation statistics saved with a policy (frozen: no further updates)."""
    with open(path, "rb") as handle:
        normalizer: VecNormalize = pickle.load(handle)
    normalizer.training = False
    return normalizer


def policy_from(model: BaseAlgorithm, normalizer: VecNormalize) -> Policy:
    """The deterministic action of ``model`` on normalised observations."""
    def act(observation: np.ndarray) -> np.ndarray:
        normalized = normalizer.normalize_obs(observation[None].astype(np.float32))
        return model.predict(normalized, deterministic=True)[0][0]
    return act


def load_run_policy(run_dir: str | Path, which: str = "final") -> tuple[Policy, int, str]:
    """The deterministic policy of a trained run with its normalisation, the environment steps it
    was trained for, and which policy it is (``which``: ``final``, ``latest`` or a checkpoint path)."""
    from stable_baselines3 import PPO

    model_file, stats, description = RunFolder(run_dir).policy_files(which)
    model = PPO.load(model_file, device="cpu")
    return policy_from(model, load_normalizer(stats)), int(model.num_timesteps), description
