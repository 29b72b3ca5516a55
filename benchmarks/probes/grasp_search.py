"""Which executable-grasp settings give a grasp the muscles carry: build the executable reference for
each combination of a few ``GraspConfig`` settings and score it with the CMC oracle on the residual
policies' scene (positioner mount, grip contacts) — the muscle-level oracle as the grasp's selector.

    .venv/bin/python benchmarks/probes/grasp_search.py PLAIN_REFERENCE.npz [--lift 0.02] [--out DIR]
        [--mount-reach actuators] [--pregrasp-blend-frames 8] [--human-contact-m 0.02 0.03]
        [--search '{"enclosure": ["centroid"], "enclosure_weight": [1, 3]}']

PLAIN_REFERENCE is a keypoint-IK reference (``exoglove reference import`` without ``--executable``).
Prints one Markdown row per setting: the settings, keypoint error (median / p95), then success /
lift-phase success (%) of each oracle asked for (``--oracles``, default the CMC oracle alone); with
``--out`` it saves each reference there, named by its row number.

Found (session 6, docs/journal.md "No grasp setting the muscles carry"): over the 18 default settings no grasp
the muscles carry — chef can 141754 CMC lift-phase 0.0% in all 18, sugar box 142553 0.0–1.8% — but
``enclosure centroid`` with ``grasp_starts (0)`` gives far closer references (keypoint error median / p95
1.30 / 4.84 cm on the chef can, default 3.62 / 5.43). Session 9 (docs/journal.md "A checked set"): with
``--mount-reach``, ``--pregrasp-blend-frames`` and ``--search`` it found the per-sequence settings of
``src/exoglove/data/checked-grasps.json``, with which all six subject-01 sequences of the paper's objects are
executable.
"""

import dataclasses
import itertools
import json
from pathlib import Path
from typing import Literal

import numpy as np
import tyro

from exoglove.envs.oracles import cmc, replay, torque_pd
from exoglove.tasks.config import TrackingConfig
from exoglove.references.grasp import GraspConfig, make_executable
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.scene import MountReach
from exoglove.references.penetration import measure_penetration

#: The oracles a grasp can be scored by (reference, task) -> result.
ORACLES = {"replay": lambda reference, task: replay(reference, task),
           "torque_pd": lambda reference, task: torque_pd(reference, config=task),
           "cmc": lambda reference, task: cmc(reference, task=task)}
#: The settings searched (each a GraspConfig field and its values).
SEARCH = {"grasp_starts": [(0.0,), (0.35,), (0.7,)], "squeeze_m": [0.001, 0.002, 0.003],
          "enclosure": ["normals", "centroid"]}


@dataclasses.dataclass(frozen=True)
class Args:
    reference: tyro.conf.Positional[Path]
    """Plain (keypoint-IK) reference npz file."""
    lift: float = 0.02
    """approach_lift_clearance_m (m); 0: none."""
    out: Path | None = None
    """Folder to save each row's reference in."""
    oracles: tuple[Literal["replay", "torque_pd", "cmc"], ...] = ("cmc",)
    """Oracles that score each grasp (keys of ``ORACLES``)."""
    mount_reach: MountReach = TrackingConfig().scene.mount_reach
    """TrackingConfig.mount_reach and GraspConfig.mount_reach."""
    pregrasp_blend_frames: int = GraspConfig().pregrasp_blend_frames
    """GraspConfig.pregrasp_blend_frames."""
    human_contact_m: tuple[float, ...] | None = None
    """Also search GraspConfig.human_contact_m."""
    search: str = "{}"
    """JSON object of GraspConfig fields and their values, laid over the default search."""


def main(args: Args) -> None:
    if args.human_contact_m:
        SEARCH["human_contact_m"] = list(args.human_contact_m)
    search = json.loads(args.search)
    SEARCH.update({field: [tuple(v) if isinstance(v, list) else v for v in values] for field, values in search.items()})
    plain = ReferenceMotion.load(args.reference)
    task = TrackingConfig().with_fields(mount="positioner", contact="grip", mount_reach=args.mount_reach)
    print("| # | " + " | ".join(SEARCH) + " | keypoint error median / p95 (cm) | penetration max (mm) | "
          + " | ".join(f"{name} success / lift-phase" for name in args.oracles) + " |")
    print("| --- " * (len(SEARCH) + 3 + len(args.oracles)) + "|")
    for row, values in enumerate(itertools.product(*SEARCH.values())):
        config = GraspConfig(approach_lift_clearance_m=args.lift or None, mount_reach=args.mount_reach,
                             pregrasp_blend_frames=args.pregrasp_blend_frames, **dict(zip(SEARCH, values)))
        reference = make_executable(plain, config)
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            reference.save(args.out / f"{row:02d}-{plain.name}.npz")
        error = reference.retarget_error_m
        scores = [_score(ORACLES[name](reference, task)) for name in args.oracles]
        print(f"| {row} | " + " | ".join(map(str, values)) + f" | {100 * np.median(error):.2f} / "
              f"{100 * np.percentile(error, 95):.2f} | {1000 * measure_penetration(reference).max_m:.2f} | "
              + " | ".join(scores) + " |", flush=True)


def _score(result: dict) -> str:
    lift = result["lift_success_rate"]
    return f"{100 * result['success_rate']:.1f} / {'n/a' if lift is None else f'{100 * lift:.1f}'}"


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
