import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from exoglove.references.align import align_to_scene, body_origin_from_centre
from exoglove.references.importers.dexycb import DEXYCB_OBJECTS, load_dexycb
from exoglove.references.importers.myodex import load_myodex
from exoglove.references.importers.vividex import load_vividex
from exoglove.references.importing import expand_sources, import_references
from exoglove.references.keypoints import DEXYCB_JOINTS
from exoglove.references.motion import Demonstration, ReferenceFormatError, ReferenceMotion
from exoglove.references.retarget import forward_keypoints_m
from exoglove.sim.assets import myodex_motions_dir

FRAMES, SERIALS = 12, ("836212060125", "839512060362")
OBJECT = "005_tomato_soup_can"


def _matrix(rotation: Rotation, translation) -> list[float]:
    return np.hstack([rotation.as_matrix(), np.reshape(translation, (3, 1))]).ravel().tolist()


@pytest.fixture()
def known_motion():
    """21 hand joints and an object pose in the table frame, moving and rotating."""
    t = np.arange(FRAMES)[:, None]
    rng = np.random.default_rng(1)
    hand = 0.05 * rng.normal(size=(21, 3)) + [0.0, -0.12, 0.06]
    joints = hand[None] + t[..., None] * np.array([0.0, 0.004, 0.01])
    centre = np.array([0.3, 0.1, 0.05]) + np.where(t > 4, (t - 4) * [0.0, 0.0, 0.02], 0.0)
    rotation = Rotation.from_rotvec(np.outer(np.arange(FRAMES), [0.0, 0.0, 0.05]))
    return joints, centre, rotation


@pytest.fixture()
def dexycb_sequence(tmp_path, known_motion):
    """A DexYCB-layout sequence written from the known motion, seen by two cameras."""
    joints, centre, rotation = known_motion
    tag = (Rotation.from_euler("xyz", [2.2, 0.1, -0.4]), np.array([0.1, 0.3, 0.9]))
    cameras = {s: (Rotation.from_euler("xyz", e), np.array(p)) for s, e, p in
               zip(SERIALS, ([0.0, 0.0, 0.0], [0.3, -0.5, 0.2]), ([0, 0, 0], [0.4, -0.1, 0.2]))}
    calib = tmp_path / "calibration" / "extrinsics_20200702_151821"
    calib.mkdir(parents=True)
    extrinsics = {s: _matrix(r, p) for s, (r, p) in cameras.items()} | {"apriltag": _matrix(*tag)}
    (calib / "extrinsics.yml").write_text(yaml.safe_dump({"extrinsics": extrinsics, "master": SERIALS[0]}))
    sequence = tmp_path / "20200709-subject-01" / "20200709_142853"
    sequence.mkdir(parents=True)
    meta = {"serials": list(SERIALS), "num_frames": FRAMES, "extrinsics": "20200702_151821",
            "ycb_ids": [1, DEXYCB_OBJECTS.index(OBJECT) + 1], "ycb_grasp_ind": 1,
            "mano_sides": ["right"], "mano_calib": ["mano_20200709"]}
    (sequence / "meta.yml").write_text(yaml.safe_dump(meta))
    to_master = lambda p: tag[0].apply(p) + tag[1]  # noqa: E731
    pose_y = np.zeros((FRAMES, 2, 7))
    pose_y[:, 1, :4] = (tag[0] * rotation).as_quat()
    pose_y[:, 1, 4:] = to_master(centre)
    np.savez(sequence / "pose.npz", pose_y=pose_y, pose_m=np.zeros((FRAMES, 1, 51)))
    for serial, (cam_rotation, cam_position) in cameras.items():
        (sequence / serial).mkdir()
        for frame in range(FRAMES):
            in_camera = cam_rotation.inv().apply(to_master(joints[frame]) - cam_position)
            if serial == SERIALS[1] and frame % 3 == 0:
                in_camera[:] = -1  # this camera lost the hand: the other one labels it
            np.savez(sequence / serial / f"labels_{frame:06d}.npz", joint_3d=in_camera[None],
                     pose_y=np.zeros((2, 3, 4)))
    return sequence


def test_dexycb_import_reproduces_the_known_motion(dexycb_sequence, known_motion):
    joints, centre, rotation = known_motion
    quat = rotation.as_quat()[:, [3, 0, 1, 2]]
    expected = align_to_scene(Demonstration(
        name="x", object_name=OBJECT, time_s=np.arange(FRAMES) / 30, keypoint_names=DEXYCB_JOINTS,
        keypoints_m=joints, object_pos_m=body_origin_from_centre(OBJECT, centre, quat),
        object_quat_wxyz=quat, pregrasp_frame=0, provenance={}))
    demo = load_dexycb(dexycb_sequence)
    assert demo.object_name == OBJECT and demo.keypoint_names == DEXYCB_JOINTS
    np.testing.assert_allclose(demo.keypoints_m, expected.keypoints_m, atol=1e-9)
    np.testing.assert_allclose(demo.object_pos_m, expected.object_pos_m, atol=1e-9)
    assert np.allclose(np.abs(np.sum(demo.object_quat_wxyz * quat, axis=1)), 1, atol=1e-12)
    assert demo.pregrasp_frame == 4  # the object starts moving after frame 4
    np.testing.assert_allclose(demo.time_s, np.arange(FRAMES) / 30)


def test_dexycb_sequence_imports_through_the_cli_path(dexycb_sequence, tmp_path):
    [result], skipped = import_references([dexycb_sequence], tmp_path / "out", progress=False)
    assert skipped == []
    assert result.source_format == "dexycb-raw"
    loaded = ReferenceMotion.load(result.path)
    assert loaded.keypoints_m.shape == (FRAMES, 21, 3)


def test_dexycb_missing_calibration_names_the_file(dexycb_sequence):
    calib = dexycb_sequence.parents[1] / "calibration" / "extrinsics_20200702_151821" / "extrinsics.yml"
    calib.unlink()
    with pytest.raises(ReferenceFormatError, match="extrinsics.yml: no such file"):
        load_dexycb(dexycb_sequence)


def test_dexycb_frame_count_mismatch(dexycb_sequence):
    meta = yaml.safe_load((dexycb_sequence / "meta.yml").read_text())
    (dexycb_sequence / "meta.yml").write_text(yaml.safe_dump({**meta, "num_frames": FRAMES + 1}))
    with pytest.raises(ReferenceFormatError, match="meta.yml says num_frames = 13"):
        load_dexycb(dexycb_sequence)


def test_myodex_motion_keypoints_are_its_forward_kinematics():
    path = myodex_motions_dir() / "MyoHand_cylindermedium_lift.npz"
    reference = load_myodex(path)
    raw = np.load(path)
    assert reference.object_name == "cylindermedium" and reference.fps == pytest.approx(50)
    np.testing.assert_array_equal(reference.hand_qpos, raw["robot"])
    np.testing.assert_allclose(reference.keypoints_m, forward_keypoints_m(raw["robot"]))
    np.testing.assert_allclose(reference.object_pos_m, raw["object"][:, :3])


def test_vividex_file_errors_name_file_and_field(tmp_path, paper_sequences):
    arrays = dict(np.load(paper_sequences[0]))
    del arrays["robot_jpos"]
    np.savez(tmp_path / "broken.npz", **arrays, hand=np.zeros(2))
    with pytest.raises(ReferenceFormatError, match=r"broken.npz: missing keys \['robot_jpos'\]"):
        load_vividex(tmp_path / "broken.npz")
    arrays = dict(np.load(paper_sequences[0]))
    arrays["object_translation"] = arrays["object_translation"][:-1]
    np.savez(tmp_path / "short.npz", **arrays)
    with pytest.raises(ReferenceFormatError, match="short.npz: object_translation has shape"):
        load_vividex(tmp_path / "short.npz")


def test_unrecognised_input_is_rejected(tmp_path):
    np.savez(tmp_path / "other.npz", something=np.zeros(3))
    with pytest.raises(ReferenceFormatError, match="format not recognised; supported: dexycb-trajectory"):
        import_references([tmp_path / "other.npz"], tmp_path / "out", progress=False, strict=True)
    # Without --strict a batch goes on past it: the file is refused with its reason, nothing written for it.
    results, [refused] = import_references([tmp_path / "other.npz"], tmp_path / "out", progress=False)
    assert results == [] and refused.object_name is None and refused.reason.startswith("format not recognised")
    assert refused.message.startswith(f"{tmp_path / 'other.npz'}: refused: format not recognised")
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
    with pytest.raises(ReferenceFormatError, match="no such file or folder"):
        expand_sources([tmp_path / "absent"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReferenceFormatError, match="holds no recordings"):
        expand_sources([tmp_path / "empty"])
