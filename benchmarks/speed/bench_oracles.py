"""Cost of the contact settings and of computed muscle control, side by side on one reference.

    .venv/bin/python benchmarks/speed/bench_oracles.py REF.npz [--rounds 3]

Prints, as medians over interleaved rounds: the wall-clock of one torque-PD oracle run with MyoSuite's
contacts and with ``grip`` contacts (the same Python work around different physics) and their ratio,
and the time of one computed-muscle-control solve per control step (the static optimisation alone).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import mujoco
import numpy as np
import tyro

from exoglove.envs.oracles import torque_pd
from exoglove.envs.tracking import TrackingEnv
from exoglove.references.motion import ReferenceMotion
from exoglove.tasks.cmc import ComputedMuscleControl
from exoglove.tasks.config import TrackingConfig, task_scene


@dataclasses.dataclass(frozen=True)
class Args:
    reference: tyro.conf.Positional[Path]
    """Reference npz file."""
    rounds: int = 3
    """Interleaved rounds (medians over them)."""


def _oracle_seconds(reference: ReferenceMotion, contact: str) -> float:
    start = time.perf_counter()
    torque_pd(reference, config=TrackingConfig().with_fields(contact=contact))
    return time.perf_counter() - start


def _cmc_solve_ms(reference: ReferenceMotion) -> float:
    """Median time of one CMC solve over the reference's steps, the hand placed on each reference state."""
    env = TrackingEnv(reference)
    model = task_scene(reference.object_name, env.config)
    control, data, times = ComputedMuscleControl(model, control_dt_s=env.dt), env.data, []
    for step in range(env.schedule.steps - 1):
        env.set_reference_state(step)
        velocity = (env.schedule.hand_qpos[step + 1] - env.schedule.hand_qpos[step]) / env.dt
        mujoco.mj_forward(model, data)
        start = time.perf_counter()
        control.excitations(data, env.schedule.hand_qpos[step + 1], velocity)
        times.append(time.perf_counter() - start)
    return 1000 * float(np.median(times))


def main(args: Args) -> None:
    reference = ReferenceMotion.load(args.reference)
    seconds = {"myodm": [], "grip": []}
    for _ in range(args.rounds):
        for contact in seconds:
            seconds[contact].append(_oracle_seconds(reference, contact))
    medians = {contact: float(np.median(values)) for contact, values in seconds.items()}
    print(json.dumps({"torque_pd_s": medians, "grip_over_myodm": medians["grip"] / medians["myodm"],
                      "cmc_solve_ms": _cmc_solve_ms(reference)}))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
