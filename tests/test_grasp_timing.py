"""When and where the grasp happens: the object at rest where the simulator holds it, and the grasp frame that
waits for the recorded hand (subject-01 chef can 141841, whose recorded first pose tips in simulation)."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from exoglove.references.grasp import ARRIVED_M, ExecutableGrasp, grasp_frame
from exoglove.references.grasp_config import METHOD_GRASP, GraspConfig
from exoglove.references.importing import import_references
from exoglove.sim.objects import OBJECT_JOINTS, object_qpos
from exoglove.sim.scene import shared_scene
from exoglove.sim.table import settled_pose


@pytest.fixture(scope="module")
def lying_chef(paper_sequences, tmp_path_factory):
    """Chef can 141841 imported by the keypoint IK only (the can lies on its side, recorded 15° off its rest)."""
    [source] = [p for p in paper_sequences if "141841" in p.name]
    [result], _ = import_references([source], tmp_path_factory.mktemp("lying"), progress=False)
    return result.reference


def _drift_m(model, name, pos_m, quat_wxyz, seconds=1.0) -> float:
    """How far the object's centre of mass moves in ``seconds`` left alone on the table from the given pose."""
    alone = shared_scene(name)
    data = mujoco.MjData(alone)
    adr = alone.jnt_qposadr[alone.joint(OBJECT_JOINTS[0]).id]
    data.qpos[:3] = [0.0, 0.0, alone.jnt_range[alone.joint("ARTz").id][1]]  # the hand up and out of the way
    data.qpos[adr:adr + 6] = object_qpos(pos_m, quat_wxyz)
    data.ctrl[:6] = data.qpos[:6]
    mujoco.mj_forward(alone, data)
    start = data.xipos[alone.body(name).id].copy()
    for _ in range(int(seconds / alone.opt.timestep)):
        mujoco.mj_step(alone, data)
    return float(np.linalg.norm(data.xipos[alone.body(name).id] - start))


def test_a_recorded_first_pose_that_tips_is_settled_into_one_the_simulator_holds(lying_chef):
    reference, model = lying_chef, shared_scene(lying_chef.object_name)
    assert _drift_m(model, reference.object_name, reference.object_pos_m[0], reference.object_quat_wxyz[0]) > 0.005
    pos, quat = settled_pose(model, reference.object_name, reference.object_pos_m[0], reference.object_quat_wxyz[0])
    assert _drift_m(model, reference.object_name, pos, quat) < 0.002
    # at the recorded place: the can rolls about its axis while it settles, not across the table
    assert np.linalg.norm(pos - reference.object_pos_m[0]) < 0.01


def test_the_object_rests_until_the_grasp_and_then_moves_as_recorded(lying_chef):
    builder = ExecutableGrasp(lying_chef, GraspConfig(object_rests_until_grasp=True))
    g = grasp_frame(lying_chef)
    rested = builder.rested(g)
    assert np.all(rested.object_pos_m[:g + 1] == rested.object_pos_m[0])
    assert np.all(rested.object_quat_wxyz[:g + 1] == rested.object_quat_wxyz[0])
    np.testing.assert_allclose(rested.object_pos_m[g:] - rested.object_pos_m[g],
                               lying_chef.object_pos_m[g:] - lying_chef.object_pos_m[g], atol=1e-12)
    recorded = Rotation.from_quat(lying_chef.object_quat_wxyz[:, [1, 2, 3, 0]])
    moved = Rotation.from_quat(rested.object_quat_wxyz[:, [1, 2, 3, 0]])
    since_recorded = (recorded[g:] * recorded[g].inv()).as_matrix()
    since_rested = (moved[g:] * moved[g].inv()).as_matrix()
    np.testing.assert_allclose(since_rested, since_recorded, atol=1e-9)


def test_the_grasp_frame_waits_for_the_recorded_hand_but_not_past_the_lift(lying_chef):
    config = GraspConfig(grasp_waits_for_hand=True)
    builder = ExecutableGrasp(lying_chef, config)
    earliest = grasp_frame(lying_chef, config)
    g = builder.hand_arrival_frame(earliest)
    rise = lying_chef.object_pos_m[:, 2] - lying_chef.object_pos_m[0, 2]
    lifted = int(np.argmax(rise > config.lift_onset_m))
    assert earliest <= g <= lifted - config.lead_frames
    scene = builder.scene
    scene.place(lying_chef.hand_qpos[g], builder.poses[g])
    thumb = [group for group in scene.contact_groups if int(scene.model.geom_bodyid[group[0]]) in scene.thumb]
    assert min(scene.distance(geom, scene.object_geoms) for group in thumb for geom in group) <= ARRIVED_M
    # the method's base keeps the motion-onset frame; the search's candidates choose
    assert not METHOD_GRASP.grasp_waits_for_hand and not METHOD_GRASP.object_rests_until_grasp
