"""Frames of a trained policy's episode from several angles, in one PNG (look before believing a number).

    MUJOCO_GL=osmesa .venv/bin/python tools/render_frames.py RUN_DIR --steps 30 45 60 90 \
        [--azimuths 135 45 250] [--seed 0] [--condition assisted] --out docs/figures/NAME.png

A glove run is shown in one of its conditions (``--condition``: healthy, impaired or assisted; the
glove's cables are drawn).

Rows: camera azimuths (elevation −20°, 0.45 m from the midpoint of wrist and object); columns: control
steps of the deterministic episode from ``--seed`` (the evaluation's trial seed), the reference object
pose as a green ghost, all geom groups shown.
"""

import dataclasses
from pathlib import Path
from typing import Literal

import imageio.v2 as imageio
import numpy as np
import tyro

from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import evaluation_config
from exoglove.evaluation.conditions import load_glove_run
from exoglove.evaluation.videos import EpisodeRenderer
from exoglove.files import atomic_path
from exoglove.references.motion import ReferenceMotion
from exoglove.training.policies import load_run_policy
from exoglove.training.runs import RunFolder


@dataclasses.dataclass(frozen=True)
class Args:
    run_dir: tyro.conf.Positional[Path]
    """Run folder (manipulation or glove)."""
    steps: tuple[int, ...]
    """Control steps shown, one column each."""
    out: Path
    """PNG file to write."""
    azimuths: tuple[float, ...] = (135.0, 45.0, 250.0)
    """Camera azimuths (degrees), one row each."""
    seed: int = 0
    """The episode's seed (the evaluation's trial seed)."""
    condition: Literal["healthy", "impaired", "assisted"] = "assisted"
    """A glove run's condition."""


def main(args: Args) -> None:
    config = RunFolder(args.run_dir).load_config()
    if config.stage == "glove":
        env, policy = load_glove_run(args.run_dir).setups[args.condition]()
    else:
        policy, _, _ = load_run_policy(args.run_dir)
        env = TrackingEnv(ReferenceMotion.load(config.references[0]), evaluation_config(config.tracking))
    observation, _ = env.reset(seed=args.seed)
    renderer = EpisodeRenderer(env, 400, 300)
    columns, step = [], 0
    try:
        while step <= max(args.steps):
            if step in args.steps:
                views = [renderer.frame(distance_m=0.45, azimuth_deg=a, elevation_deg=-20.0) for a in args.azimuths]
                columns.append(np.concatenate(views, axis=0))
            observation, _, terminated, truncated, info = env.step(policy(observation))
            step += 1
            if terminated or truncated:
                break
    finally:
        renderer.close()
    image = np.concatenate(columns, axis=1)
    with atomic_path(args.out) as path:
        imageio.imwrite(path, image, format="png")
    print(f"{args.out}: steps {list(args.steps[:len(columns)])}, azimuths {list(args.azimuths)}")


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
