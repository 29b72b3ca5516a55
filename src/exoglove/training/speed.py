"""Training throughput: PPO env steps/s including its updates, beside the vec env alone and raw physics
on one core, same task; the ratios are to ``cores`` × raw physics (what perfect scaling would give)."""

from __future__ import annotations

import tempfile
import time

import numpy as np

from exoglove.envs.speed import machine, raw_physics_rate
from exoglove.envs.tracking import prior_config
from exoglove.envs.vector import available_cores
from exoglove.references.synthetic import synthesize
from exoglove.training.envs import make_vec_env, normalized, tracking_env_fns
from exoglove.training.ppo import PPOConfig, make_ppo

OBJECT = "005_tomato_soup_can"
RAW_STEPS = 600
"""Control steps of the raw-physics measurement per round."""


def _random_actions(shape: tuple[int, ...], seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, shape).astype(np.float32)


def _raw_rate(env_fns, seed: int) -> float:
    env = env_fns[0]()
    return raw_physics_rate(env, _random_actions((RAW_STEPS, env.action_space.shape[0]), seed))


def _vec_env_rate(env_fns, steps: int, seed: int) -> float:
    vec = make_vec_env(env_fns, seed)
    vec.reset()
    actions = _random_actions((steps // vec.num_envs, vec.num_envs, vec.action_space.shape[0]), seed)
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
    """Raw physics on one core, the bare vec env and PPO (default hyperparameters) on the
    behaviour-prior task, interleaved in ``rounds``; medians. Returns the ``exoglove bench train
    --json`` object."""
    env_fns = tracking_env_fns([synthesize(OBJECT)], prior_config(), n_envs)
    config, cores = PPOConfig(), available_cores()
    samples: dict[str, list[float]] = {"raw": [], "vec": [], "training": []}
    for _ in range(rounds):
        samples["raw"].append(_raw_rate(env_fns, seed))
        samples["vec"].append(_vec_env_rate(env_fns, steps, seed))
        samples["training"].append(_training_rate(env_fns, steps, seed, config))
    raw, vec, training = (float(np.median(samples[key])) for key in ("raw", "vec", "training"))
    return {"raw_env_steps_per_s": raw, "cores": cores, "vec_env_steps_per_s": vec,
            "training_env_steps_per_s": training, "vec_env_ratio": vec / (cores * raw),
            "training_ratio": training / (cores * raw), "training_over_vec_env": training / vec,
            "n_envs": n_envs, "steps": steps, "rounds": rounds, "batch_size": config.batch_size,
            "n_epochs": config.n_epochs, "steps_per_update": config.steps_per_update, **machine()}
