"""The tracking environment: API checks, observation layout, rewards against hand-computed values,
metrics, start options, determinism and the divergence guard (the batched vector env: test_vector.py)."""

import dataclasses
import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from exoglove.envs import env_id
from exoglove.envs.tracking import TrackingEnv
from exoglove.errors import UserError
from exoglove.references.keypoints import DEXYCB_JOINTS, TRACKED_KEYPOINTS
from exoglove.references.synthetic import synthesize
from exoglove.tasks import rewards
from exoglove.tasks.config import TrackingConfig, prior_config
from exoglove.tasks.rewards import RewardConfig

OBJECT = "005_tomato_soup_can"


@pytest.fixture(scope="module")
def reference():
    return synthesize(OBJECT)


@pytest.fixture()
def env(reference):
    return TrackingEnv(reference)


def random_actions(count: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (count, 45)).astype(np.float32)


def test_gymnasium_and_sb3_checkers_pass(reference):
    gym_check_env(TrackingEnv(reference), skip_render_check=True)
    sb3_check_env(TrackingEnv(reference), warn=True)


def test_registered_id_builds_the_synthetic_task():
    env = gym.make(env_id(OBJECT))
    assert env.unwrapped.reference.object_name == OBJECT
    assert env.unwrapped.reference.provenance["synthetic"] is True
    assert env.observation_space.shape == (93,) and env.action_space.shape == (45,)


def test_observation_layout(env, reference):
    obs, _ = env.reset(seed=0, options={"start_step": 40})
    data = env.data
    assert obs.shape == (58 + 9 + 8 + 6 * 3,)
    np.testing.assert_allclose(obs[:29], data.qpos[:29], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(obs[29:58], data.qvel[:29], atol=1e-7)
    np.testing.assert_allclose(obs[58:61], data.xipos[env.scene_index.object_com], atol=1e-7)
    np.testing.assert_allclose(obs[61:64], data.qpos[32:35], atol=1e-6)
    np.testing.assert_allclose(obs[67:75], [math.sin(40), math.cos(40), math.sin(40 / 10), math.cos(40 / 10),
                                            math.sin(40 / 100), math.cos(40 / 100), math.sin(40 / 1000),
                                            math.cos(40 / 1000)], atol=1e-6)
    np.testing.assert_allclose(obs[75:], env.schedule.keypoints_m[40].ravel(), atol=1e-7)


def test_all_21_dexycb_joints_make_a_63_value_reference_block(reference):
    keypoints = np.repeat(reference.keypoints_m[:, :1], len(DEXYCB_JOINTS), axis=1).copy()
    for column, name in enumerate(TRACKED_KEYPOINTS):
        keypoints[:, DEXYCB_JOINTS.index(name)] = reference.keypoints_m[:, column]
    full = dataclasses.replace(reference, keypoint_names=DEXYCB_JOINTS, keypoints_m=keypoints)
    env = TrackingEnv(full)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (58 + 9 + 8 + 63,)
    np.testing.assert_allclose(env.schedule.tracked_m, TrackingEnv(reference).schedule.tracked_m)


def test_muscle_and_arm_action_mapping(reference):
    env = TrackingEnv(reference, TrackingConfig().with_fields(arm_action="absolute"))
    env.reset(seed=0)
    action = np.zeros(45, dtype=np.float32)
    action[0], action[1], action[6], action[7] = 1.0, -0.25, -1.0, 1.0
    env.apply_action(action)
    assert env.data.ctrl[0] == pytest.approx(0.5)  # ARTx's control range ends at 0.5 m
    assert env.data.ctrl[1] == pytest.approx(-0.25)
    assert env.data.ctrl[2] == 0.0
    assert env.data.ctrl[6] == pytest.approx(1 / (1 + math.exp(7.5)))
    assert env.data.ctrl[7] == pytest.approx(1 / (1 + math.exp(-2.5)))
    assert env.data.ctrl[8] == pytest.approx(1 / (1 + math.exp(2.5)))
    offsets = TrackingEnv(reference)  # default: offsets from the next reference step's arm pose
    offsets.reset(seed=0)
    offsets.apply_action(action)
    expected = offsets.schedule.hand_qpos[1, :6] + action[:6]
    np.testing.assert_allclose(offsets.data.ctrl[:6], np.clip(expected, *offsets.model.actuator_ctrlrange[:6].T))
    fine = TrackingEnv(reference, TrackingConfig().with_fields(arm_offset_scale=0.02))
    fine.reset(seed=0)
    fine.apply_action(action)
    np.testing.assert_allclose(fine.data.ctrl[:6], offsets.schedule.hand_qpos[1, :6] + 0.02 * action[:6])


def test_reward_functions_against_hand_computed_values():
    config = RewardConfig()
    assert rewards.object_reward(0.01, 0.2, config) == pytest.approx(math.exp(-0.5 - 0.2 * 5 / math.pi))
    errors = np.array([0.01, 0.02, 0.03, 0.0, 0.01, 0.05])
    assert rewards.demo_reward(errors, config) == pytest.approx(-5 * (0.01 + 2 * 0.02 + 0.03 + 0.01 + 0.05))
    assert rewards.wrist_object_reward(0.1, RewardConfig(wrist_object_weight=1)) == pytest.approx(math.exp(-4))
    assert rewards.lift_bonus(0.05, 0.06, 0.04, config) == 1.0
    assert rewards.lift_bonus(0.03, 0.06, 0.04, config) == 0.0
    quarter_turn_z = np.array([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
    identity = np.array([1.0, 0, 0, 0])
    assert rewards.rotation_error_rad(quarter_turn_z, identity) == pytest.approx(math.pi / 2)
    # the same rotation written with the opposite sign: geodesic 0, MyoSuite's convention 2π
    assert rewards.rotation_error_rad(identity, -identity) == pytest.approx(0.0, abs=1e-7)
    assert rewards.rotation_error_rad(identity, -identity, "myosuite") == pytest.approx(2 * math.pi)


def test_reset_on_the_reference_gives_the_retargeting_error_and_object_success(env, reference):
    env.reset(seed=0)
    measurement = env.measure()
    np.testing.assert_allclose(measurement.keypoint_errors_m, reference.retarget_error_m[0], atol=1e-9)
    assert measurement.object_error_m < 1e-9
    terms = env.reward_terms(measurement, terminated=False)
    weights = rewards.keypoint_weights(RewardConfig())
    assert terms["demo"] == pytest.approx(-5 * weights @ reference.retarget_error_m[0])
    assert terms["object"] == pytest.approx(1.0)


def test_reference_hand_targets_make_the_reference_pose_score_a_perfect_demo_reward(reference):
    env = TrackingEnv(reference, TrackingConfig().with_fields(demo_targets="reference_hand"))
    assert reference.retarget_error_m.max() > 0.005  # the human keypoints are elsewhere
    for step in (0, env.schedule.steps // 2, env.schedule.steps - 1):
        env.set_reference_state(step)
        measurement = env.measure()
        np.testing.assert_allclose(measurement.keypoint_errors_m, 0.0, atol=1e-9)
        assert env.reward_terms(measurement, terminated=False)["demo"] == pytest.approx(0.0, abs=1e-9)
    human = TrackingEnv(reference)
    np.testing.assert_array_equal(env.schedule.keypoints_m, human.schedule.keypoints_m)  # the observation keeps the human's


def test_prior_mode_rewards_only_the_demonstration(reference):
    env = TrackingEnv(reference, prior_config(obs_noise_std=0.0))
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.zeros(45, dtype=np.float32))
    assert reward == pytest.approx(info["reward_demo"])
    assert info["reward_object"] == info["reward_lift_bonus"] == info["reward_termination"] == 0.0
    assert not terminated


def test_info_metrics_and_success_rate(env):
    env.reset(seed=0)
    successes, planned = 0, env.schedule.steps - 1
    for step, action in enumerate(random_actions(20), 1):
        _, _, terminated, truncated, info = env.step(action)
        successes += info["success"]
        assert info["success"] == (info["object_error_m"] <= 0.025)
        assert info["success_rate"] == pytest.approx(successes / planned)
        assert 0.05 < info["pip_wrist_m"] < 0.2
        assert info["mean_activation"] == pytest.approx(env.data.act.mean())
        if terminated or truncated:
            break
    pip = env.data.xanchor[env.model.joint("pm3_flexion").id]
    assert info["pip_wrist_m"] == pytest.approx(np.linalg.norm(pip - env.data.xpos[env.model.body("lunate").id]))


def test_accumulated_error_adds_the_penalty_beyond_20_cm(env):
    env.reset(seed=0)
    env.data.qpos[29] += 0.3  # push the object 30 cm off its reference
    mujoco.mj_kinematics(env.model, env.data)
    measurement = env.measure()
    counted = env.record_success(measurement.object_error_m, lift_phase=False)
    assert counted["accumulated_error_m"] == pytest.approx(measurement.object_error_m + 1.0)
    assert env.terminated(measurement)


def test_wrist_termination_waits_for_the_reference_hand(env):
    env.reset(seed=0)
    measurement = env.measure()
    assert measurement.wrist_object_m > 0.25  # the recording starts with the hand away
    assert not env.terminated(measurement)


def test_start_options(reference):
    pregrasp = TrackingEnv(reference, TrackingConfig().with_fields(start="pregrasp"))
    _, info = pregrasp.reset(seed=0)
    assert info["reference_step"] == pregrasp.schedule.pregrasp_step > 0
    phases = TrackingEnv(reference, TrackingConfig().with_fields(start="random_phase"))
    starts = {phases.reset(seed=seed)[1]["reference_step"] for seed in range(8)}
    assert len(starts) > 1 and max(starts) <= phases.schedule.steps - 10
    step = max(starts)
    np.testing.assert_allclose(phases.data.qpos[:29], phases.schedule.hand_qpos[step])


def test_episode_ends_with_the_reference_or_holds_the_last_frame(reference):
    config = TrackingConfig().with_fields(terminate_object_error_m=None, terminate_wrist_object_m=None)
    env = TrackingEnv(reference, config)
    env.reset(seed=0, options={"start_step": env.schedule.steps - 3})
    truncations = [env.step(np.zeros(45, np.float32))[3] for _ in range(2)]
    assert truncations == [False, True]
    held = TrackingEnv(reference, config.with_fields(episode_steps=5))
    held.reset(seed=0, options={"start_step": held.schedule.steps - 2})
    for _ in range(4):
        *_, truncated, info = held.step(np.zeros(45, np.float32))
        assert not truncated and info["reference_step"] == held.schedule.steps - 1
    assert held.step(np.zeros(45, np.float32))[3]


def test_same_seed_and_actions_give_bit_identical_observations(reference):
    config = prior_config()  # random phases and observation noise both draw from the seed
    runs = []
    for _ in range(2):
        env = TrackingEnv(reference, config)
        observations = [env.reset(seed=7)[0]]
        observations += [env.step(action)[0] for action in random_actions(15)]
        runs.append(np.array(observations))
    np.testing.assert_array_equal(runs[0], runs[1])
    other = TrackingEnv(reference, config).reset(seed=8)[0]
    assert not np.array_equal(other, runs[0][0])


def test_injected_nan_truncates_the_episode_and_flags_divergence(env):
    env.reset(seed=0)
    env.data.qvel[10] = np.nan
    obs, reward, terminated, truncated, info = env.step(np.zeros(45, np.float32))
    assert info["physics_diverged"] is True
    assert truncated and not terminated and reward == 0.0
    assert np.isfinite(obs).all()


def test_termination_charges_the_lost_steps_at_the_current_demo_reward(env):
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(45, np.float32))
    assert env.episode_step == 10
    env.data.qpos[29] += 0.3  # the object 30 cm off its reference: MyoDex terminates
    mujoco.mj_kinematics(env.model, env.data)
    measurement = env.measure()
    assert env.terminated(measurement)
    terms = env.reward_terms(measurement, terminated=True)
    remaining = env.schedule.steps - 1 - 10
    assert terms["termination"] == pytest.approx(-2.0 + terms["demo"] * remaining)
    plain = dataclasses.replace(RewardConfig(), charge_remaining_on_termination=False)
    assert rewards.termination_penalty(True, terms["demo"], remaining, plain) == -2.0
    assert rewards.termination_penalty(False, terms["demo"], remaining, RewardConfig()) == 0.0


def test_importing_the_package_registers_the_tasks():
    import subprocess
    import sys

    code = "import exoglove, gymnasium as gym; print(gym.make('exoglove/Track-005_tomato_soup_can-v0').observation_space.shape)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "(93,)"


def test_contact_measurements_and_the_contact_gated_reward_options():
    """ViViDex-style options against a hand-built state: the executable synthetic grasp touches the
    can with every digit while the can rests on the table; lifted off the table it no longer touches it."""
    from exoglove.references.grasp import make_executable

    reference = make_executable(synthesize(OBJECT))
    grasp = reference.provenance["executable_grasp"]["grasp_frame"]
    gated = RewardConfig(object_reward_needs_contact=True, contact_bonus_weight=0.5, lift_bonus_needs_lift_off=True)
    env = TrackingEnv(reference, TrackingConfig().with_fields(rewards=gated))
    env.reset(seed=0)
    for _ in range(3):  # the can settles onto the table (it starts exactly touching: no contact yet)
        env.step(np.zeros(45, dtype=np.float32))
    resting = env.measure()
    assert (resting.touching_digits, resting.object_on_table) == (0, True)  # hand still away, can down
    terms = env.reward_terms(resting, terminated=False)
    assert terms["object"] == 0.0 and terms["contact"] == 0.0  # resting untouched earns no R_obj
    env.data.qpos[:] = reference.scene_qpos(grasp)
    env.data.qpos[env.scene_index.object_qpos[2]] -= 0.001  # settled: 1 mm into the (soft) table top
    mujoco.mj_forward(env.model, env.data)
    held = env.measure()
    assert held.touching_digits == 5 and held.object_on_table
    terms = env.reward_terms(held, terminated=False)
    assert terms["contact"] == pytest.approx(2.5)
    assert terms["object"] == pytest.approx(rewards.object_reward(held.object_error_m, held.rotation_error_rad, gated))
    lifted = env.data.qpos.copy()
    lifted[env.scene_index.object_qpos[2]] += 0.05  # can 5 cm up, hand where it was: no table contact
    env.data.qpos[:] = lifted
    mujoco.mj_forward(env.model, env.data)
    assert not env.measure().object_on_table
    plain = TrackingEnv(reference)  # defaults: nothing measured, nothing gated
    plain.reset(seed=0)
    assert plain.reward_terms(plain.measure(), terminated=False)["contact"] == 0.0
    assert plain.reward_terms(plain.measure(), terminated=False)["object"] > 0.0


def test_synergy_actions_drive_the_muscles_through_myosuites_pretrained_sar(reference):
    import joblib

    from exoglove.envs.synergies import SAR_FILES, sar_folder

    env = TrackingEnv(reference, TrackingConfig().with_fields(muscle_action="synergy", synergy_phi=0.66))
    assert env.action_space.shape == (65,)
    scaler, ica, pca = (joblib.load(sar_folder() / name) for name in SAR_FILES)
    rng = np.random.default_rng(1)
    action = rng.uniform(-1, 1, 65)
    synergy_muscles = pca.inverse_transform(ica.inverse_transform(scaler.inverse_transform(action[None, 45:])))[0]
    blended = np.clip(0.66 * synergy_muscles + 0.34 * action[6:45], -1, 1)
    env.reset(seed=0)
    env.apply_action(action)
    muscles = env.model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE
    np.testing.assert_allclose(env.data.ctrl[muscles], 1 / (1 + np.exp(-5 * (blended - 0.5))), atol=1e-12)
    raw = TrackingEnv(reference, TrackingConfig().with_fields(muscle_action="synergy", synergy_phi=0.0))
    raw.reset(seed=0)
    raw.apply_action(action)
    plain = TrackingEnv(reference)
    plain.reset(seed=0)
    plain.apply_action(action[:45])
    np.testing.assert_array_equal(raw.data.ctrl, plain.data.ctrl)  # φ = 0: the plain muscle actions


def test_the_synergy_space_leaves_standard_output_clean():
    """MyoSuite prints a banner on stdout when imported; finding and loading its SAR must not, or a
    synergy run's ``evaluate --json`` output stops being JSON (it did in session 8)."""
    import subprocess
    import sys

    code = "from exoglove.envs.synergies import synergy_map; W, b = synergy_map(); print(W.shape)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout == "(20, 39)\n"


def test_a_reference_solved_for_the_wider_mount_is_refused_on_the_narrower_one(reference):
    """A grasp solved with ``mount_reach="actuators"`` lifts the hand beyond myodm's mount range; a task on
    the narrower mount refuses it in one line naming the flag, the wider one takes it."""
    solved = dataclasses.replace(reference, provenance={**reference.provenance,
                                                          "executable_grasp": {"mount_reach": "actuators"}})
    with pytest.raises(UserError, match=r"^[^\n]*--mount-reach actuators$"):
        TrackingEnv(solved, TrackingConfig())
    env = TrackingEnv(solved, TrackingConfig().with_fields(mount_reach="actuators"))
    assert env.model.joint("ARTz").range[1] == pytest.approx(0.3)
    assert TrackingEnv(reference, TrackingConfig().with_fields(mount_reach="actuators")).model.joint("ARTz").range[1] == pytest.approx(0.3)


def test_the_feed_forward_step_is_one_mj_step_per_substep_with_cmcs_controls(reference):
    """With the CMC feed-forward, apply_action begins the control step's physics (mj_step1, what CMC reads) and
    advance_physics finishes it (mj_step2, then the other substeps): the state reached is frame_skip plain mj_steps
    from the same start with the controls apply_action set, to the last bit."""
    from exoglove.training.tasks import TASKS

    env = TrackingEnv(reference, TASKS["residual"].tracking)
    env.reset(seed=0)
    plain = mujoco.MjData(env.model)
    state = np.empty(mujoco.mj_stateSize(env.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    for action in np.random.default_rng(0).uniform(-1, 1, (12, 45)):
        mujoco.mj_getState(env.model, env.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_setState(env.model, plain, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        env.apply_action(action)
        plain.ctrl[:], plain.xfrc_applied[:] = env.data.ctrl, env.data.xfrc_applied
        env.advance_physics()
        assert not env.take_physics_result()
        env.count_step()
        mujoco.mj_step(env.model, plain, nstep=env.config.action.frame_skip)
        np.testing.assert_array_equal(env.data.qpos, plain.qpos)
        np.testing.assert_array_equal(env.data.act, plain.act)
    assert env.data.ctrl[6:45].max() > 0.05  # CMC drove the muscles
