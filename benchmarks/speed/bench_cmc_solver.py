"""CMC's per-step QP: daqp (what ``exoglove.tasks.cmc`` uses) against scipy's BVLS on the same problems.

    .venv/bin/python benchmarks/speed/bench_cmc_solver.py REF.npz [--steps 100]

Runs the residual task's feed-forward (action 0, positioner mount, grip contacts) for ``--steps``
control steps, records each step's box-constrained QP ``min ½ aᵀHa + fᵀa, low ≤ a ≤ high``, then
solves all of them with daqp and with ``scipy.optimize.lsq_linear(method="bvls")`` (as least squares
‖Lᵀa + L⁻¹f‖², H = LLᵀ) and prints the median time per solve of each and the largest difference.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import daqp
import numpy as np
from scipy.linalg import cholesky, solve_triangular
import tyro
from scipy.optimize import lsq_linear

from exoglove.envs.tracking import TrackingEnv
from exoglove.references.motion import ReferenceMotion
from exoglove.tasks import cmc
from exoglove.tasks.config import TrackingConfig


@dataclasses.dataclass(frozen=True)
class Args:
    reference: tyro.conf.Positional[Path]
    """Reference npz file."""
    steps: int = 100
    """Control steps whose QPs are recorded."""


def _record_problems(reference: ReferenceMotion, steps: int) -> list[tuple]:
    problems, solve = [], cmc.daqp.solve

    def recording(hessian, f, constraints, upper, lower):
        problems.append((hessian.copy(), f.copy(), upper.copy(), lower.copy()))
        return solve(hessian, f, constraints, upper, lower)

    cmc.daqp.solve = recording
    try:
        env = TrackingEnv(reference, TrackingConfig(mount="positioner", contact="grip", feedforward="cmc"))
        env.reset(seed=0)
        for _ in range(min(steps, env.schedule.steps - 1)):
            env.step(np.zeros(env.action_space.shape))
    finally:
        cmc.daqp.solve = solve
    return problems


def _timed(solver, problems) -> tuple[list[np.ndarray], float]:
    solutions, times = [], []
    for problem in problems:
        start = time.perf_counter()
        solutions.append(solver(*problem))
        times.append(time.perf_counter() - start)
    return solutions, 1000 * float(np.median(times))


def _daqp(hessian, f, upper, lower):
    return daqp.solve(hessian, f, np.zeros((0, len(f))), upper, lower)[0]


def _bvls(hessian, f, upper, lower):
    lower_factor = cholesky(hessian, lower=True)
    return lsq_linear(lower_factor.T, -solve_triangular(lower_factor, f, lower=True), bounds=(lower, upper),
                      method="bvls").x


def main(args: Args) -> None:
    problems = _record_problems(ReferenceMotion.load(args.reference), args.steps)
    fast, daqp_ms = _timed(_daqp, problems)
    slow, bvls_ms = _timed(_bvls, problems)
    print(json.dumps({"problems": len(problems), "daqp_ms": daqp_ms, "bvls_ms": bvls_ms, "bvls_over_daqp": bvls_ms / daqp_ms,
                      "max_abs_difference": float(max(np.abs(a - b).max() for a, b in zip(fast, slow)))}))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
