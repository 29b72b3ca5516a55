"""MyoDex reference motions shipped inside myosuite 2.x (``MyoHand_<object>_<motion>.npz``).

They hold ``time`` (T,), ``robot`` (T, 29) MyoHand qpos and ``object`` (T, 7) position + quaternion
(w, x, y, z), already in the scene frame; keypoints come from forward kinematics of ``robot``.
MyoDex objects are from ``simhive/object_sim``, not YCB.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from exoglove.files import read_npz
from exoglove.references.align import pregrasp_from_object_motion
from exoglove.references.keypoints import TRACKED_KEYPOINTS
from exoglove.references.motion import ReferenceFormatError, ReferenceMotion
from exoglove.references.retarget import forward_keypoints_m
from exoglove.sim.scene import HAND_QPOS_DIM

MYODEX_LICENCE = "Apache-2.0 (MyoSuite / MyoDex, Caggiano et al., ICML 2023)"


def is_myodex_file(path: Path) -> bool:
    """Whether ``path`` is an npz with MyoDex's ``robot`` and ``object`` arrays."""
    if path.suffix != ".npz" or not path.is_file():
        return False
    return {"time", "robot", "object"} <= set(read_npz(path))


def load_myodex(path: str | Path) -> ReferenceMotion:
    """Read a MyoDex motion; its MyoHand qpos is the retargeted hand, so the error is zero."""
    path = Path(path)
    arrays = read_npz(path)
    time_s, robot, obj = (arrays[k].astype(np.float64) for k in ("time", "robot", "object"))
    frames = len(time_s)
    for key, value, shape in (("robot", robot, (frames, HAND_QPOS_DIM)), ("object", obj, (frames, 7))):
        if value.shape != shape:
            raise ReferenceFormatError(f"{path}: {key} has shape {value.shape}, expected {shape}")
    parts = path.stem.split("_")
    object_name = parts[1] if len(parts) >= 3 and parts[0] == "MyoHand" else path.stem
    pos, quat = obj[:, :3], obj[:, 3:] / np.linalg.norm(obj[:, 3:], axis=1, keepdims=True)
    return ReferenceMotion(
        name=path.stem, object_name=object_name, time_s=time_s, keypoint_names=TRACKED_KEYPOINTS,
        keypoints_m=forward_keypoints_m(robot), object_pos_m=pos, object_quat_wxyz=quat,
        pregrasp_frame=pregrasp_from_object_motion(pos),
        provenance={"dataset": "MyoDex", "subject": "none (synthesised by MyoDex)",
                    "sequence": path.stem, "licence": MYODEX_LICENCE, "synthetic": False,
                    "source_file": path.name},
        hand_qpos=robot, retarget_error_m=np.zeros((frames, len(TRACKED_KEYPOINTS))),
        source=str(path),
    )
