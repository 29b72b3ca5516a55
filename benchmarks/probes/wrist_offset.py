"""How much of the retargeting's wrist error is a constant offset between DexYCB's (MANO) wrist keypoint
and the MyoHand's ``lunate`` origin: the offset, in the lunate's frame, fitted by least squares per
reference and pooled over all given references (one subject), and the wrist and all-keypoint errors
before and after it.

    .venv/bin/python benchmarks/probes/wrist_offset.py REF.npz ... [--json]

The offset is a measurement, not applied anywhere: it says how far the MyoHand's wrist point for this
subject sits from the lunate origin (the MyoHand's palm is longer than the subject's), and so how much of
the wrist error a per-subject fit of the tracked wrist point would remove.

Found (session 7, docs/journal.md "The MANO wrist → lunate offset, fitted"): over the six plain keypoint-IK
references of chef, sugar and tomato, subject 01's MANO wrist sits about 0.9 cm from the MyoHand's lunate
origin along the lunate's +y (pooled offset 0.94 cm), and a per-subject fit would halve their wrist error;
the executable references' wrist errors are not an offset (own fits scatter from −6.0 to +4.9 cm per axis).
"""

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import tyro

from exoglove.references.motion import ReferenceMotion
from exoglove.sim.scene import WRIST_BODY, shared_scene


@dataclasses.dataclass(frozen=True)
class Args:
    references: tyro.conf.Positional[tuple[Path, ...]]
    """Reference npz files (one subject)."""
    json: tyro.conf.FlagCreatePairsOff[bool] = False
    """Print JSON instead of a Markdown table."""


def lunate_frames(hand_qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 3) positions and (T, 3, 3) rotations of the lunate at each row of ``hand_qpos``."""
    model = shared_scene(None)
    data, body = mujoco.MjData(model), model.body(WRIST_BODY).id
    positions, rotations = np.empty((len(hand_qpos), 3)), np.empty((len(hand_qpos), 3, 3))
    for t, qpos in enumerate(hand_qpos):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        positions[t], rotations[t] = data.xpos[body], data.xmat[body].reshape(3, 3)
    return positions, rotations


def fit_offset(positions: np.ndarray, rotations: np.ndarray, wrist_m: np.ndarray) -> np.ndarray:
    """The lunate-frame offset o minimising sum |p_t + R_t o − k_t|² (linear least squares)."""
    return np.linalg.lstsq(rotations.reshape(-1, 3), (wrist_m - positions).reshape(-1), rcond=None)[0]


def main(args: Args) -> None:
    frames = []
    for path in args.references:
        reference = ReferenceMotion.load(path)
        positions, rotations = lunate_frames(reference.hand_qpos)
        frames.append((reference, positions, rotations, reference.tracked_keypoints_m()[:, 0]))
    pooled = fit_offset(*(np.concatenate([f[i] for f in frames]) for i in (1, 2, 3)))
    rows = []
    for reference, positions, rotations, wrist in frames:
        row = {"name": reference.name, "offset_m": fit_offset(positions, rotations, wrist).round(4).tolist()}
        for label, offset in (("none", np.zeros(3)), ("own", np.array(row["offset_m"])), ("pooled", pooled)):
            wrist_error = np.linalg.norm(positions + rotations @ offset - wrist, axis=1)
            errors = reference.retarget_error_m.copy()
            errors[:, 0] = wrist_error
            row[label] = {"wrist_median_cm": round(100 * float(np.median(wrist_error)), 2),
                          "all_median_cm": round(100 * float(np.median(errors)), 2),
                          "all_p95_cm": round(100 * float(np.percentile(errors, 95)), 2)}
        rows.append(row)
    if args.json:
        print(json.dumps({"pooled_offset_m": pooled.round(4).tolist(), "references": rows}))
        return
    print(f"pooled lunate-frame offset: {np.round(100 * pooled, 2).tolist()} cm (|o| = {100 * np.linalg.norm(pooled):.2f} cm)\n")
    print("| reference | own offset (cm) | wrist median: none / own / pooled (cm) | all keypoints median / p95: none | own | pooled |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['name']} | {np.round(100 * np.array(r['offset_m']), 1).tolist()} | {r['none']['wrist_median_cm']} / "
              f"{r['own']['wrist_median_cm']} / {r['pooled']['wrist_median_cm']} | {r['none']['all_median_cm']} / "
              f"{r['none']['all_p95_cm']} | {r['own']['all_median_cm']} / {r['own']['all_p95_cm']} | "
              f"{r['pooled']['all_median_cm']} / {r['pooled']['all_p95_cm']} |")


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
