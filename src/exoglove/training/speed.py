"""Training throughput: PPO env steps/s including its updates, beside the vec env alone and raw physics
on one core, same task; the ratios are to ``cores`` × raw physics (what perfect scaling would give) and to
raw physics on every core at once (what this machine's cores give: the ceiling).

Tasks (:data:`BENCH_TASKS`): ``prior`` (the behaviour-prior task on the synthetic tomato can: the plain muscles),
``residual`` (the method: CMC feed-forward, positioner mount, grip contacts, on the same reference) and ``glove``
(the glove on the sarcopenic hand, the committed tomato-can hand :data:`GLOVE_HAND` frozen, on its shipped reference),
each with its own learner."""

from __future__ import annotations

import dataclasses
import tempfile
import threading
import time

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper

from exoglove.envs.speed import EPISODE_STEPS, machine, parallel_raw_physics_rate, raw_physics_rate, task_episodes
from exoglove.envs.vector import available_cores
from exoglove.errors import UserError
from exoglove.references.synthetic import synthesize
from exoglove.sim.scene import PhysicsConfig
from exoglove.tasks.config import prior_config
from exoglove.training.envs import make_vec_env, normalized, tracking_env_fns
from exoglove.training.ppo import PPOConfig, make_ppo
from exoglove.training.tasks import TASKS, GloveTask, glove_run_settings

OBJECT = "005_tomato_soup_can"
RAW_STEPS = 600
"""Control steps of the raw-physics measurement per round."""
#: What ``exoglove bench train --task`` measures.
BENCH_TASKS = ("prior", "residual", "glove")
#: The frozen hand of the ``glove`` task (a committed model, run from the repository root).
GLOVE_HAND = "models/manipulation/005_tomato_soup_can/005_tomato_soup_can-20200709_142853"


def task_setup(task: str, n_envs: int, physics: PhysicsConfig) -> tuple[list, PPOConfig]:
    """The environment builders and learner of a benchmark task."""
    if task == "prior":
        return tracking_env_fns([synthesize(OBJECT)], prior_config(physics=physics), n_envs), PPOConfig()
    if task == "residual":
        tracking = TASKS["residual"].tracking.with_fields(physics=physics)
        return tracking_env_fns([synthesize(OBJECT)], tracking, n_envs), TASKS["residual"].settings.ppo
    if task != "glove":
        raise UserError(f"unknown benchmark task {task!r}; give one of {', '.join(BENCH_TASKS)}")
    from exoglove.sim.impairment import SARCOPENIA
    from exoglove.training.runs import RunFolder
    from exoglove.training.stages import STAGES

    hand = RunFolder(GLOVE_HAND).load_config()
    glove = glove_run_settings(hand.task, GloveTask())
    config = STAGES["glove"].run_config(hand.references, 1, dataclasses.replace(glove.settings, n_envs=n_envs),
                                        glove.tracking(hand.tracking).with_fields(physics=physics),
                                        hand_run=GLOVE_HAND, impairment=SARCOPENIA, glove=glove.glove)
    env_fns, _ = STAGES["glove"].setup(config)  # the glove stage's own environments
    return env_fns, glove.settings.ppo


def random_actions(shape: tuple[int, ...], seed: int) -> np.ndarray:
    """Uniform actions in [-1, 1] of ``shape`` (float32), drawn from ``seed``."""
    return np.random.default_rng(seed).uniform(-1, 1, shape).astype(np.float32)


def _raw_rates(env_fns, seed: int, cores: int) -> tuple[float, float, float, float]:
    """Raw physics env steps/s: one ``MjData`` on one core; one per core on every core at once; the
    vec env's layout (``len(env_fns) / cores`` ``MjData`` per core) on every core at once; and the
    process CPU ms per env step of the second."""
    env = env_fns[0]()
    actions = random_actions((RAW_STEPS, env.action_space.shape[0]), seed)
    per_thread = max(len(env_fns) // cores, 1)
    episodes = task_episodes(env, actions)
    one = raw_physics_rate(env, episodes)
    cpu_s = time.process_time()
    parallel = parallel_raw_physics_rate(env, episodes, cores)
    cpu_ms = 1e3 * (time.process_time() - cpu_s) / (cores * RAW_STEPS)
    layout = parallel_raw_physics_rate(env, task_episodes(env, actions[:max(RAW_STEPS // per_thread, EPISODE_STEPS)]),
                                       cores, per_thread)
    return one, parallel, layout, cpu_ms


class _Clock:
    """Wall-clock, this thread's and the whole process's CPU time over a block."""

    def __enter__(self):
        self._start = time.perf_counter(), time.thread_time(), time.process_time()
        return self

    def __exit__(self, *_):
        now = time.perf_counter(), time.thread_time(), time.process_time()
        self.wall_s, self.main_thread_cpu_s, self.process_cpu_s = (b - a for a, b in zip(self._start, now))

    def per_env_step(self, env_steps: int) -> tuple[float, float, float]:
        """(env steps/s, main-thread CPU ms and process CPU ms per env step)."""
        return (env_steps / self.wall_s, 1e3 * self.main_thread_cpu_s / env_steps, 1e3 * self.process_cpu_s / env_steps)


def _vec_env_rate(env_fns, steps: int, seed: int) -> tuple[float, float, float]:
    vec = make_vec_env(env_fns, seed)
    vec.reset()
    actions = random_actions((steps // vec.num_envs, vec.num_envs, vec.action_space.shape[0]), seed)
    with _Clock() as clock:
        for action in actions:
            vec.step(action)
    vec.close()
    return clock.per_env_step(len(actions) * vec.num_envs)


class _TimedVecEnv(VecEnvWrapper):
    """A vec env whose steps are timed: wall clock and the main thread's CPU inside ``step_wait``."""

    def __init__(self, venv):
        super().__init__(venv)
        self.wall_s = self.main_thread_cpu_s = 0.0

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        wall, cpu = time.perf_counter(), time.thread_time()
        result = self.venv.step_wait()
        self.wall_s += time.perf_counter() - wall
        self.main_thread_cpu_s += time.thread_time() - cpu
        return result


def _time_env_methods(vec) -> dict[str, float]:
    """Accumulate the CPU time (of whichever thread runs them) of every environment's ``apply_action``
    (``mj_step1``, the CMC feed-forward's solve, the controls) and ``advance_physics``; returns the running totals
    (s)."""
    totals, lock = {"apply_action": 0.0, "advance_physics": 0.0}, threading.Lock()
    for env in vec.tracking_envs:
        for name in totals:
            def timed(*args, method=getattr(env, name), name=name):
                start = time.thread_time()
                result = method(*args)
                with lock:
                    totals[name] += time.thread_time() - start
                return result
            setattr(env, name, timed)
    return totals


class _RolloutClock(BaseCallback):
    """Wall clock spent collecting rollouts (the rest of ``learn`` is PPO's updates)."""

    def __init__(self):
        super().__init__()
        self.rollout_s, self._start = 0.0, 0.0

    def _on_rollout_start(self) -> None:
        self._start = time.perf_counter()

    def _on_rollout_end(self) -> None:
        self.rollout_s += time.perf_counter() - self._start

    def _on_step(self) -> bool:
        return True


#: The per-env-step split of PPO's time (ms), in :func:`benchmark_training`'s result as ``split_ms_per_env_step``.
SPLIT_FIELDS = ("physics_cpu", "actions_and_cmc_cpu", "vec_main_thread_cpu", "vec_step_wall", "policy_and_rollout_wall",
                "ppo_update_wall")


def _training_rate(env_fns, steps: int, seed: int, config: PPOConfig) -> tuple[tuple[float, float, float], list[float]]:
    """PPO's (env steps/s, main-thread and process CPU ms per env step), and where its time went per env step (ms,
    :data:`SPLIT_FIELDS`): the physics and the actions (with the CMC solve) in CPU time of the threads that ran them,
    the main thread's CPU inside the vec env's step (the task half, a glove's frozen hand), the vec env's step in wall
    clock, the rest of collecting (policy inference, buffers) and the updates."""
    timed = _TimedVecEnv(make_vec_env(env_fns, seed))
    methods = _time_env_methods(timed.unwrapped)
    vec = normalized(timed)
    model = make_ppo(vec, config, seed)
    rollouts = _RolloutClock()
    with tempfile.TemporaryDirectory(), _Clock() as clock:
        model.learn(steps, callback=rollouts)
    vec.close()
    n = model.num_timesteps
    split = [methods["advance_physics"], methods["apply_action"], timed.main_thread_cpu_s, timed.wall_s,
             rollouts.rollout_s - timed.wall_s, clock.wall_s - rollouts.rollout_s]
    return clock.per_env_step(n), [1e3 * value / n for value in split]


def benchmark_training(steps: int = 16384, n_envs: int = 16, rounds: int = 2, seed: int = 0,
                       physics: PhysicsConfig = PhysicsConfig(), task: str = "prior") -> dict:
    """Raw physics on one core, the bare vec env and PPO (the task's learner) on ``task``
    (:data:`BENCH_TASKS`) with ``physics``'s options, interleaved in ``rounds``; medians. Returns the
    ``exoglove bench train --json`` object."""
    env_fns, config = task_setup(task, n_envs, physics)
    cores = available_cores()
    samples: dict[str, list] = {"raw": [], "vec": [], "training": [], "split": []}
    for _ in range(rounds):
        samples["raw"].append(_raw_rates(env_fns, seed, cores))
        samples["vec"].append(_vec_env_rate(env_fns, steps, seed))
        rate, split = _training_rate(env_fns, steps, seed, config)
        samples["training"].append(rate)
        samples["split"].append(split)
    raw, raw_parallel, raw_layout, raw_parallel_cpu_ms = np.median(samples["raw"], axis=0).tolist()
    (vec, vec_main_ms, vec_cpu_ms), (training, training_main_ms, training_cpu_ms) = (
        np.median(samples[key], axis=0).tolist() for key in ("vec", "training"))
    return {"raw_env_steps_per_s": raw, "cores": cores, "vec_env_steps_per_s": vec,
            "training_env_steps_per_s": training, "vec_env_ratio": vec / (cores * raw),
            "training_ratio": training / (cores * raw), "training_over_vec_env": training / vec,
            # the ceiling: raw physics on every core at once, one MjData each (and in the vec env's layout)
            "raw_parallel_env_steps_per_s": raw_parallel, "raw_parallel_scaling": raw_parallel / (cores * raw),
            "raw_parallel_vec_layout_env_steps_per_s": raw_layout,
            "raw_parallel_cpu_ms_per_env_step": raw_parallel_cpu_ms,
            "vec_env_parallel_ratio": vec / raw_parallel, "training_parallel_ratio": training / raw_parallel,
            # CPU per env step: the main thread's part cannot overlap the physics threads (a loaded
            # machine inflates wall-clock rates more than these)
            "vec_env_main_thread_cpu_ms_per_env_step": vec_main_ms,
            "vec_env_cpu_ms_per_env_step": vec_cpu_ms, "training_main_thread_cpu_ms_per_env_step": training_main_ms,
            "training_cpu_ms_per_env_step": training_cpu_ms,
            # where PPO's time went, per env step (ms; CPU of the threads that ran each part, or wall clock)
            "split_ms_per_env_step": dict(zip(SPLIT_FIELDS, np.median(samples["split"], axis=0).tolist())),
            "task": task, "n_envs": n_envs, "steps": steps, "rounds": rounds, "batch_size": config.batch_size,
            "n_epochs": config.n_epochs, "steps_per_update": config.steps_per_update,
            "physics": dataclasses.asdict(physics), **machine()}
