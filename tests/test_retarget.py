import numpy as np
import pytest

from exoglove.references.importers.vividex import load_vividex
from exoglove.references.retarget import Retargeter, forward_keypoints_m
from exoglove.sim.scene import shared_scene
from exoglove.sim.table import object_clearance_m


@pytest.fixture(scope="module")
def paper_references(paper_sequences):
    retargeter = Retargeter()
    return [retargeter.retarget(load_vividex(path)) for path in paper_sequences]


def test_retargeting_error_bounds_on_subject01(paper_references):
    error = np.concatenate([r.retarget_error_m.ravel() for r in paper_references])
    assert np.median(error) <= 0.015
    assert np.percentile(error, 95) <= 0.03
    for reference in paper_references:  # every sequence on its own stays inside the median bound
        assert np.median(reference.retarget_error_m) <= 0.015, reference.name


def test_forward_kinematics_reproduces_the_keypoints(paper_references):
    for reference in paper_references:
        fk = forward_keypoints_m(reference.hand_qpos)
        distance = np.linalg.norm(fk - reference.tracked_keypoints_m(), axis=-1)
        np.testing.assert_allclose(distance, reference.retarget_error_m, atol=1e-9)
        assert np.median(distance) <= 0.015


def test_object_rests_on_the_table_at_frame_0(paper_references):
    for reference in paper_references:
        model = shared_scene(reference.object_name)
        clearance = object_clearance_m(model, reference.object_name, reference.object_pos_m[0],
                                       reference.object_quat_wxyz[0])
        assert -1e-4 <= clearance <= 1e-3, reference.name
        np.testing.assert_allclose(reference.object_pos_m[0, :2], 0.0, atol=1e-9)


def test_alignment_keeps_hand_object_geometry(paper_sequences):
    raw = np.load(paper_sequences[0])
    demo = load_vividex(paper_sequences[0])
    # the same translation moved hand and object: keypoint differences are unchanged
    np.testing.assert_allclose(demo.keypoints_m[:, 1:] - demo.keypoints_m[:, :1],
                               raw["robot_jpos"][:, 1:] - raw["robot_jpos"][:, :1], atol=1e-6)
    shift = np.array(demo.provenance["scene_translation_m"])
    np.testing.assert_allclose(demo.keypoints_m - shift, raw["robot_jpos"], atol=1e-5)


def test_retargeting_is_deterministic(paper_sequences):
    demo = load_vividex(paper_sequences[4])
    first, second = Retargeter().retarget(demo), Retargeter().retarget(demo)
    assert np.array_equal(first.hand_qpos, second.hand_qpos)
