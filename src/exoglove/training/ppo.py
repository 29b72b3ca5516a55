"""PPO on Stable-Baselines3 with the MyoDex / TCDM hyperparameters as named defaults."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from typing import TYPE_CHECKING

from exoglove.errors import UserError

if TYPE_CHECKING:  # torch and SB3 load only when a learner is built
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters; defaults are TCDM's ``experiments/agent/ppo.yaml`` (MyoSuite's SB3 set-up agrees)."""

    gamma: float = 0.95
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE λ."""
    learning_rate: float = 1e-5
    """Adam learning rate."""
    ent_coef: float = 0.001
    """Entropy coefficient."""
    vf_coef: float = 0.5
    """Value-loss coefficient."""
    clip_range: float = 0.2
    """PPO clip range."""
    steps_per_update: int = 4096
    """Environment steps collected per update, across all environments."""
    batch_size: int = 256
    """Minibatch size."""
    n_epochs: int = 5
    """Passes over each update's data."""
    net_arch: tuple[int, ...] = (256, 128)
    """Hidden layers of both the policy and the value network."""
    log_std_init: float = -1.6
    """Initial log standard deviation of the Gaussian policy."""
    max_grad_norm: float = 0.5
    """Gradient clipping (SB3's default; TCDM does not set one)."""
    torch_threads: int = 1
    """Torch threads (the physics has the cores while collecting)."""

    def __post_init__(self):
        for label in ("learning_rate", "clip_range", "max_grad_norm"):
            if not getattr(self, label) > 0:
                raise UserError(f"{label} must be > 0, got {getattr(self, label)}")
        for label in ("gamma", "gae_lambda"):
            if not 0 <= getattr(self, label) <= 1:
                raise UserError(f"{label} must be in [0, 1], got {getattr(self, label)}")
        for label in ("steps_per_update", "batch_size", "n_epochs", "torch_threads"):
            if getattr(self, label) < 1:
                raise UserError(f"{label} must be >= 1, got {getattr(self, label)}")
        if not self.net_arch or min(self.net_arch) < 1:
            raise UserError(f"net_arch must list layer sizes >= 1, got {self.net_arch}")
        if self.ent_coef < 0 or self.vf_coef < 0:
            raise UserError(f"ent_coef and vf_coef must be >= 0, got {self.ent_coef}, {self.vf_coef}")

    def n_steps(self, n_envs: int) -> int:
        """Steps per environment per update."""
        if self.steps_per_update % n_envs:
            raise UserError(f"steps_per_update ({self.steps_per_update}) must be a multiple of n_envs ({n_envs})")
        return self.steps_per_update // n_envs


def make_ppo(env: VecEnv, config: PPOConfig, seed: int, tensorboard_dir: Path | None = None) -> PPO:
    """A new PPO learner on ``env`` with ``config``."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(config.torch_threads)
    return PPO(
        "MlpPolicy", env, learning_rate=config.learning_rate, n_steps=config.n_steps(env.num_envs),
        batch_size=config.batch_size, n_epochs=config.n_epochs, gamma=config.gamma,
        gae_lambda=config.gae_lambda, clip_range=config.clip_range, ent_coef=config.ent_coef,
        vf_coef=config.vf_coef, max_grad_norm=config.max_grad_norm, seed=seed, device="cpu",
        tensorboard_log=str(tensorboard_dir) if tensorboard_dir else None,
        policy_kwargs={"net_arch": {"pi": list(config.net_arch), "vf": list(config.net_arch)},
                       "log_std_init": config.log_std_init},
    )
