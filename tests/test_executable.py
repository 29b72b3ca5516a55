"""Executable references: penetration, the replay and torque-PD oracles, and the executable-grasp stage
on the subject-01 tomato-can sequence whose grasp it makes executable."""

import dataclasses
import json

import numpy as np
import pytest

from cli_runner import exoglove
from exoglove.envs.grasp_search import CANDIDATES, method_task
from exoglove.envs.oracles import HOLD_DRIFT_M, oracle_task, replay, static_hold, torque_pd
from exoglove.references.grasp_config import METHOD_GRASP
from exoglove.references.grasp import GraspConfig, grasp_frame, make_executable
from exoglove.references.importing import import_references
from exoglove.references.penetration import MAX_PENETRATION_M, measure_penetration

pytestmark = pytest.mark.slow  # imports, builds and replays executable grasps


#: The scene the searched grasps are scored on and the residual policies train on.
TASK = method_task()


@pytest.fixture(scope="module")
def retargeted(searched_tomato):
    """The keypoint-IK reference (fingers through the can) and its executable version, found by the grasp
    search (accepted only where it passes re-solved from jittered keypoints and with the can's mass and the
    friction ±20%: the default settings alone gave 2.5 mm / torque PD 100% on one machine and 5.1 mm / 0% on
    another)."""
    plain, executable, _ = searched_tomato
    assert executable.executable
    return plain, executable


def test_keypoint_ik_puts_the_fingers_through_the_can(retargeted):
    plain, _ = retargeted
    assert plain.penetration.max_m > 0.009 and plain.penetrates
    assert "executable_grasp" not in plain.reference.provenance


def test_the_executable_grasp_touches_without_passing_through(retargeted):
    _, executable = retargeted
    reference = executable.reference
    g = reference.provenance["executable_grasp"]["grasp_frame"]
    assert g == grasp_frame(reference)
    depth = executable.penetration
    assert depth.max_m <= MAX_PENETRATION_M  # the 1 mm squeeze target plus the solver's slack
    assert depth.contacts[g] >= 10  # fingers and thumb on the can: a wrap, not a fingertip touch
    assert not depth.in_contact[:g - 5].any()  # the approach keeps its clearance
    # executability costs keypoint accuracy (the MyoHand's palm is longer): recorded, bounded
    assert np.median(reference.retarget_error_m) < 0.035


def test_replay_oracle_carries_a_checked_reference_and_drops_a_penetrating_one(retargeted):
    plain, executable = retargeted
    carried, dropped = replay(executable.reference, TASK), replay(plain.reference, TASK)
    assert carried["lift_success_rate"] >= 0.9 and carried["object_error_max_m"] < 0.025
    from exoglove.tasks.config import TrackingConfig

    # on the actuated mount too (the positioner's damper once made the kinematic hand jump between poses)
    assert replay(executable.reference, TrackingConfig().with_fields(mount_reach="actuators"))["lift_success_rate"] >= 0.9
    assert dropped["lift_success_rate"] <= 0.1
    assert not carried["physics_diverged"]


def test_torque_pd_oracle_lifts_the_executable_grasp(retargeted):
    plain, executable = retargeted
    result = torque_pd(executable.reference, kp=5.0, kd=0.02, squeeze_rad=0.1, config=TASK)
    assert result["lift_success_rate"] >= 0.8 and (result["kp"], result["kd"]) == (5.0, 0.02)
    assert torque_pd(plain.reference)["lift_success_rate"] <= 0.1  # fingers through the can: MyoSuite's contacts drop it
    assert torque_pd(plain.reference, config=TASK)["lift_success_rate"] <= 0.5  # grip contacts hold part of it (34%)


def test_cmc_oracle_runs_once_per_control_step_and_weakness_or_a_penetrating_grasp_drop_the_can(retargeted):
    """Computed muscle control (the residual's feed-forward) on the residual task's scene: no muscle pattern
    carries the penetrating keypoint-IK grasp, nor a hand at a tenth of its strength. (The searched grasp, its
    thumb's holding torque asked of the solve, is one the healthy hand's CMC carries — 100% of the lift phase on
    the developers' machine — and so does the sarcopenic one at half strength, 98%: the tomato can weighs 0.35 kg.
    Sarcopenia costs the lift only where a grasp is at the edge of what the muscles make.)"""
    from exoglove.envs.oracles import cmc
    from exoglove.sim.impairment import Impairment

    plain, executable = retargeted
    observed = []
    healthy = cmc(executable.reference, task=TASK, observe=lambda model, data, step, target: observed.append(step))
    assert (healthy["kp"], healthy["squeeze_rad"]) == (10.0, 0.05) and not healthy["physics_diverged"]
    assert observed == list(range(len(observed))) and len(observed) > 50  # once per control step, in order
    assert cmc(executable.reference, Impairment("a tenth", everything=0.1), TASK)["lift_success_rate"] <= 0.1
    assert cmc(plain.reference, task=TASK)["lift_success_rate"] <= 0.1


def test_ideal_torque_on_every_joint_group_carries_even_the_sarcopenic_hand(retargeted):
    """The levels oracle: where the muscles' torque is replaced by the torque CMC asks for, their
    weakness no longer matters; a hand at a tenth of its strength drops the can (test above)."""
    from exoglove.envs.oracles import cmc
    from exoglove.sim.impairment import SARCOPENIA
    from exoglove.sim.scene import HAND_JOINT_GROUPS

    _, executable = retargeted
    ideal = cmc(executable.reference, SARCOPENIA, TASK, ideal_joint_groups=tuple(HAND_JOINT_GROUPS))
    assert ideal["lift_success_rate"] >= 0.9 and ideal["ideal_joint_groups"] == list(HAND_JOINT_GROUPS)


def test_joint_groups_cover_the_hand_once_and_unknown_names_are_refused():
    from exoglove.envs.oracles import hand_joint_dofs
    from exoglove.tasks.config import TrackingConfig, task_scene
    from exoglove.errors import UserError
    from exoglove.sim.scene import ARM_JOINTS, HAND_JOINT_GROUPS, HAND_QPOS_DIM

    model = task_scene("005_tomato_soup_can", TrackingConfig())
    np.testing.assert_array_equal(hand_joint_dofs(model, tuple(HAND_JOINT_GROUPS)), np.arange(len(ARM_JOINTS), HAND_QPOS_DIM))
    np.testing.assert_array_equal(hand_joint_dofs(model, ("wrist", "pro_sup")), [6, 7, 8])
    with pytest.raises(UserError, match="unknown joint group 'palm'; valid: pro_sup, wrist, thumb"):
        hand_joint_dofs(model, ("palm",))


def test_residual_control_adds_the_policys_muscle_actions_to_the_cmc_feed_forward(retargeted):
    from exoglove.envs.tracking import TrackingEnv
    from exoglove.tasks.config import TrackingConfig

    _, executable = retargeted
    env = TrackingEnv(executable.reference, TASK.with_fields(feedforward="cmc"))
    env.reset(seed=0)
    for _ in range(45):  # into the grasp, where the feed-forward squeezes
        env.step(np.zeros(45))
    action = np.random.default_rng(0).uniform(-1, 1, 45)
    feedforward = env.feedforward_excitations()
    assert feedforward.max() > 0.05
    env.apply_action(action)
    np.testing.assert_allclose(env.data.ctrl[6:45], np.clip(feedforward + 0.5 * action[6:], 0, 1), atol=1e-12)


def test_oracle_task_has_no_terminations_and_no_noise():
    task = oracle_task()
    assert task.termination.terminate_object_error_m is None and task.termination.terminate_wrist_object_m is None
    assert task.observation.obs_noise_std == 0.0 and task.episode.start == "first_frame"


def test_penetration_matches_a_hand_computed_contact(retargeted):
    _, executable = retargeted
    reference = executable.reference
    g = reference.provenance["executable_grasp"]["grasp_frame"]
    import mujoco

    from exoglove.sim.objects import object_collision_geoms
    from exoglove.sim.scene import hand_geoms, shared_scene

    model = shared_scene(reference.object_name)
    data = mujoco.MjData(model)
    data.qpos[:] = reference.scene_qpos(g)
    mujoco.mj_kinematics(model, data)
    deepest = -min(mujoco.mj_geomDistance(model, data, int(h), int(o), 0.05, None)
                   for h in hand_geoms(model) for o in object_collision_geoms(model, reference.object_name))
    assert measure_penetration(reference).depth_m[g] == pytest.approx(deepest, abs=2e-4)


def test_reference_check_prints_penetration_and_both_oracles(retargeted):
    _, executable = retargeted
    out = exoglove("reference", "check", str(executable.path), "--json", check=True).stdout  # on the residual task's scene by default
    result = json.loads(out)
    assert set(result) >= {"name", "object", "penetration_m", "contacts_per_step", "oracles"}
    assert result["penetration_m"]["max"] == pytest.approx(executable.penetration.max_m)
    assert result["oracles"]["replay"]["lift_success_rate"] >= 0.9
    assert set(result["oracles"]["torque_pd"]) >= {"success_rate", "lift_success_rate", "kp", "kd"}
    assert MAX_PENETRATION_M == 0.003
    assert 0.0 <= result["thumb_torque_unmet_share"] <= 1.0  # the thumb's holding torque the muscles cannot make
    assert result["static_hold"]["held"] and len(result["static_hold"]["drift_m"]) == 3


#: A reference shipped with a committed model (its exact grasp on every machine): tomato 142853, thumb-refined.
SHIPPED_TOMATO = ("models/manipulation-thumb-refined/005_tomato_soup_can/005_tomato_soup_can-20200709_142853/references/"
                  "005_tomato_soup_can-20200709_142853.npz")


def test_static_hold_keeps_a_shipped_grasp_under_changed_physics_and_drops_it_from_an_open_hand():
    from exoglove.envs.perturbations import perturbed_model
    from exoglove.references.motion import ReferenceMotion
    from exoglove.sim.scene import FINGER_FLEXION_JOINTS, shared_scene

    reference = ReferenceMotion.load(SHIPPED_TOMATO)
    for mass, friction in ((1.0, 1.0), (1.2, 1.0), (1.0, 0.8)):
        hold = static_hold(reference, TASK, perturbed_model(reference.object_name, TASK, mass, friction))
        assert hold["held"] and max(hold["drift_m"]) < 0.5 * HOLD_DRIFT_M, (mass, friction, hold)
        assert hold["frames"][0] == reference.provenance["executable_grasp"]["grasp_frame"]
    model = shared_scene(None)
    flexion = [model.jnt_qposadr[model.joint(j).id] for j in FINGER_FLEXION_JOINTS]
    opened = reference.hand_qpos.copy()
    opened[:, flexion] = 0.0  # fingers straight: the thumb alone against the can
    dropped = static_hold(dataclasses.replace(reference, hand_qpos=opened), TASK)
    assert not dropped["held"] and min(dropped["drift_m"]) > 5 * HOLD_DRIFT_M, dropped


def _free_hand_flexion(frames: int = 30):
    """A reference in which the hand, away from the object, closes all four fingers together (0.6 rad
    on each flexion joint on a cosine ramp over one second): a motion muscles can make."""
    import dataclasses

    from exoglove.references.synthetic import synthesize
    from exoglove.sim.scene import FINGER_FLEXION_JOINTS, shared_scene

    reference = synthesize("005_tomato_soup_can")
    model = shared_scene(None)
    flexion = [model.jnt_qposadr[model.joint(j).id] for j in FINGER_FLEXION_JOINTS]
    qpos = np.repeat(reference.hand_qpos[:1], frames, axis=0)
    qpos[:, flexion] += 0.6 * (0.5 - 0.5 * np.cos(np.pi * np.arange(frames) / (frames - 1)))[:, None]
    hold = lambda values: np.repeat(values[:1], frames, axis=0)  # noqa: E731
    return dataclasses.replace(reference, name="free-hand-flexion", time_s=reference.time_s[:frames],
                               keypoints_m=hold(reference.keypoints_m), object_pos_m=hold(reference.object_pos_m),
                               object_quat_wxyz=hold(reference.object_quat_wxyz), hand_qpos=qpos,
                               retarget_error_m=np.zeros((frames, 6)), pregrasp_frame=0)


def test_cmc_tracks_a_free_hand_closing_far_better_than_no_excitation():
    from exoglove.envs.oracles import cmc
    from exoglove.envs.oracles import run_oracle
    from exoglove.sim.scene import shared_scene

    from exoglove.tasks.cmc import CMCConfig
    from exoglove.tasks.config import TrackingConfig

    reference = _free_hand_flexion()
    tracked = cmc(reference, task=TrackingConfig().with_fields(feedforward_cmc=CMCConfig()))["hand_joint_error_rad"]  # kp 5

    def no_excitation(data, step, target, velocity):
        data.ctrl[:6], data.ctrl[6:] = target[:6], 0.0

    passive = run_oracle(reference, shared_scene(reference.object_name), no_excitation)["hand_joint_error_rad"]
    # stated bound: median joint error under 0.03 rad; the DIP joints lag most (up to ~0.4 rad: FDP
    # also flexes PIP and MCP, the weakest direction of the MyoHand's finger torques)
    assert tracked["median"] < 0.03
    assert tracked["p95"] < 0.6 * passive["p95"]


def test_cmc_excitations_supply_the_torque_they_promise():
    """The static optimisation's torque model is MuJoCo's own: with the activation set to the
    solution, the muscles' joint torques equal desired − unmet."""
    import mujoco

    from exoglove.tasks.cmc import HAND_DOFS, ComputedMuscleControl
    from exoglove.references.synthetic import synthesize
    from exoglove.sim.scene import shared_scene

    model = shared_scene("005_tomato_soup_can")
    data = mujoco.MjData(model)
    reference = synthesize("005_tomato_soup_can")
    data.qpos[:29] = reference.hand_qpos[0]
    mujoco.mj_forward(model, data)
    control = ComputedMuscleControl(model)
    target = reference.hand_qpos[0].copy()
    target[HAND_DOFS] += 0.05
    desired = control.desired_torque(data, target, np.zeros(29))
    excitation = control.excitations(data, target, np.zeros(29))
    assert excitation.shape == (39,) and excitation.min() >= 0.0 and excitation.max() <= 1.0
    activation = control.last_activation
    data.act[control.act_index] = activation
    mujoco.mj_fwdActuation(model, data)
    np.testing.assert_allclose(data.qfrc_actuator[HAND_DOFS], desired - control.unmet_torque_nm, atol=1e-9)


def test_cmc_planning_with_the_healthy_muscles_asks_a_weakened_hand_for_the_healthy_hands_activations():
    """``CMCConfig(strength="healthy")`` on a sarcopenic scene solves the healthy scene's problem (the same
    activations to 1e-6, so the weakened muscles give half the active force: what the glove must add);
    planning with the scene's own weakened muscles asks for more."""
    import mujoco

    from exoglove.references.synthetic import synthesize
    from exoglove.sim.impairment import SARCOPENIA, muscle_factors
    from exoglove.sim.scene import shared_scene
    from exoglove.tasks.cmc import HAND_DOFS, CMCConfig, ComputedMuscleControl
    from exoglove.tasks.config import TrackingConfig, task_scene

    reference = synthesize("005_tomato_soup_can")
    target = reference.hand_qpos[0].copy()
    target[HAND_DOFS] += 0.05
    activations = {}
    for name, model, config in (("healthy", shared_scene("005_tomato_soup_can"), CMCConfig()),
                                ("plans healthy", task_scene("005_tomato_soup_can", TrackingConfig(), SARCOPENIA),
                                 CMCConfig(strength="healthy")),
                                ("plans weakened", task_scene("005_tomato_soup_can", TrackingConfig(), SARCOPENIA), CMCConfig())):
        data = mujoco.MjData(model)
        data.qpos[:29] = reference.hand_qpos[0]
        data.act[:] = 0.2
        mujoco.mj_forward(model, data)
        control = ComputedMuscleControl(model, config, muscle_factors=muscle_factors(model, SARCOPENIA))
        control.excitations(data, target, np.zeros(29))
        activations[name] = control.last_activation
    np.testing.assert_allclose(activations["plans healthy"], activations["healthy"], atol=1e-6)
    assert activations["plans weakened"].sum() > 1.1 * activations["healthy"].sum()  # within one step's reach


def test_grip_contacts_are_an_elliptic_cone_with_impratio_10():
    import mujoco

    from exoglove.sim.scene import GRIP_IMPRATIO, shared_scene

    grip, plain = shared_scene("005_tomato_soup_can", contact="grip"), shared_scene("005_tomato_soup_can")
    assert grip.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and grip.opt.impratio == GRIP_IMPRATIO
    assert plain.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL and plain.opt.impratio == 1.0


def test_with_grip_contacts_the_chef_can_grasp_no_longer_slips(paper_sequences, tmp_path):
    """The executable chef-can grasp 141754 (the search's choice on one machine: squeeze 2 mm, contact weight 40)
    slips with MyoSuite's soft friction and carries the can with friction constraints as hard as MuJoCo advises
    for grasping — re-solved from 10 µm-jittered keypoints too (9–16% vs 100% on three solves)."""
    from exoglove.config import from_dict
    from exoglove.envs.perturbations import jittered
    from exoglove.tasks.config import TrackingConfig

    [source] = [p for p in paper_sequences if "141754" in p.name]
    [plain], _ = import_references([source], tmp_path, progress=False)
    grasp = from_dict(GraspConfig, CANDIDATES[2], base=METHOD_GRASP)
    for reference in (plain.reference, jittered(plain.reference, 5, 1e-5)):
        executable = make_executable(reference, grasp)
        slips = replay(executable, TrackingConfig().with_fields(mount_reach="actuators"))
        grips = replay(executable, TrackingConfig().with_fields(mount_reach="actuators", contact="grip"))
        assert slips["lift_success_rate"] < 0.3
        assert grips["lift_success_rate"] >= 0.9 and grips["object_error_max_m"] < 0.025


def test_the_shipped_demo_grasp_is_executable_under_the_searchs_perturbations():
    """The demo's reference as the package ships it (the default settings' grasp made on the developers' machine;
    re-solved, it sat 2.998 mm deep on one machine and replayed 73% of the lift on another) passes the check on
    every machine: penetration within 3 mm, replay and torque PD carry the can, and the replay still carries it with
    the can 20% heavier and the friction 20% lower — where the scripted grasp before it was made executable goes
    more than 1 cm into the can and carries a quarter of the lift at most. (That the search makes a grasp executable:
    ``tests/test_grasp_search.py``.)"""
    from exoglove.envs.perturbations import perturbed_model
    from exoglove.references.motion import ReferenceMotion
    from exoglove.references.synthetic import shipped_grasp, synthesize
    from exoglove.training.tasks import TASKS

    reference = ReferenceMotion.load(shipped_grasp("005_tomato_soup_can"))
    task = oracle_task(TASKS["residual"].tracking)  # the demo's scene
    plain = synthesize("005_tomato_soup_can")
    assert measure_penetration(plain).max_m > 0.01 and replay(plain, task)["lift_success_rate"] <= 0.5
    assert measure_penetration(reference).max_m <= MAX_PENETRATION_M
    assert replay(reference, task)["lift_success_rate"] >= 0.9
    assert torque_pd(reference, config=task)["lift_success_rate"] >= 0.8
    harder = perturbed_model(reference.object_name, task, mass_scale=1.2, friction_scale=0.8)
    assert replay(reference, task, model=harder)["lift_success_rate"] >= 0.9


def test_an_approach_lifted_clear_of_the_table_keeps_the_forearm_on_its_reference(paper_sequences, tmp_path):
    """The chef can's keypoint-IK approach brushes the table (between frames 0 and 2); the contact
    turns the forearm (pro_sup 0.3 -> 2.3 rad, no supinator turns it back) and the grasp is lost.
    Lifted by the arm mount to 2 cm clearance, the approach keeps it, and with ideal fingers the
    muscle-driven forearm and wrist follow the reference (measured p95 joint error 1.01 -> 0.07 rad)."""
    from exoglove.envs.oracles import cmc
    from exoglove.tasks.config import TrackingConfig
    from exoglove.references.grasp import ExecutableGrasp

    [source] = [p for p in paper_sequences if "141754" in p.name]
    [plain], _ = import_references([source], tmp_path, progress=False)
    config = GraspConfig(approach_lift_clearance_m=0.02)
    builder = ExecutableGrasp(plain.reference, config)
    approach = builder.approach(grasp_frame(plain.reference, config) - config.touch_frames - config.closing_frames)
    lift = approach[:, 2] - ExecutableGrasp(plain.reference).approach(len(approach) - 1)[:, 2]
    # the recorded hand starts beside the table's edge, below its top, where the mount cannot lift it:
    # the approach waits at the first clear frame
    start = next(f for f in range(len(approach)) if not np.array_equal(approach[f], approach[0])) - 1
    assert start >= 2 and builder.clearing_lift_m(0, approach[0], approach[1]) == 0.0
    assert lift[-1] == 0.0 and lift[start:].max() > 0.02 and np.all(lift[start:] >= 0.0)
    full = np.arange(start, len(approach) - 1 - 2 * int(config.approach_lift_smoothing_frames))
    assert min(builder.table_distance_m(f, approach[f]) for f in full) >= 0.019
    task = TrackingConfig().with_fields(mount="positioner", contact="grip")
    fingers = ("thumb", "index", "middle", "ring", "little")
    brushing = cmc(make_executable(plain.reference), task=task, ideal_joint_groups=fingers)
    lifted = cmc(make_executable(plain.reference, config), task=task, ideal_joint_groups=fingers)
    assert brushing["hand_joint_error_rad"]["p95"] > 0.5
    assert lifted["hand_joint_error_rad"]["p95"] < 0.15


def test_a_closing_from_the_pregrasp_posture_does_not_knock_the_can_away(paper_sequences, tmp_path):
    """Chef can 141841: the closing postures, solved each toward the human's keypoints, jump the arm
    mount ~10 cm between two frames (33 ms) and the replayed hand knocks the lying can off its place
    before the grasp. Blended onto the pre-grasp posture (the clear posture nearest the touch) and
    anchored to the interpolation, the hand moves at most ~4 cm a frame near the grasp and the can stays
    on its reference until the lift."""
    from exoglove.tasks.config import TrackingConfig

    [source] = [p for p in paper_sequences if "141841" in p.name]
    [plain], _ = import_references([source], tmp_path, progress=False)
    task = TrackingConfig().with_fields(mount="positioner", contact="grip", mount_reach="actuators")
    base = GraspConfig(approach_lift_clearance_m=0.02, mount_reach="actuators")

    def closing_steps_m(reference):
        g = reference.provenance["executable_grasp"]["grasp_frame"]
        mount = reference.hand_qpos[g - 12:g + 1, :3]
        return np.linalg.norm(np.diff(mount, axis=0), axis=1)

    jumping = make_executable(plain.reference, base)
    blended = make_executable(plain.reference, dataclasses.replace(base, pregrasp_blend_frames=12))
    assert closing_steps_m(jumping).max() > 0.08
    assert closing_steps_m(blended).max() < 0.045
    assert measure_penetration(blended).max_m <= MAX_PENETRATION_M
    # before the lift the can stays within 2.5 cm of its reference (about half of the episode)
    assert replay(jumping, task)["success_rate"] < 0.3
    assert replay(blended, task)["success_rate"] >= 0.5


def test_the_packaged_checked_grasp_table_names_the_six_paper_sequences_with_valid_settings():
    from exoglove.references.fetch import manifest
    from exoglove.references.grasp_config import CHECKED, load_grasp_settings

    settings = load_grasp_settings(CHECKED)
    recorded = {name.removeprefix("ycb-").replace("-20200709-subject-01-", "-").removesuffix(".npz")
                for name in manifest("dexycb-subject01")["sha256"]}
    paper = {name for name in recorded if name.split("-")[0] in ("002_master_chef_can", "004_sugar_box", "005_tomato_soup_can")}
    assert set(settings.sequences) == paper and len(paper) == 6
    chef = settings.config("002_master_chef_can-20200709_141841", GraspConfig(touch_m=0.0004))
    assert (chef.mount_reach, chef.pregrasp_blend_frames, chef.squeeze_m, chef.grasp_start_lifts_m) == ("actuators", 12, 0.0015, (0.025,))
    assert chef.touch_m == 0.0004  # the base's own settings stay where the table says nothing
    # a reference without an entry gets the common settings alone
    assert settings.config("006_mustard_bottle-20200709_143211") == settings.config("") != GraspConfig()
    assert settings.config("").mount_reach == "actuators"
