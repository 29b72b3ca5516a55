"""``ReferenceMotion``: one grasp demonstration on the MyoHand, and its validated npz format.

A reference holds, per frame, the human keypoints and the object pose in the scene frame (table top at
z = 0, metres) and the MyoHand joint positions retargeted to follow them. ``Demonstration`` is the same
without the retargeted hand, as importers produce it.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from exoglove.errors import UserError
from exoglove.files import atomic_path, read_npz

from exoglove.references.keypoints import TRACKED_KEYPOINTS
from exoglove.sim.objects import object_qpos
from exoglove.sim.scene import HAND_QPOS_DIM

FORMAT_VERSION = 1
PROVENANCE_FIELDS = ("dataset", "subject", "sequence", "licence", "synthetic")
_QUAT_NORM_TOLERANCE = 1e-3


class ReferenceFormatError(UserError):
    """A reference file (or in-memory reference) that breaks the format; names the file and field."""


@dataclasses.dataclass(frozen=True, eq=False)
class Demonstration:
    """A human grasp: keypoints and object pose per frame, before retargeting.

    Attributes:
        name: Identifier of the motion, e.g. ``005_tomato_soup_can-20200709_142853``.
        object_name: YCB id of the grasped object.
        time_s: (T,) frame times, strictly increasing.
        keypoint_names: K names; always includes :data:`TRACKED_KEYPOINTS`.
        keypoints_m: (T, K, 3) keypoint positions.
        object_pos_m: (T, 3) position of the object body's origin.
        object_quat_wxyz: (T, 4) unit quaternion of the object body.
        pregrasp_frame: Last frame before the hand first touches the object.
        provenance: ``dataset``, ``subject``, ``sequence``, ``licence``, ``synthetic`` and any extras.
    """

    name: str
    object_name: str
    time_s: np.ndarray
    keypoint_names: tuple[str, ...]
    keypoints_m: np.ndarray
    object_pos_m: np.ndarray
    object_quat_wxyz: np.ndarray
    pregrasp_frame: int
    provenance: dict

    @property
    def frames(self) -> int:
        return len(self.time_s)

    @property
    def fps(self) -> float:
        """Mean frame rate (frames per second)."""
        return float((self.frames - 1) / (self.time_s[-1] - self.time_s[0]))

    def tracked_keypoints_m(self) -> np.ndarray:
        """(T, 6, 3) positions of the wrist and the five fingertips."""
        index = [self.keypoint_names.index(name) for name in TRACKED_KEYPOINTS]
        return self.keypoints_m[:, index]


@dataclasses.dataclass(frozen=True, eq=False)
class ReferenceMotion(Demonstration):
    """A :class:`Demonstration` retargeted onto the MyoHand.

    Attributes:
        hand_qpos: (T, 29) arm-mount and hand joint positions (radians / metres, myodm order).
        retarget_error_m: (T, 6) distance between the retargeted hand's wrist and fingertips and the
            tracked keypoints.
    """

    hand_qpos: np.ndarray
    retarget_error_m: np.ndarray
    source: dataclasses.InitVar[str] = "<in memory>"

    def __post_init__(self, source: str):
        validate(self, source)

    def scene_qpos(self, frame: int) -> np.ndarray:
        """The whole scene's qpos (hand, then object: the scene's joint order) at ``frame``."""
        return np.concatenate([self.hand_qpos[frame], object_qpos(self.object_pos_m[frame], self.object_quat_wxyz[frame])])

    @classmethod
    def from_demonstration(cls, demo: Demonstration, hand_qpos, retarget_error_m) -> "ReferenceMotion":
        return cls(**_fields_of(demo), hand_qpos=np.asarray(hand_qpos, np.float64),
                   retarget_error_m=np.asarray(retarget_error_m, np.float64))

    def demonstration(self) -> Demonstration:
        """The recorded part of the reference, without the retargeted hand."""
        return Demonstration(**_fields_of(self))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the reference as npz; the file appears complete or not at all."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {
            "format_version": np.int64(FORMAT_VERSION),
            "name": np.str_(self.name),
            "object_name": np.str_(self.object_name),
            "time_s": self.time_s,
            "keypoint_names": np.array(self.keypoint_names, dtype=np.str_),
            "keypoints_m": self.keypoints_m,
            "object_pos_m": self.object_pos_m,
            "object_quat_wxyz": self.object_quat_wxyz,
            "pregrasp_frame": np.int64(self.pregrasp_frame),
            "provenance_json": np.str_(json.dumps(self.provenance, sort_keys=True)),
            "hand_qpos": self.hand_qpos,
            "retarget_error_m": self.retarget_error_m,
        }
        with atomic_path(path) as temporary, temporary.open("wb") as handle:
            np.savez(handle, **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> "ReferenceMotion":
        """Read and validate a reference file; raise :class:`ReferenceFormatError` naming the problem."""
        path = Path(path)
        if not path.is_file():
            raise ReferenceFormatError(f"{path}: no such file")
        try:
            arrays = read_npz(path)
        except UserError as error:
            raise ReferenceFormatError(str(error)) from None
        return _from_arrays(arrays, source=str(path))


def _fields_of(demo: Demonstration) -> dict:
    return {f.name: getattr(demo, f.name) for f in dataclasses.fields(Demonstration)}


def is_reference_file(path: Path) -> bool:
    """Whether ``path`` is an npz in this package's reference format (judged by its keys)."""
    if Path(path).suffix != ".npz" or not Path(path).is_file():
        return False
    return {"format_version", "hand_qpos"} <= set(read_npz(path))


_ARRAY_KEYS = {
    "time_s": "(T,)",
    "keypoints_m": "(T, K, 3)",
    "object_pos_m": "(T, 3)",
    "object_quat_wxyz": "(T, 4)",
    "hand_qpos": f"(T, {HAND_QPOS_DIM})",
    "retarget_error_m": f"(T, {len(TRACKED_KEYPOINTS)})",
}
_SCALAR_KEYS = ("format_version", "name", "object_name", "keypoint_names", "pregrasp_frame",
                "provenance_json")
FILE_KEYS = frozenset(_ARRAY_KEYS) | frozenset(_SCALAR_KEYS)


def _from_arrays(arrays: dict, source: str) -> ReferenceMotion:
    def fail(problem: str):
        raise ReferenceFormatError(f"{source}: {problem}")

    missing = sorted(FILE_KEYS - arrays.keys())
    unknown = sorted(arrays.keys() - FILE_KEYS)
    if missing:
        fail(f"missing keys {missing}; a reference file has keys {sorted(FILE_KEYS)}")
    if unknown:
        fail(f"unknown keys {unknown}; a reference file has keys {sorted(FILE_KEYS)}")
    if arrays["format_version"].shape != () or int(arrays["format_version"]) != FORMAT_VERSION:
        fail(f"format_version is {arrays['format_version']}, expected {FORMAT_VERSION}")
    for key in ("name", "object_name", "provenance_json"):
        if arrays[key].dtype.kind != "U" or arrays[key].shape != ():
            fail(f"{key} must be a single string, got dtype {arrays[key].dtype} shape {arrays[key].shape}")
    if arrays["keypoint_names"].dtype.kind != "U" or arrays["keypoint_names"].ndim != 1:
        fail("keypoint_names must be a 1-d array of strings")
    if arrays["pregrasp_frame"].dtype.kind not in "iu" or arrays["pregrasp_frame"].shape != ():
        fail(f"pregrasp_frame must be an integer, got dtype {arrays['pregrasp_frame'].dtype}")
    for key in _ARRAY_KEYS:
        if arrays[key].dtype.kind != "f":
            fail(f"{key} must be a float array {_ARRAY_KEYS[key]}, got dtype {arrays[key].dtype}")
    try:
        provenance = json.loads(str(arrays["provenance_json"]))
    except json.JSONDecodeError as error:
        fail(f"provenance_json is not valid JSON ({error})")
    return ReferenceMotion(
        name=str(arrays["name"]),
        object_name=str(arrays["object_name"]),
        time_s=arrays["time_s"].astype(np.float64),
        keypoint_names=tuple(str(n) for n in arrays["keypoint_names"]),
        keypoints_m=arrays["keypoints_m"].astype(np.float64),
        object_pos_m=arrays["object_pos_m"].astype(np.float64),
        object_quat_wxyz=arrays["object_quat_wxyz"].astype(np.float64),
        pregrasp_frame=int(arrays["pregrasp_frame"]),
        provenance=provenance,
        hand_qpos=arrays["hand_qpos"].astype(np.float64),
        retarget_error_m=arrays["retarget_error_m"].astype(np.float64),
        source=source,
    )


def validate(ref: ReferenceMotion, source: str) -> None:
    """Check shapes, finiteness, time order, quaternions, names and provenance of ``ref``."""

    def fail(problem: str):
        raise ReferenceFormatError(f"{source}: {problem}")

    if np.ndim(ref.time_s) != 1:
        fail(f"time_s must have shape (T,), got {np.shape(ref.time_s)}")
    frames = len(ref.time_s)
    if frames < 2:
        fail(f"a reference needs at least 2 frames, got {frames}")
    names = tuple(ref.keypoint_names)
    expected = {
        "keypoints_m": (frames, len(names), 3),
        "object_pos_m": (frames, 3),
        "object_quat_wxyz": (frames, 4),
        "hand_qpos": (frames, HAND_QPOS_DIM),
        "retarget_error_m": (frames, len(TRACKED_KEYPOINTS)),
    }
    for key, shape in expected.items():
        value = getattr(ref, key)
        if value is None or np.shape(value) != shape:
            fail(f"{key} must have shape {_ARRAY_KEYS[key]} = {shape} for T={frames}, "
                 f"K={len(names)}; got {None if value is None else np.shape(value)}")
    for key in ("time_s", *expected):
        if not np.all(np.isfinite(getattr(ref, key))):
            fail(f"{key} holds NaN or infinite values")
    if np.any(np.diff(ref.time_s) <= 0):
        first = int(np.argmax(np.diff(ref.time_s) <= 0))
        fail(f"time_s must increase strictly; frame {first + 1} is not after frame {first}")
    norms = np.linalg.norm(ref.object_quat_wxyz, axis=1)
    if np.any(np.abs(norms - 1) > _QUAT_NORM_TOLERANCE):
        fail(f"object_quat_wxyz must be unit quaternions (w, x, y, z); frame "
             f"{int(np.argmax(np.abs(norms - 1)))} has norm {norms.max():.4f}")
    if len(set(names)) != len(names):
        fail(f"keypoint_names has duplicates: {names}")
    if missing := [n for n in TRACKED_KEYPOINTS if n not in names]:
        fail(f"keypoint_names lacks {missing}; every reference has {list(TRACKED_KEYPOINTS)}")
    if not 0 <= ref.pregrasp_frame < frames:
        fail(f"pregrasp_frame {ref.pregrasp_frame} is outside the motion's frames 0..{frames - 1}")
    if not isinstance(ref.provenance, dict) or (
            missing := [f for f in PROVENANCE_FIELDS if f not in ref.provenance]):
        fail(f"provenance lacks fields {missing if isinstance(ref.provenance, dict) else PROVENANCE_FIELDS}"
             f"; it needs {list(PROVENANCE_FIELDS)}")
    if not ref.name or not ref.object_name:
        fail("name and object_name must be non-empty")
