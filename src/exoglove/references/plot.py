"""``exoglove reference show``: trajectories of a reference and a render of the retargeted hand."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from exoglove.references.keypoints import TRACKED_KEYPOINTS  # noqa: E402
from exoglove.references.motion import ReferenceMotion  # noqa: E402
from exoglove.sim.objects import catalogue  # noqa: E402
from exoglove.sim.render import render_frame  # noqa: E402
from exoglove.sim.scene import build_scene  # noqa: E402


def show(reference: ReferenceMotion, png: str | Path, frame: int | None = None) -> Path:
    """Write a figure: keypoint and object trajectories (x, y, z over time), retarget error, and a
    render of the retargeted hand on the object at ``frame`` (default: 10 frames after pregrasp)."""
    frame = min(reference.pregrasp_frame + 10, reference.frames - 1) if frame is None else frame
    tracked = reference.tracked_keypoints_m()
    figure = plt.figure(figsize=(14, 7), constrained_layout=True)
    grid = figure.add_gridspec(3, 3)
    for axis_index, axis_name in enumerate("xyz"):
        ax = figure.add_subplot(grid[axis_index, 0])
        for k, name in enumerate(TRACKED_KEYPOINTS):
            ax.plot(reference.time_s, tracked[:, k, axis_index], label=name, lw=1)
        ax.plot(reference.time_s, reference.object_pos_m[:, axis_index], "k--", label="object", lw=2)
        ax.axvline(reference.time_s[reference.pregrasp_frame], color="grey", lw=0.8)
        ax.set_ylabel(f"{axis_name} (m)")
    ax.set_xlabel("time (s)")
    figure.axes[0].legend(fontsize=7, ncol=2)
    figure.axes[0].set_title("keypoints and object (scene frame)")
    ax = figure.add_subplot(grid[:, 1])
    ax.plot(reference.time_s, reference.retarget_error_m * 100, lw=1)
    ax.set(xlabel="time (s)", ylabel="retarget error (cm)", title="MyoHand vs keypoints")
    ax.legend(TRACKED_KEYPOINTS, fontsize=7)
    ax = figure.add_subplot(grid[:, 2])
    if reference.object_name in catalogue():
        image = render_frame(build_scene(reference.object_name), reference.scene_qpos(frame))
    else:  # MyoDex objects are not YCB: render the hand alone
        image = render_frame(build_scene(None), reference.hand_qpos[frame])
    ax.imshow(image)
    ax.set_title(f"retargeted hand, frame {frame}")
    ax.axis("off")
    figure.suptitle(f"{reference.name} ({reference.provenance['dataset']})")
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(png, dpi=90)
    plt.close(figure)
    return png
