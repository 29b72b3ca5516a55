import mujoco
import numpy as np
import pytest

from exoglove.sim.objects import OBJECT_JOINTS, PAPER_OBJECTS, UnknownObjectError, catalogue, object_qpos
from exoglove.sim.scene import ARM_JOINTS, FINGERTIP_SITES, WRIST_BODY, build_scene, shared_scene
from exoglove.sim.table import TABLE_BODY, object_clearance_m, table_top_geom

YCB_MASS_KG = {"002_master_chef_can": 0.414, "004_sugar_box": 0.514, "005_tomato_soup_can": 0.349,
               "006_mustard_bottle": 0.431, "007_tuna_fish_can": 0.171, "008_pudding_box": 0.187}


def test_catalogue_holds_the_paper_objects():
    assert set(PAPER_OBJECTS) <= set(catalogue())


@pytest.mark.parametrize("name", catalogue())
def test_scene_compiles_like_myodm(name):
    model = shared_scene(name)
    assert (model.nq, model.nv, model.nu, model.na, model.ntendon) == (35, 35, 45, 39, 39)
    joints = [model.joint(i).name for i in range(model.njnt)]
    assert tuple(joints[:6]) == ARM_JOINTS and tuple(joints[-6:]) == OBJECT_JOINTS
    assert sum(model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE) == 39
    model.body(WRIST_BODY), [model.site(s) for s in FINGERTIP_SITES]
    # resting on the table top at the spawn point, neither floating nor penetrating
    assert abs(object_clearance_m(model, name, np.zeros(3), [1, 0, 0, 0])) < 2e-3


@pytest.mark.parametrize("name", sorted(YCB_MASS_KG))
def test_object_mass_is_the_ycb_mass(name):
    model = shared_scene(name)
    body = model.body(name).id
    assert model.body_subtreemass[body] == pytest.approx(YCB_MASS_KG[name], abs=2e-3)


def test_object_joints_move_the_object_as_myodm():
    model = shared_scene("004_sugar_box")
    data = mujoco.MjData(model)
    quat = np.array([np.cos(0.3), np.sin(0.3) / np.sqrt(2), 0.0, np.sin(0.3) / np.sqrt(2)])
    start = model.jnt_qposadr[model.joint("OBJTx").id]
    data.qpos[start:start + 6] = object_qpos(np.array([0.1, -0.2, 0.3]), quat)
    mujoco.mj_kinematics(model, data)
    body = model.body("004_sugar_box").id
    np.testing.assert_allclose(data.xpos[body], [0.1, -0.2, 0.3], atol=1e-12)
    assert abs(abs(np.dot(data.xquat[body], quat)) - 1) < 1e-12


def test_unknown_object_lists_the_valid_ones():
    with pytest.raises(UnknownObjectError, match="'999_rubber_duck'.*valid objects are: 002_master_chef_can"):
        build_scene("999_rubber_duck")


def test_hand_only_scene_has_29_dofs():
    assert build_scene(None).nq == 29


def test_arm_mount_is_a_stiff_gravity_compensated_positioner():
    from exoglove.sim.scene import MOUNT_GAIN_SCALE

    model = shared_scene(None)
    assert model.body_mass[model.body("full_body").id] < 0.01
    mount = model.jnt_bodyid[model.joint("ARTx").id]
    carried = model.body_rootid == model.body_rootid[mount]
    assert (model.body_gravcomp[carried] == 1.0).all()
    assert 3.0 < model.body_subtreemass[mount] < 8.0  # arm bones and hand, no 77 kg mesh
    np.testing.assert_allclose(model.actuator_gainprm[:3, 0], 175 * MOUNT_GAIN_SCALE)
    # at rest with the mount's targets at its pose, gravity moves nothing
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=250)
    np.testing.assert_allclose(data.qpos[:6], 0.0, atol=1e-4)


def test_zero_action_follows_a_recorded_reach_with_the_wrist(paper_sequences):
    from exoglove.envs.tracking import TrackingEnv
    from exoglove.references.importers.vividex import load_vividex
    from exoglove.references.retarget import retarget
    from exoglove.tasks.config import TrackingConfig

    tomato = next(p for p in paper_sequences if "005_tomato" in p.name)
    env = TrackingEnv(retarget(load_vividex(tomato)), TrackingConfig().with_fields(terminate_object_error_m=None,
                                                                      terminate_wrist_object_m=None))
    env.reset(seed=0)
    wrist_errors = []
    for _ in range(env.schedule.steps - 1):  # the approach covers ≈25 cm in 0.6 s
        env.step(np.zeros(45, np.float32))
        wrist_errors.append(env.measure().keypoint_errors_m[0])
    assert np.median(wrist_errors) < 0.03 and max(wrist_errors) < 0.08


def _mount_lag_m(mount: str) -> float:
    """Largest distance of the mount's slides from the reference arm pose, zero action, synthetic grasp."""
    from exoglove.envs.oracles import oracle_task
    from exoglove.envs.tracking import TrackingEnv
    from exoglove.references.synthetic import synthesize
    from exoglove.tasks.config import TrackingConfig

    env = TrackingEnv(synthesize("005_tomato_soup_can"), oracle_task(TrackingConfig().with_fields(mount=mount)))
    env.reset(seed=0)
    lag, done = [], False
    while not done:
        _, _, terminated, truncated, info = env.step(np.zeros(45, dtype=np.float32))
        lag.append(np.linalg.norm(env.data.qpos[:3] - env.schedule.hand_qpos[info["reference_step"], :3]))
        done = terminated or truncated
    return max(lag)


def test_the_positioner_mount_follows_the_reference_arm_pose_within_millimetres():
    from exoglove.sim.scene import POSITIONER_ARMATURE, shared_scene

    model = shared_scene("005_tomato_soup_can", mount="positioner")
    np.testing.assert_array_equal(model.dof_armature[:6], POSITIONER_ARMATURE)
    positioner, actuated = _mount_lag_m("positioner"), _mount_lag_m("actuated")
    assert positioner < 0.01 and positioner < 0.5 * actuated, (positioner, actuated)


def test_the_mjx_collision_variant_keeps_only_what_mjx_can_collide():
    from mujoco import mjx

    base, variant = shared_scene("005_tomato_soup_can"), shared_scene("005_tomato_soup_can", collision="mjx")
    colliding = lambda m: {g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]}  # noqa: E731
    ellipsoids = [g for g in colliding(base) if base.geom_type[g] == mujoco.mjtGeom.mjGEOM_ELLIPSOID]
    assert len(ellipsoids) == 5
    for g in ellipsoids:
        assert variant.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert variant.geom_size[g, 0] == base.geom_size[g].min()
    base_data, variant_data = mujoco.MjData(base), mujoco.MjData(variant)
    mujoco.mj_kinematics(base, base_data)
    mujoco.mj_kinematics(variant, variant_data)
    base_top, top = table_top_geom(base), table_top_geom(variant)
    assert variant.geom_type[top] == mujoco.mjtGeom.mjGEOM_PLANE
    assert variant_data.geom_xpos[top, 2] == pytest.approx(base_data.geom_xpos[base_top, 2] + base.geom_size[base_top, 2])
    table = variant.body(TABLE_BODY).id
    assert [g for g in colliding(variant) if variant.geom_bodyid[g] == table] == [top]
    assert colliding(variant) == colliding(base) - {g for g in colliding(base) if base.geom_bodyid[g] == table} | {top}
    mjx.put_model(variant)  # MJX accepts the variant, not the scene it comes from
    with pytest.raises(NotImplementedError):
        mjx.put_model(base)


def _rollout(task, reference, steps: int = 91) -> tuple[np.ndarray, dict, int]:
    """Object centre of mass per step under action 0 (the task's feed-forward), the last info, and the
    most digits that touched the object at once."""
    from exoglove.envs.tracking import TrackingEnv

    env = TrackingEnv(reference, task)
    env.reset(seed=0)
    positions, info, digits = [], {}, 0
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        positions.append(env.data.xipos[env.scene_index.object_com].copy())
        digits = max(digits, env.contacts()[0])
        if terminated or truncated:
            break
    return np.array(positions), info, digits


@pytest.fixture(scope="module")
def grip_task():
    """The committed tomato-can policy's task (positioner mount, grip contacts, CMC feed-forward),
    terminations off."""
    from exoglove.tasks.cmc import CMCConfig
    from exoglove.tasks.config import TrackingConfig

    return TrackingConfig().with_fields(mount="positioner", contact="grip", arm_offset_scale=0.02, feedforward="cmc",
                          feedforward_cmc=CMCConfig(finger_kp=10.0, finger_kd=0.04), demo_targets="reference_hand",
                          terminate_object_error_m=None, terminate_wrist_object_m=None)


def test_the_solver_tolerance_option_changes_the_compiled_model_and_the_default_does_not():
    from exoglove.sim.scene import PhysicsConfig
    from exoglove.tasks.config import TrackingConfig, task_scene

    plain = build_scene("005_tomato_soup_can")
    assert plain.opt.tolerance == build_scene("005_tomato_soup_can", physics=PhysicsConfig()).opt.tolerance == 1e-8
    assert build_scene("005_tomato_soup_can", physics=PhysicsConfig(solver_tolerance=1e-6)).opt.tolerance == 1e-6
    task = TrackingConfig().with_fields(physics=PhysicsConfig(solver_tolerance=1e-6))
    assert task_scene("005_tomato_soup_can", task).opt.tolerance == 1e-6  # the environments' scene has it
    assert task_scene("005_tomato_soup_can", TrackingConfig()).opt.tolerance == 1e-8


def test_a_looser_solver_tolerance_keeps_a_grasp_rollout_within_5_mm(grip_task):
    import dataclasses

    from exoglove.references.synthetic import synthesize
    from exoglove.sim.scene import PhysicsConfig

    reference = synthesize("005_tomato_soup_can")
    before, before_info, digits = _rollout(grip_task, reference)
    after, after_info, _ = _rollout(grip_task.with_fields(physics=PhysicsConfig(solver_tolerance=1e-6)), reference)
    deviation_m = np.linalg.norm(after - before, axis=1)
    assert digits >= 2 and before[:, 2].max() - before[0, 2] > 0.003  # the feed-forward grasps and moves the can
    assert len(after) == len(before) == reference.frames
    assert 0 < deviation_m.max() < 0.005  # it changes the physics, by millimetres
    assert abs(after_info["success_rate"] - before_info["success_rate"]) <= 0.05


@pytest.mark.parametrize("tolerance", [0.0, 1.0, -1e-6])
def test_a_solver_tolerance_outside_0_1_is_refused_when_the_scene_is_built(tolerance):
    from exoglove.errors import UserError
    from exoglove.sim.scene import PhysicsConfig

    with pytest.raises(UserError, match=r"--solver-tolerance \(physics\.solver_tolerance\) must be in \(0, 1\)"):
        build_scene("005_tomato_soup_can", physics=PhysicsConfig(solver_tolerance=tolerance))


def test_the_actuator_mount_reach_widens_each_mount_joint_to_its_actuator_range():
    """ARTz's myodm range (±0.1 m) binds the 18–27 cm lifts; ``mount_reach="actuators"`` gives each mount
    joint its position actuator's control range (never less) and changes nothing else."""
    model, wide = build_scene("005_tomato_soup_can"), build_scene("005_tomato_soup_can", mount_reach="actuators")
    for name in ARM_JOINTS:
        low, high = model.joint(name).range
        control = model.actuator(f"A_{name}").ctrlrange
        np.testing.assert_allclose(wide.joint(name).range, [min(low, control[0]), max(high, control[1])])
    np.testing.assert_allclose(model.joint("ARTz").range, [-0.1, 0.1])
    np.testing.assert_allclose(wide.joint("ARTz").range, [-0.5, 0.3])
    arm = [model.joint(name).id for name in ARM_JOINTS]
    others = np.setdiff1d(np.arange(model.njnt), arm)
    np.testing.assert_array_equal(wide.jnt_range[others], model.jnt_range[others])
    np.testing.assert_array_equal(wide.actuator_ctrlrange, model.actuator_ctrlrange)


def test_renders_leave_out_the_table_boxes_that_z_fight_and_the_target_sphere_but_never_change_the_model():
    from exoglove.sim.render import TARGET_SITE, renderable

    model = build_scene("005_tomato_soup_can")
    before = model.geom_rgba.copy(), model.site_rgba.copy()
    copy = renderable(model, 640, 480)
    table = model.body(TABLE_BODY).id
    colliding = [g for g in range(model.ngeom) if model.geom_bodyid[g] == table and model.geom_contype[g]]
    visual = [g for g in range(model.ngeom) if model.geom_bodyid[g] == table and not model.geom_contype[g]]
    assert colliding and visual
    # every collision box of the table lies exactly where a visual one is drawn: the faces would fight for the depth
    mujoco.mj_forward(model, data := mujoco.MjData(model))
    assert table_top_geom(model) in colliding
    assert any(np.allclose(data.geom_xpos[c][2] + model.geom_size[c][2], data.geom_xpos[v][2] + model.geom_size[v][2])
               for c in colliding for v in visual)
    assert np.all(copy.geom_rgba[colliding, 3] == 0) and np.all(copy.geom_rgba[visual, 3] == model.geom_rgba[visual, 3])
    assert copy.site_rgba[model.site(TARGET_SITE).id, 3] == 0
    assert np.array_equal(model.geom_rgba, before[0]) and np.array_equal(model.site_rgba, before[1])
    assert copy.vis.global_.offwidth >= 640 and copy.vis.global_.offheight >= 480
