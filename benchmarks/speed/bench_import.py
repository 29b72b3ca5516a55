"""Time `reference import` on the subject-01 sequences of the paper's six objects.

Reports the scene compile time (once per object, cached), the retargeting time, and, side by side on
the same demonstrations, warm-started IK (the default) against IK restarted from the rest pose every
frame, as a ratio.

    .venv/bin/python benchmarks/speed/bench_import.py [DATA_DIR] > result.json

DATA_DIR holds the ViViDex ``ycb-*.npz`` files (default: ``../shared/data/dexycb-subject01`` from the
repository root).
"""

from __future__ import annotations

import dataclasses
import json
import platform
import time
from pathlib import Path

import numpy as np
import tyro

from exoglove.references.importers.vividex import load_vividex
from exoglove.references.retarget import RetargetConfig, Retargeter
from exoglove.sim.objects import PAPER_OBJECTS
from exoglove.sim.scene import shared_scene

#: The DexYCB subject-01 files beside the repository (``../shared/data``).
DATA_DIR = Path(__file__).resolve().parents[3] / "shared/data/dexycb-subject01"


@dataclasses.dataclass(frozen=True)
class Args:
    data_dir: tyro.conf.Positional[Path] = DATA_DIR
    """Folder of ViViDex ``ycb-*.npz`` files."""


def cold_retarget(retargeter: Retargeter, demo) -> np.ndarray:
    """Every frame solved from the rest pose with the first-frame iteration budget."""
    errors = []
    for targets in demo.tracked_keypoints_m():
        retargeter.configuration.update(retargeter.model.qpos0.copy())
        errors.append(retargeter.solve_frame(targets, retargeter.config.first_frame_iterations))
    return np.array(errors)


def main(data_dir: Path) -> dict:
    files = sorted(p for p in data_dir.glob("ycb-*.npz") if p.name.split("-")[1] in PAPER_OBJECTS)
    start = time.perf_counter()
    for name in PAPER_OBJECTS:
        shared_scene(name)
    compile_s = time.perf_counter() - start
    demos = [load_vividex(p) for p in files]
    retargeter = Retargeter(RetargetConfig())
    start = time.perf_counter()
    warm = [retargeter.retarget(d).retarget_error_m for d in demos]
    warm_s = time.perf_counter() - start
    start = time.perf_counter()
    cold = [cold_retarget(retargeter, d) for d in demos]
    cold_s = time.perf_counter() - start
    frames = sum(d.frames for d in demos)
    per_object = {}
    for demo, error in zip(demos, warm):
        entry = per_object.setdefault(demo.object_name, [])
        entry.append(error.ravel())
    return {
        "machine": f"{platform.processor() or platform.machine()}, {platform.system()}, python {platform.python_version()}",
        "sequences": len(demos), "frames": frames,
        "scene_compile_s_six_objects": round(compile_s, 2),
        "retarget_warm_s": round(warm_s, 2), "retarget_warm_ms_per_frame": round(1e3 * warm_s / frames, 2),
        "retarget_cold_s": round(cold_s, 2), "cold_over_warm_time": round(cold_s / warm_s, 2),
        "error_m": {
            "warm": {"median": float(np.median(np.concatenate(warm))), "p95": float(np.percentile(np.concatenate(warm), 95))},
            "cold": {"median": float(np.median(np.concatenate(cold))), "p95": float(np.percentile(np.concatenate(cold), 95))},
        },
        "per_object_error_m": {name: {"median": round(float(np.median(np.concatenate(e))), 5),
                                      "p95": round(float(np.percentile(np.concatenate(e), 95)), 5)}
                               for name, e in per_object.items()},
    }


if __name__ == "__main__":
    print(json.dumps(main(tyro.cli(Args, description=__doc__).data_dir), indent=1))
