"""What one ``mj_step`` costs inside the vec env, beside raw physics, on ``exoglove bench train``'s task.

    .venv/bin/python benchmarks/speed/bench_vec_physics.py [--threads 1 2] [--steps 256]

The bench's vec env (16 environments, behaviour prior, synthetic tomato can) steps random actions with
``n_threads`` physics threads while MuJoCo's step timer (a C clock, see ``profile_physics.py``) measures
every ``mj_step`` in every environment's ``MjData``; then ``raw_physics_rate``'s loop (one ``MjData``,
replaying the task's own episodes: seeded random-phase starts, the task's controls) does the same.
Prints one JSON object per thread count: µs per ``mj_step`` (and its kinematics, collision and solver
parts), contacts per step, the vec env's wall and CPU ms per env step, and the raw loop's µs per step
and contacts. Between 1 thread and raw: the task's states under other random actions (until session 6
raw started every episode at the first frame: 1.13× cheaper); between 2 threads and 1, running beside
the main thread and each other.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import tyro

from exoglove.envs import speed
from exoglove.references.synthetic import synthesize
from exoglove.tasks.config import prior_config
from exoglove.training.envs import make_vec_env, tracking_env_fns
from exoglove.training.speed import RAW_STEPS, random_actions

TIMERS = {"step": mujoco.mjtTimer.mjTIMER_STEP, "kinematics": mujoco.mjtTimer.mjTIMER_POS_KINEMATICS,
          "collision": mujoco.mjtTimer.mjTIMER_POS_COLLISION, "solver": mujoco.mjtTimer.mjTIMER_CONSTRAINT}


@dataclasses.dataclass(frozen=True)
class Args:
    threads: tuple[int, ...] = (1, 2)
    """Physics thread counts, one JSON line each."""
    steps: int = 256
    """Vec env steps (of 16 environments)."""


def _take(data: mujoco.MjData, totals: dict) -> None:
    """Add ``data``'s timers to ``totals`` and zero them (resets would clear them)."""
    totals["steps"] += data.timer[mujoco.mjtTimer.mjTIMER_STEP].number
    for name, timer in TIMERS.items():
        totals[name] += data.timer[timer].duration
    for timer in range(mujoco.mjtTimer.mjNTIMER):
        data.timer[timer].duration, data.timer[timer].number = 0.0, 0


def _per_step_us(totals: dict) -> dict:
    return {name: 1e6 * totals[name] / totals["steps"] for name in TIMERS}


def vec_physics(env_fns, n_threads: int, steps: int) -> dict:
    vec = make_vec_env(env_fns, 0, n_threads=n_threads)
    vec.reset()
    envs = vec.venv.tracking_envs
    actions = random_actions((steps, len(envs), 45), 0)
    totals, contacts = dict.fromkeys(["steps", *TIMERS], 0.0), []
    for env in envs:
        _take(env.data, dict(totals))
    wall, cpu = time.perf_counter(), time.process_time()
    for action in actions:
        vec.step(action)
        for env in envs:
            _take(env.data, totals)
            contacts.append(env.data.ncon)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    vec.close()
    env_steps = steps * len(envs)
    return {"n_threads": n_threads, "us_per_mj_step": _per_step_us(totals), "contacts_per_step": float(np.mean(contacts)),
            "wall_ms_per_env_step": 1e3 * wall / env_steps, "cpu_ms_per_env_step": 1e3 * cpu / env_steps}


def raw_physics(env) -> dict:
    episodes = speed.task_episodes(env, random_actions((RAW_STEPS, 45), 0))
    data = mujoco.MjData(env.model)
    totals, contacts = dict.fromkeys(["steps", *TIMERS], 0.0), []
    for state, controls in episodes:  # raw_physics_rate's loop (speed._step_raw), timers read each step
        mujoco.mj_setState(env.model, data, state, speed.STATE)
        mujoco.mj_forward(env.model, data)
        for ctrl in controls:
            data.ctrl[:] = ctrl
            mujoco.mj_step(env.model, data, nstep=env.config.action.frame_skip)
            _take(data, totals)
            contacts.append(data.ncon)
    return {"us_per_mj_step": _per_step_us(totals), "contacts_per_step": float(np.mean(contacts))}


def main(args: Args) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    from profile_physics import set_clock

    env_fns = tracking_env_fns([synthesize("005_tomato_soup_can")], prior_config(), 16)
    with tempfile.TemporaryDirectory() as folder:
        clock = set_clock(Path(folder))
        for n_threads in args.threads:
            print(json.dumps({**vec_physics(env_fns, n_threads, args.steps), "raw": raw_physics(env_fns[0]()),
                              "clock": clock, **speed.machine()}), flush=True)
    mujoco.set_mjcb_time(None)


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
