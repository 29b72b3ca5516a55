"""The holding torque the muscles leave unmet (exoglove.sim.holding) on the committed tomato-can grasp."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from exoglove.references.grasp import ExecutableGrasp
from exoglove.references.grasp_config import METHOD_GRASP
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.holding import HAND_DOFS, HoldingConfig, MuscleHolding
from exoglove.sim.scene import DIGIT_BODIES, HAND_JOINT_GROUPS

REFERENCE = Path(__file__).parents[1] / "models/manipulation/005_tomato_soup_can/references/005_tomato_soup_can-20200709_142853.npz"


@pytest.fixture(scope="module")
def grasp():
    """The grasp posture of the committed tomato reference, its scene placed there, and its contacts."""
    reference = ReferenceMotion.load(REFERENCE)
    builder = ExecutableGrasp(reference, METHOD_GRASP)
    frame = reference.provenance["executable_grasp"]["grasp_frame"]
    builder.choose_contacts(frame)
    scene = builder.scene
    scene.place(reference.hand_qpos[frame], builder.poses[frame])
    contacts = [(body, point, normal) for _, point, normal, body in
                (scene.nearest(group, scene.object_geoms) for group in builder.contact_groups)]
    return scene, contacts


def test_contact_torques_are_the_virtual_work_of_a_unit_normal_force(grasp):
    scene, contacts = grasp
    holding = MuscleHolding(scene.model, scene.object_body)
    body, point, normal = contacts[0]
    torques = holding.contact_torques(scene.data, contacts)
    assert torques.shape == (HAND_DOFS.stop - HAND_DOFS.start, len(contacts))
    rotation = scene.data.xmat[body].reshape(3, 3).copy()
    local = rotation.T @ (point - scene.data.xpos[body])
    start, step, moved = scene.data.qpos.copy(), 1e-6, []
    for dof in range(HAND_DOFS.start, HAND_DOFS.stop):
        scene.data.qpos[:] = start
        scene.data.qpos[dof] += step
        mujoco.mj_kinematics(scene.model, scene.data)
        moved.append(normal @ (scene.data.xpos[body] + scene.data.xmat[body].reshape(3, 3) @ local - point) / step)
    scene.data.qpos[:] = start
    mujoco.mj_kinematics(scene.model, scene.data)
    np.testing.assert_allclose(torques[:, 0], moved, atol=1e-6)
    assert np.abs(torques[:, 0]).max() > 0.01  # the contact does load the hand


def test_muscles_hold_the_posture_at_rest_and_leave_more_unmet_the_harder_it_squeezes(grasp):
    scene, contacts = grasp
    at_rest = MuscleHolding(scene.model, scene.object_body).unmet(scene.data, [])
    assert np.abs(at_rest).max() < 0.01  # N·m: passive forces balanced by the muscles themselves
    unmet = [np.linalg.norm(MuscleHolding(scene.model, scene.object_body, HoldingConfig(grip_ratio=ratio)).unmet(scene.data, contacts))
             for ratio in (1.0, 2.0, 4.0, 8.0)]
    assert all(a < b for a, b in zip(unmet, unmet[1:])), unmet
    assert unmet[-1] > 2 * unmet[0]


def test_what_the_muscles_cannot_hold_in_the_grasp_is_at_the_thumb(grasp):
    scene, contacts = grasp
    unmet = MuscleHolding(scene.model, scene.object_body).unmet(scene.data, contacts)[:HAND_DOFS.stop - HAND_DOFS.start]
    names = [scene.model.joint(scene.model.dof_jntid[dof]).name for dof in range(HAND_DOFS.start, HAND_DOFS.stop)]
    worst = names[int(np.argmax(np.abs(unmet)))]
    assert worst in HAND_JOINT_GROUPS["thumb"], (worst, dict(zip(names, np.round(unmet, 3))))
    assert any(scene.model.body(body).name in DIGIT_BODIES["thumb"] for body, _, _ in contacts)
