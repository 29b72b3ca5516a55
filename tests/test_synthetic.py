import numpy as np
import pytest

from exoglove.references.synthetic import LIFT_M, synthesize, synthesize_demonstration
from exoglove.sim.scene import shared_scene
from exoglove.sim.table import object_clearance_m


@pytest.mark.parametrize("grasp", ["power", "precision"])
def test_synthetic_reference_lifts_and_holds(grasp):
    reference = synthesize("005_tomato_soup_can", grasp)
    assert reference.provenance["synthetic"] is True and reference.provenance["dataset"] == "synthetic"
    lift = reference.object_pos_m[:, 2] - reference.object_pos_m[0, 2]
    assert lift[-1] == pytest.approx(LIFT_M) and lift[: reference.pregrasp_frame + 1].max() == 0
    assert np.all(np.diff(lift) >= -1e-12)
    model = shared_scene("005_tomato_soup_can")
    assert abs(object_clearance_m(model, "005_tomato_soup_can", reference.object_pos_m[0],
                                  reference.object_quat_wxyz[0])) < 1e-4
    assert np.median(reference.retarget_error_m) <= 0.015
    assert np.percentile(reference.retarget_error_m, 95) <= 0.03


def test_grasps_differ_and_scale_with_the_object():
    power = synthesize_demonstration("005_tomato_soup_can", "power")
    precision = synthesize_demonstration("005_tomato_soup_can", "precision")
    wide = synthesize_demonstration("002_master_chef_can", "power")
    held = power.pregrasp_frame + 20
    assert not np.allclose(power.keypoints_m[held], precision.keypoints_m[held])
    def thumb_to_index(d):
        return np.linalg.norm(d.keypoints_m[held, 1] - d.keypoints_m[held, 2])
    assert thumb_to_index(wide) > thumb_to_index(power) + 0.02  # chef can radius 5 cm vs 3.3 cm


def test_unknown_grasp_is_an_error():
    with pytest.raises(ValueError, match="valid grasps are: power, precision"):
        synthesize_demonstration("005_tomato_soup_can", "hook")
