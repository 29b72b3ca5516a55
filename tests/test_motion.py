import dataclasses

import numpy as np
import pytest

from exoglove.references.keypoints import TRACKED_KEYPOINTS
from exoglove.references.motion import ReferenceFormatError, ReferenceMotion


def make_reference(frames: int = 5, **changes) -> ReferenceMotion:
    rng = np.random.default_rng(0)
    fields = dict(
        name="test-motion", object_name="005_tomato_soup_can", time_s=np.arange(frames) / 30.0,
        keypoint_names=TRACKED_KEYPOINTS, keypoints_m=rng.normal(size=(frames, 6, 3)),
        object_pos_m=rng.normal(size=(frames, 3)),
        object_quat_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)), pregrasp_frame=2,
        provenance={"dataset": "test", "subject": "s", "sequence": "q", "licence": "none", "synthetic": True},
        hand_qpos=rng.normal(size=(frames, 29)), retarget_error_m=rng.uniform(size=(frames, 6)),
    )
    return ReferenceMotion(**{**fields, **changes})


def test_save_load_round_trip_is_exact(tmp_path):
    reference = make_reference()
    loaded = ReferenceMotion.load(reference.save(tmp_path / "r.npz"))
    for field in dataclasses.fields(ReferenceMotion):
        a, b = getattr(reference, field.name), getattr(loaded, field.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b), field.name
        else:
            assert a == b, field.name
    assert loaded.fps == pytest.approx(30.0)


def _rewrite(tmp_path, **edits) -> str:
    path = make_reference().save(tmp_path / "r.npz")
    with np.load(path) as npz:
        arrays = dict(npz)
    for key, value in edits.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    np.savez(path, **arrays)
    return str(path)


CORRUPTIONS = {
    "missing key": ({"hand_qpos": None}, r"missing keys \['hand_qpos'\]"),
    "unknown key": ({"extra": np.zeros(3)}, r"unknown keys \['extra'\]"),
    "wrong shape": ({"hand_qpos": np.zeros((5, 30))}, r"hand_qpos must have shape \(T, 29\)"),
    "wrong dtype": ({"keypoints_m": np.zeros((5, 6, 3), dtype=np.int64)}, "keypoints_m must be a float array"),
    "NaN": ({"object_pos_m": np.full((5, 3), np.nan)}, "object_pos_m holds NaN or infinite values"),
    "time not increasing": ({"time_s": np.array([0.0, 0.1, 0.1, 0.2, 0.3])}, "time_s must increase strictly; frame 2"),
    "quaternion not unit": ({"object_quat_wxyz": np.tile([2.0, 0, 0, 0], (5, 1))}, "must be unit quaternions"),
    "fingertip missing": ({"keypoint_names": np.array(["wrist", "a", "b", "c", "d", "e"])}, r"keypoint_names lacks \['thumb_tip'"),
    "pregrasp outside": ({"pregrasp_frame": np.int64(9)}, "pregrasp_frame 9 is outside the motion's frames 0..4"),
    "provenance incomplete": ({"provenance_json": np.str_('{"dataset": "x"}')}, "provenance lacks fields"),
    "provenance not json": ({"provenance_json": np.str_("{")}, "provenance_json is not valid JSON"),
    "wrong version": ({"format_version": np.int64(7)}, "format_version is 7, expected 1"),
    "pickled object array": ({"name": np.array([{"a": 1}], dtype=object)}, r"not a valid npz \(ValueError: Object arrays cannot be loaded"),
}


@pytest.mark.parametrize("case", sorted(CORRUPTIONS))
def test_each_corruption_is_rejected_with_its_own_message(tmp_path, case):
    edits, message = CORRUPTIONS[case]
    path = _rewrite(tmp_path, **edits)
    with pytest.raises(ReferenceFormatError, match=message) as error:
        ReferenceMotion.load(path)
    assert str(error.value).startswith(path)


def test_messages_are_distinct():
    assert len({message for _, message in CORRUPTIONS.values()}) == len(CORRUPTIONS)


def test_not_an_npz_and_missing_file(tmp_path):
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ReferenceFormatError, match="junk.npz: not a valid npz"):
        ReferenceMotion.load(tmp_path / "junk.npz")
    with pytest.raises(ReferenceFormatError, match="no such file"):
        ReferenceMotion.load(tmp_path / "absent.npz")


def test_save_leaves_no_partial_file(tmp_path):
    make_reference().save(tmp_path / "r.npz")
    assert [p.name for p in tmp_path.iterdir()] == ["r.npz"]
