"""Which executable-grasp settings give a grasp the muscles carry: build the executable reference for
each combination of a few ``GraspConfig`` settings and score it with the CMC oracle on the residual
policies' scene (positioner mount, grip contacts) — the muscle-level oracle as the grasp's selector.

    .venv/bin/python benchmarks/grasp_search.py PLAIN_REFERENCE.npz [--lift 0.02] [--out DIR]

PLAIN_REFERENCE is a keypoint-IK reference (``exoglove reference import`` without ``--executable``).
Prints one Markdown row per setting: the settings, keypoint error (median / p95), then success /
lift-phase success (%) of each oracle asked for (``--oracles``, default the CMC oracle alone); with
``--out`` it saves each reference there, named by its row number.
"""

import argparse
import itertools
from pathlib import Path

import numpy as np

from exoglove.envs.oracles import cmc, replay, torque_pd
from exoglove.envs.tracking import TrackingConfig
from exoglove.references.grasp import GraspConfig, make_executable
from exoglove.references.motion import ReferenceMotion

#: The oracles a grasp can be scored by (reference, task) -> result.
ORACLES = {"replay": lambda reference, task: replay(reference, task),
           "torque_pd": lambda reference, task: torque_pd(reference, config=task),
           "cmc": lambda reference, task: cmc(reference, task=task)}
#: The settings searched (each a GraspConfig field and its values).
SEARCH = {"grasp_starts": [(0.0,), (0.35,), (0.7,)], "squeeze_m": [0.001, 0.002, 0.003],
          "enclosure": ["normals", "centroid"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("reference")
    parser.add_argument("--lift", type=float, default=0.02, help="approach_lift_clearance_m (m); 0: none")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--oracles", nargs="+", choices=list(ORACLES), default=["cmc"])
    args = parser.parse_args()
    plain = ReferenceMotion.load(args.reference)
    task = TrackingConfig(mount="positioner", contact="grip")
    print("| # | " + " | ".join(SEARCH) + " | keypoint error median / p95 (cm) | "
          + " | ".join(f"{name} success / lift-phase" for name in args.oracles) + " |")
    print("| --- " * (len(SEARCH) + 2 + len(args.oracles)) + "|")
    for row, values in enumerate(itertools.product(*SEARCH.values())):
        config = GraspConfig(approach_lift_clearance_m=args.lift or None, **dict(zip(SEARCH, values)))
        reference = make_executable(plain, config)
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            reference.save(args.out / f"{row:02d}-{plain.name}.npz")
        error = reference.retarget_error_m
        scores = [_score(ORACLES[name](reference, task)) for name in args.oracles]
        print(f"| {row} | " + " | ".join(map(str, values)) + f" | {100 * np.median(error):.2f} / "
              f"{100 * np.percentile(error, 95):.2f} | " + " | ".join(scores) + " |", flush=True)


def _score(result: dict) -> str:
    lift = result["lift_success_rate"]
    return f"{100 * result['success_rate']:.1f} / {'n/a' if lift is None else f'{100 * lift:.1f}'}"


if __name__ == "__main__":
    main()
