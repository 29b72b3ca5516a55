"""A contact sheet of references at their grasp frames (and a frame of the carry), from two angles,
all geom groups shown — to look at what the executable-grasp stage built before believing its numbers.

    MUJOCO_GL=osmesa .venv/bin/python tools/render_grasps.py REF.npz ... --png sheet.png [--carry-frames 20]
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import tyro  # noqa: E402

from exoglove.references.motion import ReferenceMotion  # noqa: E402
from exoglove.sim.render import hand_and_object_camera, render_frame  # noqa: E402
from exoglove.sim.scene import build_scene  # noqa: E402

#: (azimuth, elevation) of the two views, degrees.
VIEWS = ((135.0, -25.0), (45.0, -20.0))


@dataclasses.dataclass(frozen=True)
class Args:
    references: tyro.conf.Positional[tuple[Path, ...]]
    """Reference npz files, one row each."""
    png: Path
    """PNG file to write."""
    carry_frames: int = 20
    """Frames after the grasp of the second column pair."""


def main(args: Args) -> None:
    figure, axes = plt.subplots(len(args.references), 4, figsize=(16, 3.1 * len(args.references)), squeeze=False)
    for row, path in enumerate(args.references):
        reference = ReferenceMotion.load(path)
        grasp = reference.provenance.get("executable_grasp", {}).get("grasp_frame", reference.pregrasp_frame)
        model = build_scene(reference.object_name)
        data = mujoco.MjData(model)
        frames = (grasp, min(grasp + args.carry_frames, reference.frames - 1))
        for i, frame in enumerate(frames):
            qpos = reference.scene_qpos(frame)
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            for j, (azimuth, elevation) in enumerate(VIEWS):
                camera = hand_and_object_camera(model, data, reference.object_name, 0.45, azimuth, elevation)
                ax = axes[row, 2 * i + j]
                ax.imshow(render_frame(model, qpos, 400, 300, camera, all_groups=True))
                ax.set_title(f"{reference.name}, frame {frame}{' (grasp)' if i == 0 else ''}, az {azimuth:.0f}", fontsize=7)
                ax.axis("off")
    figure.tight_layout()
    args.png.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.png, dpi=70)
    print(args.png)


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
