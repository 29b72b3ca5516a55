"""The DexYCB-derived trajectory files published with ViViDex (``ycb-<object>-<subject>-<sequence>.npz``).

``robot_jpos`` holds the human wrist and five fingertips in a z-up table frame at DexYCB's 30 fps;
``object_translation`` / ``object_orientation`` (w, x, y, z) give the centred YCB-Video model's pose.
``robot_qpos`` belongs to the Adroit hand and is ignored.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from exoglove.files import read_npz
from exoglove.references.align import align_to_scene, body_origin_from_centre
from exoglove.references.keypoints import TRACKED_KEYPOINTS
from exoglove.references.motion import Demonstration, ReferenceFormatError
from exoglove.sim.objects import check_object_name

DEXYCB_FPS = 30.0
DEXYCB_LICENCE = "CC BY-NC 4.0 (DexYCB, Chao et al., CVPR 2021); trajectories from ViViDex (MIT)"
REQUIRED_KEYS = ("object_name", "robot_jpos", "object_translation", "object_orientation",
                 "length", "pregrasp_step")
_NAME = re.compile(r"ycb-(?P<object>\d{3}_[a-z_]+)-(?P<subject>\d{8}-subject-\d{2})-(?P<sequence>\d{8}_\d{6})")


def is_vividex_file(path: Path) -> bool:
    """Whether ``path`` looks like a ViViDex trajectory file (npz with ``robot_jpos``)."""
    if path.suffix != ".npz" or not path.is_file():
        return False
    return "robot_jpos" in read_npz(path)


def load_vividex(path: str | Path) -> Demonstration:
    """Read one trajectory file and align it into the scene; errors name the file and field."""
    path = Path(path)

    def fail(problem: str):
        raise ReferenceFormatError(f"{path}: {problem}")

    arrays = read_npz(path)
    if missing := [k for k in REQUIRED_KEYS if k not in arrays]:
        fail(f"missing keys {missing}; a ViViDex trajectory file has {list(REQUIRED_KEYS)}")
    data = {key: arrays[key] for key in REQUIRED_KEYS}
    frames = int(data["length"])
    shapes = {"robot_jpos": (frames, 6, 3), "object_translation": (frames, 3),
              "object_orientation": (frames, 4)}
    for key, shape in shapes.items():
        if data[key].shape != shape:
            fail(f"{key} has shape {data[key].shape}, expected {shape} (length = {frames})")
        if not np.all(np.isfinite(data[key])):
            fail(f"{key} holds NaN or infinite values")
    object_name = check_object_name(str(data["object_name"]))
    match = _NAME.match(path.stem)
    subject, sequence = (match["subject"], match["sequence"]) if match else ("unknown", path.stem)
    quat = data["object_orientation"].astype(np.float64)
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    centre = data["object_translation"].astype(np.float64)
    demo = Demonstration(
        name=f"{object_name}-{sequence}",
        object_name=object_name,
        time_s=np.arange(frames) / DEXYCB_FPS,
        keypoint_names=TRACKED_KEYPOINTS,
        keypoints_m=data["robot_jpos"].astype(np.float64),
        object_pos_m=body_origin_from_centre(object_name, centre, quat),
        object_quat_wxyz=quat,
        pregrasp_frame=int(data["pregrasp_step"]),
        provenance={"dataset": "DexYCB (ViViDex trajectory files)", "subject": subject,
                    "sequence": sequence, "licence": DEXYCB_LICENCE, "synthetic": False,
                    "source_file": path.name},
    )
    return align_to_scene(demo)
