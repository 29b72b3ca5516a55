"""Raw DexYCB sequences: ``meta.yml``, ``pose.npz``, per-camera ``labels_*.npz`` and calibration.

Layout (as the DexYCB release)::

    ROOT/calibration/extrinsics_<id>/extrinsics.yml   3x4 camera->master per serial, plus `apriltag`
    ROOT/<subject>/<sequence>/meta.yml                serials, num_frames, extrinsics, ycb_ids, ycb_grasp_ind
    ROOT/<subject>/<sequence>/pose.npz                pose_y (F, n_obj, 7): qx qy qz qw tx ty tz, master frame
    ROOT/<subject>/<sequence>/<serial>/labels_<frame:06d>.npz   joint_3d (1, 21, 3), camera frame, -1 = missing

Everything is moved into the apriltag (table) frame. Hand joints are averaged over the cameras that
labelled them; frames no camera labelled are linearly interpolated.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from exoglove.references.align import (
    MOTION_ONSET_M, align_to_scene, body_origin_from_centre, pregrasp_from_object_motion)
from exoglove.references.importers.vividex import DEXYCB_FPS, DEXYCB_LICENCE
from exoglove.references.keypoints import DEXYCB_JOINTS
from exoglove.references.motion import Demonstration, ReferenceFormatError
from exoglove.sim.objects import check_object_name

#: DexYCB's YCB class ids (1-based) -> YCB object names.
DEXYCB_OBJECTS = (
    "002_master_chef_can", "003_cracker_box", "004_sugar_box", "005_tomato_soup_can",
    "006_mustard_bottle", "007_tuna_fish_can", "008_pudding_box", "009_gelatin_box",
    "010_potted_meat_can", "011_banana", "019_pitcher_base", "021_bleach_cleanser", "024_bowl",
    "025_mug", "035_power_drill", "036_wood_block", "037_scissors", "040_large_marker",
    "051_large_clamp", "052_extra_large_clamp", "061_foam_brick",
)


def is_dexycb_sequence(path: Path) -> bool:
    """Whether ``path`` is a DexYCB sequence folder (has ``meta.yml`` and ``pose.npz``)."""
    return path.is_dir() and (path / "meta.yml").is_file() and (path / "pose.npz").is_file()


def _read_yaml(path: Path) -> dict:
    if not path.is_file():
        raise ReferenceFormatError(f"{path}: no such file (a DexYCB sequence needs it)")
    with open(path) as f:
        content = yaml.safe_load(f)
    if not isinstance(content, dict):
        raise ReferenceFormatError(f"{path}: expected a YAML mapping")
    return content


def _field(mapping: dict, key: str, path: Path):
    if key not in mapping:
        raise ReferenceFormatError(f"{path}: missing field {key!r}")
    return mapping[key]


def _transform(matrix12, path: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    matrix = np.asarray(matrix12, dtype=np.float64)
    if matrix.size != 12:
        raise ReferenceFormatError(f"{path}: extrinsics {name!r} must have 12 numbers (3x4)")
    matrix = matrix.reshape(3, 4)
    return matrix[:, :3], matrix[:, 3]


def _hand_joints_master(sequence: Path, serials, frames: int, extrinsics: dict, calib: Path) -> np.ndarray:
    """(F, 21, 3) hand joints in the master camera frame, NaN where no camera labelled them."""
    total = np.zeros((frames, 21, 3))
    count = np.zeros((frames, 21, 1))
    for serial in serials:
        rotation, translation = _transform(_field(extrinsics, str(serial), calib), calib, str(serial))
        for frame in range(frames):
            label = sequence / str(serial) / f"labels_{frame:06d}.npz"
            if not label.is_file():
                continue
            with np.load(label, allow_pickle=False) as npz:
                if "joint_3d" not in npz.files:
                    raise ReferenceFormatError(f"{label}: missing key 'joint_3d'")
                joints = npz["joint_3d"].reshape(-1, 21, 3)[0].astype(np.float64)
            valid = ~np.all(joints == -1, axis=1)
            total[frame, valid] += joints[valid] @ rotation.T + translation
            count[frame, valid] += 1
    with np.errstate(invalid="ignore"):
        return total / count


def _fill_gaps(joints: np.ndarray, sequence: Path) -> np.ndarray:
    frames = np.arange(len(joints))
    filled = joints.copy()
    for j in range(joints.shape[1]):
        valid = ~np.isnan(joints[:, j, 0])
        if not valid.any():
            raise ReferenceFormatError(
                f"{sequence}: hand joint {DEXYCB_JOINTS[j]!r} is labelled in no frame of any camera")
        for axis in range(3):
            filled[:, j, axis] = np.interp(frames, frames[valid], joints[valid, j, axis])
    return filled


def load_dexycb(sequence: str | Path) -> Demonstration:
    """Import one raw DexYCB sequence folder into the scene frame (21 hand joints, grasped object)."""
    sequence = Path(sequence)
    meta_path = sequence / "meta.yml"
    meta = _read_yaml(meta_path)
    frames = int(_field(meta, "num_frames", meta_path))
    serials = _field(meta, "serials", meta_path)
    ycb_ids = _field(meta, "ycb_ids", meta_path)
    grasp = int(_field(meta, "ycb_grasp_ind", meta_path))
    if not 0 <= grasp < len(ycb_ids) or not 1 <= int(ycb_ids[grasp]) <= len(DEXYCB_OBJECTS):
        raise ReferenceFormatError(f"{meta_path}: ycb_grasp_ind {grasp} / ycb_ids {ycb_ids} name no "
                                   f"DexYCB object (ids 1..{len(DEXYCB_OBJECTS)})")
    object_name = check_object_name(DEXYCB_OBJECTS[int(ycb_ids[grasp]) - 1])

    calib = sequence.parents[1] / "calibration" / f"extrinsics_{_field(meta, 'extrinsics', meta_path)}" / "extrinsics.yml"
    extrinsics = _field(_read_yaml(calib), "extrinsics", calib)
    tag_rotation, tag_translation = _transform(_field(extrinsics, "apriltag", calib), calib, "apriltag")

    def to_table(points: np.ndarray) -> np.ndarray:
        return (points - tag_translation) @ tag_rotation

    with np.load(sequence / "pose.npz", allow_pickle=False) as npz:
        if "pose_y" not in npz.files:
            raise ReferenceFormatError(f"{sequence / 'pose.npz'}: missing key 'pose_y'")
        pose = npz["pose_y"][:, grasp].astype(np.float64)
    if pose.shape != (frames, 7):
        raise ReferenceFormatError(f"{sequence / 'pose.npz'}: pose_y has {pose.shape[0]} frames, "
                                   f"meta.yml says num_frames = {frames}")
    rotation = Rotation.from_matrix(tag_rotation.T @ Rotation.from_quat(pose[:, :4]).as_matrix())
    quat = rotation.as_quat()[:, [3, 0, 1, 2]]
    centre = to_table(pose[:, 4:])
    joints = to_table(_fill_gaps(_hand_joints_master(sequence, serials, frames, extrinsics, calib), sequence))
    demo = Demonstration(
        name=f"{object_name}-{sequence.name}",
        object_name=object_name,
        time_s=np.arange(frames) / DEXYCB_FPS,
        keypoint_names=DEXYCB_JOINTS,
        keypoints_m=joints,
        object_pos_m=body_origin_from_centre(object_name, centre, quat),
        object_quat_wxyz=quat,
        pregrasp_frame=pregrasp_from_object_motion(centre),
        provenance={"dataset": "DexYCB", "subject": sequence.parent.name, "sequence": sequence.name,
                    "licence": DEXYCB_LICENCE.split(";")[0], "synthetic": False,
                    "pregrasp": f"estimated: last frame before the object moved {MOTION_ONSET_M} m"},
    )
    return align_to_scene(demo)
