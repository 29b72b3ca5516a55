"""Does beginning the control step's physics for CMC (``mj_step1``) and finishing it (``mj_step2``) beat an
``mj_forward`` before a full ``mj_step``? CPU time of one control step's physics (10 substeps) from one state of the
residual task, the two ways interleaved in blocks in one process (this machine's load moves single runs by 20–30%).

    .venv/bin/python benchmarks/speed/bench_feedforward_step.py

Found (session 14, BENCHMARKS.md "The test suite and the residual step"): median 2.74 → 2.45 ms (min 2.42 → 2.12).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from exoglove.envs.tracking import TrackingEnv
from exoglove.references.synthetic import synthesize
from exoglove.training.tasks import TASKS

BLOCKS, REPEATS = 10, 300


def main() -> None:
    env = TrackingEnv(synthesize("005_tomato_soup_can"), TASKS["residual"].tracking)
    env.reset(seed=0)
    for _ in range(40):  # into the grasp: contacts in the state
        env.step(np.zeros(45, np.float32))
    model, skip = env.model, env.config.action.frame_skip
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(model, env.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    data = mujoco.MjData(model)

    def forward_then_step():
        mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_forward(model, data)
        mujoco.mj_step(model, data, nstep=skip)

    def step1_step2_rest():
        mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_step1(model, data)
        mujoco.mj_step2(model, data)
        mujoco.mj_step(model, data, nstep=skip - 1)

    times = {"mj_forward + mj_step": [], "mj_step1 + mj_step2 + mj_step": []}
    for _ in range(BLOCKS):
        for name, run in zip(times, (forward_then_step, step1_step2_rest)):
            start = time.process_time()
            for _ in range(REPEATS):
                run()
            times[name].append((time.process_time() - start) / REPEATS * 1e3)
    for name, values in times.items():
        print(f"{name}: median {np.median(values):.3f} ms, min {min(values):.3f} ms per control step")


if __name__ == "__main__":
    main()
