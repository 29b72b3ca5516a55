"""Training throughput: PPO env steps/s including its updates, beside the vec env alone, same task."""

from __future__ import annotations

import platform
import tempfile
import time

import numpy as np

from exoglove.envs.tracking import prior_config
from exoglove.envs.vector import available_cores
from exoglove.references.synthetic import synthesize
from exoglove.training.envs import make_vec_env, normalized, tracking_env_fns
from exoglove.training.ppo import PPOConfig, make_ppo

OBJECT = "005_tomato_soup_can"


def _vec_env_rate(env_fns, steps: int, seed: int) -> float:
    vec = make_vec_env(env_fns, seed)
    vec.reset()
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps // vec.num_envs, vec.num_envs, 45)).astype(np.float32)
    start = time.perf_counter()
    for action in actions:
        vec.step(action)
    rate = len(actions) * vec.num_envs / (time.perf_counter() - start)
    vec.close()
    return rate


def _training_rate(env_fns, steps: int, seed: int, config: PPOConfig) -> float:
    vec = normalized(make_vec_env(env_fns, seed))
    model = make_ppo(vec, config, seed)
    with tempfile.TemporaryDirectory():
        start = time.perf_counter()
        model.learn(steps)
        rate = model.num_timesteps / (time.perf_counter() - start)
    vec.close()
    return rate


def benchmark_training(steps: int = 16384, n_envs: int = 16, rounds: int = 2, seed: int = 0) -> dict:
    """PPO (default hyperparameters) vs the bare vec env on the behaviour-prior task, interleaved."""
    env_fns = tracking_env_fns([synthesize(OBJECT)], prior_config(), n_envs)
    config = PPOConfig()
    vec_rates, train_rates = [], []
    for _ in range(rounds):
        vec_rates.append(_vec_env_rate(env_fns, steps, seed))
        train_rates.append(_training_rate(env_fns, steps, seed, config))
    vec_rate, train_rate = float(np.median(vec_rates)), float(np.median(train_rates))
    return {"vec_env_steps_per_s": vec_rate, "training_env_steps_per_s": train_rate,
            "training_over_vec_env": train_rate / vec_rate, "n_envs": n_envs, "steps": steps,
            "rounds": rounds, "cores": available_cores(), "batch_size": config.batch_size,
            "n_epochs": config.n_epochs, "steps_per_update": config.steps_per_update,
            "machine": f"{platform.processor() or platform.machine()}, {available_cores()} cores"}
