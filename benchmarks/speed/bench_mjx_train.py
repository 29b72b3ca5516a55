"""A short Brax PPO training on MJX (the GPU check's third part): env steps/s with learning, time to the
first update (compilation), and Brax's evaluation return at each point; the final Brax parameters go
to ``--out`` as ``brax_params.npz`` (flattened tree) so they can be exported to SB3 where torch is.

Needs no torch or Stable-Baselines3: it calls :func:`exoglove.training.mjx_ppo.run_brax_ppo` directly.

    .venv/bin/python benchmarks/speed/bench_mjx_train.py --reference R.npz --steps 2000000 --out OUT

(on a GPU machine without this venv, ``benchmarks/recipes/gpu_check.sh`` runs it with its own Python).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import jax
import numpy as np
import tyro

from exoglove.envs.mjx_tracking import MjxTrackingEnv
from exoglove.references.motion import ReferenceMotion
from exoglove.tasks.config import TrackingConfig
from exoglove.training.mjx_ppo import BraxPPOConfig, run_brax_ppo
from exoglove.training.stages import STAGES


@dataclasses.dataclass(frozen=True)
class Args:
    reference: Path
    """Reference npz file."""
    out: Path
    """Folder for ``brax_params.npz``."""
    steps: int = 2_000_000
    """Env steps of training."""
    num_envs: int = 4096
    """Parallel MJX environments."""
    num_evals: int = 4
    """Brax evaluations (points) over the training."""


def main(args: Args) -> None:
    reference = ReferenceMotion.load(args.reference)
    tracking = TrackingConfig().with_fields(collision="mjx")
    config = STAGES["manipulation"].run_config([args.reference], args.steps, tracking=tracking)
    brax = BraxPPOConfig(num_envs=args.num_envs, num_evals=args.num_evals)
    env = MjxTrackingEnv(reference, tracking)
    start, points = time.perf_counter(), []

    def log_metrics(env_steps: int, metrics: dict) -> None:
        points.append({"env_steps": env_steps, "wall_clock_s": round(time.perf_counter() - start, 1),
                       **{k: float(v) for k, v in metrics.items() if k.startswith("eval/episode_")}})
        print(json.dumps(points[-1]), flush=True)

    _, params = run_brax_ppo(env, config, brax, log_metrics=log_metrics)
    flat = {jax.tree_util.keystr(path): np.asarray(leaf) for path, leaf in jax.tree_util.tree_leaves_with_path(params)
            if hasattr(leaf, "shape")}
    args.out.mkdir(parents=True, exist_ok=True)
    np.savez(args.out / "brax_params.npz", **flat)
    trained = points[-1]["env_steps"] - points[0]["env_steps"]
    seconds = points[-1]["wall_clock_s"] - points[0]["wall_clock_s"]
    print(json.dumps({"device": str(jax.devices()[0]), "num_envs": args.num_envs, "env_steps": points[-1]["env_steps"],
                      "first_point_s": points[0]["wall_clock_s"], "train_env_steps_per_s": trained / seconds if seconds else None,
                      "points": points}))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
