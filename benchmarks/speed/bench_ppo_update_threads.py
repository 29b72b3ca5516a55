"""PPO's update (SB3 ``PPO.train``) on the residual task's rollout with 1 and 2 torch threads, interleaved.

    .venv/bin/python benchmarks/speed/bench_ppo_update_threads.py

Found (session 15, BENCHMARKS.md "Where PPO's time goes"): idle, 0.61 s per update with one thread, 0.57 s with two
(the networks, 256×128, are too small to split): the learner keeps ``torch_threads: 1``.
"""
import time

import numpy as np
import torch

from exoglove.sim.scene import PhysicsConfig
from exoglove.training.envs import make_vec_env, normalized
from exoglove.training.ppo import make_ppo
from exoglove.training.speed import task_setup

env_fns, config = task_setup("residual", 16, PhysicsConfig())
vec = normalized(make_vec_env(env_fns, 0))
model = make_ppo(vec, config, 0)
model.learn(config.steps_per_update)  # one rollout and one update: the buffer stays full
times = {1: [], 2: []}
for _ in range(4):
    for threads in times:
        torch.set_num_threads(threads)
        start = time.perf_counter()
        model.train()
        times[threads].append(time.perf_counter() - start)
for threads, values in times.items():
    print(f"{threads} torch threads: {np.median(values):.3f} s per update ({np.round(values, 3).tolist()})")
vec.close()
