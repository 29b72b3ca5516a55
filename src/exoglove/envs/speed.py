"""Side-by-side speed of the tracking environment, raw MuJoCo and MyoSuite's TrackEnv on one task.

The task is MyoSuite's ``MyoHandCylindermediumLift-v0`` (MyoDex reference, object_sim cylinder): the
only kind of scene MyoSuite's TrackEnv can load. All three run on the same compiled model, the same
seeded random actions and 75-step episodes with terminations off; measurements are interleaved in
rounds and the median is reported, because these machines are noisy.
"""

from __future__ import annotations

import contextlib
import functools
import os
import platform
import statistics
import sys
import threading
import time

import mujoco
import numpy as np

from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.vector import BatchedTrackingVecEnv, available_cores
from exoglove.references.importers.myodex import load_myodex
from exoglove.sim.assets import myodex_motions_dir
from exoglove.tasks.config import myodex_config

MYOSUITE_TASK = "MyoHandCylindermediumLift-v0"
MYODEX_MOTION = "MyoHand_cylindermedium_lift.npz"
EPISODE_STEPS = 75


def _myosuite_env():
    with contextlib.redirect_stdout(sys.stderr):  # MyoSuite prints its banner on stdout: keep --json output clean
        from myosuite.utils import gym as myosuite_gym

    return myosuite_gym.make(MYOSUITE_TASK, Termimate_obj_fail=False).unwrapped


def _our_env(model: mujoco.MjModel) -> TrackingEnv:
    config = myodex_config(episode_steps=EPISODE_STEPS, terminate_object_error_m=None,
                           terminate_wrist_object_m=None)
    return TrackingEnv(load_myodex(myodex_motions_dir() / MYODEX_MOTION), config, model=model)


def _time_env(env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for step, action in enumerate(actions, 1):
        env.step(action)
        if step % EPISODE_STEPS == 0:
            env.reset()
    return len(actions) / (time.perf_counter() - start)


#: What a raw episode starts from: the whole integration state (time, qpos, qvel, muscle activations, ...).
STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def task_episodes(env: TrackingEnv, actions: np.ndarray, episode_steps: int = EPISODE_STEPS) -> list[tuple[np.ndarray, np.ndarray]]:
    """The task's own episodes under ``actions`` (one row per control step), seeds 0, 1, ...: each one's
    initial state (``mj_getState``, :data:`STATE`) and the controls ``env.step`` applied, until
    ``episode_steps`` or until the task ended it — so that raw physics steps the states the task visits
    (the prior's random-phase starts put the hand on the can: 1.13× the cost of starting every episode
    at the first frame, measured in session 6)."""
    episodes, used, seed = [], 0, 0
    while used < len(actions):
        env.reset(seed=seed)
        seed += 1
        state = np.empty(mujoco.mj_stateSize(env.model, STATE))
        mujoco.mj_getState(env.model, env.data, state, STATE)
        controls = []
        for action in actions[used:used + episode_steps]:
            _, _, terminated, truncated, _ = env.step(action)
            controls.append(env.data.ctrl.copy())
            if terminated or truncated:
                break
        used += len(controls)
        episodes.append((state, np.array(controls)))
    env.reset(seed=0)
    return episodes


def _step_raw(model: mujoco.MjModel, datas: list[mujoco.MjData], episodes: list[tuple[np.ndarray, np.ndarray]],
              frame_skip: int) -> int:
    """Each episode of :func:`task_episodes` in each of ``datas``: its initial state, then per control step
    ``mj_step`` × ``frame_skip`` in each data in turn (as a vec env's thread steps its environments).
    Returns the control steps stepped (all datas)."""
    for state, controls in episodes:
        for data in datas:
            mujoco.mj_setState(model, data, state, STATE)
            mujoco.mj_forward(model, data)
        for ctrl in controls:
            for data in datas:
                data.ctrl[:] = ctrl
                mujoco.mj_step(model, data, nstep=frame_skip)
    return len(datas) * _control_steps(episodes)


def _control_steps(episodes: list[tuple[np.ndarray, np.ndarray]]) -> int:
    """Control steps of :func:`task_episodes`' episodes, all together."""
    return sum(len(controls) for _, controls in episodes)


def raw_physics_rate(env: TrackingEnv, episodes: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """Control steps per second of ``mj_step`` × frame_skip alone on one core, replaying ``env``'s own
    ``episodes`` (:func:`task_episodes`: its starts, its controls)."""
    data = mujoco.MjData(env.model)
    start = time.perf_counter()
    steps = _step_raw(env.model, [data], episodes, env.config.action.frame_skip)
    return steps / (time.perf_counter() - start)


def parallel_raw_physics_rate(env: TrackingEnv, episodes: list[tuple[np.ndarray, np.ndarray]], n_threads: int,
                              datas_per_thread: int = 1) -> float:
    """Control steps per second, all threads together, of :func:`raw_physics_rate`'s physics on
    ``n_threads`` threads at once, each stepping ``datas_per_thread`` ``MjData`` of its own in turn
    (``mj_step`` releases the GIL): ``n_threads`` = cores with one ``MjData`` each is what the machine's
    cores give raw physics when all are busy (shared caches and memory bandwidth, turbo, hyperthreads);
    more ``MjData`` per thread adds the cost of their cache misses, as a vec env's thread has."""
    model, frame_skip = env.model, env.config.action.frame_skip
    groups = [[mujoco.MjData(model) for _ in range(datas_per_thread)] for _ in range(n_threads)]
    start_line, failures = threading.Barrier(n_threads + 1), []

    def run(datas: list[mujoco.MjData]) -> None:
        start_line.wait()
        try:
            _step_raw(model, datas, episodes, frame_skip)
        except BaseException as error:  # re-raised in the calling thread: a failed thread is no rate
            failures.append(error)

    threads = [threading.Thread(target=run, args=(datas,)) for datas in groups]
    for thread in threads:
        thread.start()
    start_line.wait()
    start = time.perf_counter()
    for thread in threads:
        thread.join()
    elapsed_s = time.perf_counter() - start
    if failures:
        raise failures[0]
    return n_threads * datas_per_thread * _control_steps(episodes) / elapsed_s


def _time_vec(model: mujoco.MjModel, n_envs: int, n_threads: int, steps: int, seed: int) -> float:
    vec = BatchedTrackingVecEnv([functools.partial(_our_env, model)] * n_envs, n_threads=n_threads)
    vec.seed(seed)
    vec.reset()
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, n_envs, model.nu)).astype(np.float32)
    start = time.perf_counter()
    for action in actions:
        vec.step(action)
    rate = steps * n_envs / (time.perf_counter() - start)
    vec.close()
    return rate


def machine() -> dict:
    """The machine a benchmark ran on, and its load average (1, 5, 15 min) when it ends: these
    machines are shared, and a loaded one measures less."""
    cores = available_cores()
    return {"machine": f"{platform.processor() or platform.machine()}, {cores} cores, {platform.system()}",
            "load_average": [round(load, 2) for load in os.getloadavg()], "mujoco": mujoco.__version__}


def benchmark_env(steps: int = 600, rounds: int = 3, n_envs: int = 16, seed: int = 0) -> dict:
    """Measure env steps per second; returns the ``exoglove bench env --json`` object."""
    myosuite = _myosuite_env()
    model = myosuite.mj_model
    ours = _our_env(model)
    cores = available_cores()
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, model.nu)).astype(np.float32)
    samples: dict[str, list[float]] = {k: [] for k in ("raw", "env", "myosuite", "vec", "vec_1")}
    for _ in range(rounds):
        samples["raw"].append(raw_physics_rate(ours, task_episodes(ours, actions)))
        samples["env"].append(_time_env(ours, actions))
        samples["myosuite"].append(_time_env(myosuite, actions.astype(np.float64)))
        vec_steps = max(steps // n_envs, 20)
        samples["vec"].append(_time_vec(model, n_envs, cores, vec_steps, seed))
        samples["vec_1"].append(_time_vec(model, n_envs, 1, vec_steps, seed))
    median = {k: statistics.median(v) for k, v in samples.items()}
    return {
        "raw_env_steps_per_s": median["raw"],
        "env_steps_per_s": median["env"],
        "myosuite_steps_per_s": median["myosuite"],
        "vec_env_steps_per_s": median["vec"],
        "cores": cores,
        "vec_env_one_thread_steps_per_s": median["vec_1"],
        "env_cost_over_raw": median["raw"] / median["env"],
        "env_over_myosuite": median["env"] / median["myosuite"],
        "vec_over_one_thread": median["vec"] / median["vec_1"],
        "vec_over_env": median["vec"] / median["env"],
        "task": MYOSUITE_TASK,
        "n_envs": n_envs,
        "steps_per_round": steps,
        "rounds": rounds,
        **machine(),
    }
