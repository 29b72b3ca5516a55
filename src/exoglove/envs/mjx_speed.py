"""``exoglove bench env --backend mjx``: the MJX task's throughput and compile time on the JAX device,
and its parity with the CPU env.

Parity: the same actions from the tomato can's synthetic reference state on the MJX task in float64
and on the CPU env (zero actions, and small random ones: see :func:`parity`); the largest differences. The
throughput runs in JAX's default precision (float32), batched with ``jax.vmap``: ``env_steps_per_s`` is
control steps (``frame_skip`` physics steps each) over all environments per second after compilation;
``compile_s`` is the time to compile the batched step (and ``reset_s`` to compile and run the reset).
"""

from __future__ import annotations

import platform
import time
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path

import numpy as np

from exoglove.tasks.config import TrackingConfig

OBJECT = "005_tomato_soup_can"
#: Largest action magnitude of the parity rollout (random actions of full range clench the fingers
#: into many finger–finger contacts, where MJX's and C's contact sets differ most).
PARITY_ACTION = 0.3


def _reference(path: Path | None):
    from exoglove.references.motion import ReferenceMotion
    from exoglove.references.synthetic import synthesize

    return ReferenceMotion.load(path) if path is not None else synthesize(OBJECT)


def parity(steps: int, seed: int = 0, config: TrackingConfig = TrackingConfig().with_fields(collision="mjx"),
           reference: Path | None = None) -> dict:
    """Largest absolute differences between the MJX task (float64) and the CPU env over ``steps``
    control steps from the reference state, for three action sequences played side by side: zero
    actions (the arm follows the reference, muscles at rest: ``parity_max_abs_qpos``, ``…_obs``,
    ``…_reward``) and seeded random actions uniform in ±0.1 and ±:data:`PARITY_ACTION`
    (``parity_max_abs_qpos_actions``: one value each)."""
    import dataclasses

    import jax

    from exoglove.envs.mjx_tracking import MjxTrackingEnv, cpu_rollout, rollout

    config = config.with_fields(episode_steps=steps)
    with jax.enable_x64(True):
        env = MjxTrackingEnv(_reference(reference), config)
        actions = np.random.default_rng(seed).uniform(-PARITY_ACTION, PARITY_ACTION, (steps, 3, env.action_size))
        actions[:, 0] = 0.0
        actions[:, 1] /= 3.0
        mjx_record = rollout(env, actions, seed)
    cpu_record = cpu_rollout(env.cpu_env, actions, seed)
    error = {name: np.abs(mjx_record[name] - cpu_record[name]) for name in ("qpos", "obs", "reward")}
    return {"parity_max_abs_qpos": float(error["qpos"][:, 0].max()), "parity_max_abs_obs": float(error["obs"][:, 0].max()),
            "parity_max_abs_reward": float(error["reward"][:, 0].max()),
            "parity_max_abs_qpos_actions": {"0.1": float(error["qpos"][:, 1].max()),
                                            str(PARITY_ACTION): float(error["qpos"][:, 2].max())},
            "parity_steps": steps}


def throughput(batch_size: int, steps: int, seed: int = 0, config: TrackingConfig = TrackingConfig().with_fields(collision="mjx"),
               reference: Path | None = None) -> dict:
    """Env steps/s of the batched MJX task at ``batch_size`` over ``steps`` control steps."""
    import jax

    from exoglove.envs.mjx_tracking import MjxTrackingEnv

    env = MjxTrackingEnv(_reference(reference), config)
    start = time.perf_counter()
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(seed), batch_size))
    jax.block_until_ready(state)
    reset_s = time.perf_counter() - start
    actions = jax.numpy.asarray(np.random.default_rng(seed).uniform(-1, 1, (batch_size, env.action_size)),
                                dtype=state.obs.dtype)
    start = time.perf_counter()
    step = jax.jit(jax.vmap(env.step)).lower(state, actions).compile()
    compile_s = time.perf_counter() - start
    state = jax.block_until_ready(step(state, actions))  # the first call also moves the executable in place
    start = time.perf_counter()
    for _ in range(steps):
        state = step(state, actions)
    jax.block_until_ready(state)
    elapsed_s = time.perf_counter() - start
    return {"batch_size": batch_size, "env_steps_per_s": batch_size * steps / elapsed_s,
            "physics_steps_per_s": batch_size * steps * config.action.frame_skip / elapsed_s,
            "compile_s": compile_s, "reset_s": reset_s, "steps": steps,
            "diverged": int(np.asarray(state.metrics["physics_diverged"]).sum())}


def benchmark_mjx(batch_sizes: Sequence[int] = (8,), steps: int = 5, parity_steps: int = 5, seed: int = 0,
                  reference: Path | None = None) -> dict:
    """Device, parity with the CPU env, and throughput at each of ``batch_sizes``, on ``reference``
    (default: the tomato can's synthetic reference)."""
    import jax

    result = {"backend": "mjx", "device": str(jax.devices()[0]), "platform": jax.default_backend(),
              "versions": {name: metadata.version(name) for name in ("jax", "mujoco", "mujoco-mjx")},
              "machine": platform.processor() or platform.machine(),
              "reference": str(reference) if reference else f"synthetic {OBJECT}",
              "frame_skip": TrackingConfig().action.frame_skip}
    result.update(parity(parity_steps, seed, reference=reference))
    result["throughput"] = [throughput(batch, steps, seed, reference=reference) for batch in batch_sizes]
    return result
