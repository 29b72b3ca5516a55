"""CMC's per-step QP: daqp (what ``exoglove.tasks.cmc`` uses) against scipy's BVLS on the same problems.

    .venv/bin/python benchmarks/speed/bench_cmc_solver.py REF.npz [--steps 100]

Runs the CMC oracle (the residual task's feed-forward at action 0, positioner mount, grip contacts) and takes,
at each of its first ``--steps`` control steps, the box-constrained QP of that state ``min ½ aᵀHa + fᵀa, low ≤ a ≤ high``, then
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

from exoglove.envs import oracles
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
    """CMC's QP at each of the CMC oracle's first ``steps`` states (toward the step's target, at rest)."""
    task = TrackingConfig().with_fields(mount="positioner", contact="grip", feedforward="cmc",
                          mount_reach=reference.provenance.get("executable_grasp", {}).get("mount_reach", "model"))
    problems, control = [], {}

    def observe(model, data, step, target):
        if step < steps:  # the state the step's solve saw (the oracle's own instance is private to it)
            solver = control.setdefault("cmc", cmc.ComputedMuscleControl(model, task.action.feedforward_cmc, model.opt.timestep * task.action.frame_skip))
            qp = solver.problem(data, target, np.zeros_like(target))
            problems.append((qp.hessian, qp.linear, qp.high, qp.low))

    oracles.cmc(reference, task=task, observe=observe)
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
