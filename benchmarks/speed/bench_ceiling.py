"""The hardware ceiling of the vec env: raw physics on every core at once, and its cost per ``MjData``.

    .venv/bin/python benchmarks/speed/bench_ceiling.py [--rounds 3] [--steps 600] [--datas 1 2 8]

Raw physics is ``mj_step`` × frame_skip of the ``exoglove bench train`` task (behaviour prior, synthetic
tomato can, 16 environments' worth of random actions; :func:`exoglove.envs.speed.parallel_raw_physics_rate`)
measured as
- ``threads T x datas D``: T threads at once, each stepping D ``MjData`` of its own in turn (what one of
  the vec env's threads does with D environments), env steps/s of all together;
- ``processes P``: P processes at once, one ``MjData`` each (no shared interpreter at all).
Rounds interleave every variant; medians. Prints one JSON object: the rates, each one's scaling
``rate / (threads × one thread with one MjData)``, and the CPU it got (``cpu_per_wall``: CPU seconds per
wall second, 2.0 = both cores; on a shared machine, below 2 means the other jobs held a core, and
``env_steps_per_cpu_s`` is then the cost per env step that the cores' scaling is read from).
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import resource
import statistics
import time

import numpy as np
import tyro

from exoglove.envs.speed import EPISODE_STEPS, machine, parallel_raw_physics_rate, raw_physics_rate, task_episodes
from exoglove.references.synthetic import synthesize
from exoglove.tasks.config import prior_config
from exoglove.training.envs import tracking_env_fns

OBJECT = "005_tomato_soup_can"


@dataclasses.dataclass(frozen=True)
class Args:
    rounds: int = 3
    """Rounds, each measuring every variant."""
    steps: int = 600
    """Control steps per thread with one MjData."""
    datas: tuple[int, ...] = (1, 2, 8)
    """MjData per thread."""


def _env():
    return tracking_env_fns([synthesize(OBJECT)], prior_config(), 1)[0]()


def _actions(steps: int, nu: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (steps, nu)).astype(np.float32)


def _process_rate(start_line, steps: int, results) -> None:
    env = _env()
    episodes = task_episodes(env, _actions(steps, env.action_space.shape[0]))
    start_line.wait()
    results.put(raw_physics_rate(env, episodes))


def processes_rate(n: int, steps: int) -> float:
    """Env steps/s of ``n`` processes stepping raw physics at once (sum of their rates)."""
    context = multiprocessing.get_context("fork")
    start_line, results = context.Barrier(n), context.Queue()
    workers = [context.Process(target=_process_rate, args=(start_line, steps, results)) for _ in range(n)]
    for worker in workers:
        worker.start()
    rates = [results.get() for _ in workers]
    for worker in workers:
        worker.join()
    return float(sum(rates))


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _timed(measure) -> tuple[float, float]:
    """(``measure()``'s rate, CPU seconds per wall second of this process and its children meanwhile)."""
    cpu, wall = time.process_time() + _children_cpu_s(), time.perf_counter()
    rate = measure()
    return rate, (time.process_time() + _children_cpu_s() - cpu) / (time.perf_counter() - wall)


def main(args: Args) -> None:
    env = _env()
    actions = _actions(args.steps, env.action_space.shape[0])
    variants = {f"threads {t} x datas {d}": (t, d) for t in (1, 2) for d in args.datas}
    samples: dict[str, list[float]] = {name: [] for name in [*variants, "processes 1", "processes 2"]}
    cpu: dict[str, list[float]] = {name: [] for name in samples}
    episodes = {datas: task_episodes(env, actions[:max(args.steps // datas, EPISODE_STEPS)]) for datas in args.datas}
    raw_physics_rate(env, episodes[args.datas[0]])  # warm-up: the first run in a process is slower
    for _ in range(args.rounds):
        for name, (threads, datas) in variants.items():
            rate, used = _timed(lambda: parallel_raw_physics_rate(env, episodes[datas], threads, datas))
            samples[name].append(rate)
            cpu[name].append(used)
        for n in (1, 2):
            rate, used = _timed(lambda: processes_rate(n, args.steps))
            samples[f"processes {n}"].append(rate)
            cpu[f"processes {n}"].append(used)
    rates = {name: statistics.median(values) for name, values in samples.items()}
    one = rates["threads 1 x datas 1"]
    scaling = {name: rate / ((variants[name][0] if name in variants else int(name.split()[1])) * one)
               for name, rate in rates.items()}
    cpu_per_wall = {name: statistics.median(values) for name, values in cpu.items()}
    per_cpu_s = {name: statistics.median(r / c for r, c in zip(samples[name], cpu[name])) for name in samples}
    print(json.dumps({"env_steps_per_s": rates, "scaling": scaling, "cpu_per_wall": cpu_per_wall,
                      "env_steps_per_cpu_s": per_cpu_s, "samples": samples, "rounds": args.rounds,
                      "steps": args.steps, **machine()}))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
