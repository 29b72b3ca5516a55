"""Impairment profiles, the exoglove's physics, the probe command and the glove environment."""

import json

import mujoco
import numpy as np
import pytest

from cli_runner import exoglove
from exoglove.envs.glove import GloveEnv
from exoglove.references.synthetic import synthesize
from exoglove.sim.glove import EXTRA_CABLES, GLOVE_ACTUATORS, GloveConfig, GloveError, glove_actuators, glove_design
from exoglove.sim.glove_probe import probe_glove
from exoglove.sim.impairment import MUSCLES, SARCOPENIA, Impairment, ImpairmentError
from exoglove.sim.moments import actuator_moments
from exoglove.sim.scene import build_scene, shared_scene
from exoglove.tasks.config import TrackingConfig


def test_sarcopenia_halves_active_force_and_keeps_passive_force():
    healthy, weak = shared_scene(None), shared_scene(None, SARCOPENIA)
    muscles = [healthy.actuator(m).id for m in MUSCLES]
    np.testing.assert_allclose(weak.actuator_gainprm[muscles, 2], 0.5 * healthy.actuator_gainprm[muscles, 2])
    np.testing.assert_array_equal(weak.actuator_biasprm[muscles], healthy.actuator_biasprm[muscles])
    fdp2 = healthy.actuator("FDP2").id
    forces = []
    for model in (healthy, weak):  # FDP2 fully active at the rest pose: active force halves
        data = mujoco.MjData(model)
        data.act[fdp2 - 6] = 1.0
        mujoco.mj_forward(model, data)
        passive = mujoco.MjData(model)
        mujoco.mj_forward(model, passive)
        forces.append(data.actuator_force[fdp2] - passive.actuator_force[fdp2])
    assert forces[1] == pytest.approx(0.5 * forces[0], rel=1e-9)


def test_group_and_muscle_factors_and_their_validation():
    impairment = Impairment(name="flexor weakness", groups=(("finger_flexors", 0.3),), muscles=(("FDP3", 0.1),))
    factors = impairment.factors()
    assert factors["FDS2"] == 0.3 and factors["FDP3"] == 0.1 and factors["EDC2"] == 1.0
    with pytest.raises(ImpairmentError, match="valid groups are: wrist, finger_flexors"):
        Impairment(groups=(("flexors", 0.5),))
    with pytest.raises(ImpairmentError, match="valid muscles are: ECRL"):
        Impairment(muscles=(("FDP9", 0.5),))
    with pytest.raises(ImpairmentError, match=r"outside \[0, 1\]"):
        Impairment(everything=1.5)
    with pytest.raises(GloveError, match="contraction_force_limit_n"):
        GloveConfig(contraction_force_limit_n=-1)


def test_glove_adds_three_tendon_actuators_with_their_force_limits():
    model = build_scene(None, None, GloveConfig(contraction_force_limit_n=30))
    ids = [model.actuator(name).id for name in GLOVE_ACTUATORS]
    assert ids == [model.nu - 3, model.nu - 2, model.nu - 1]
    assert all(model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_TENDON for i in ids)
    np.testing.assert_allclose(model.actuator_forcerange[ids], [[-30, 0], [-40, 0], [-10, 0]])


@pytest.fixture(scope="module")
def probe():
    return probe_glove()


def test_zero_command_applies_zero_tendon_force(probe):
    assert probe["tendon_force_n"]["rest"] == {"contraction": 0.0, "extension": 0.0, "thumb": 0.0}


def test_contraction_shortens_and_extension_lengthens_the_pip_wrist_distance(probe):
    distances = probe["pip_wrist_m"]
    assert distances["contraction"]["0.5"] < distances["rest"] - 0.01
    assert distances["contraction"]["1.0"] < distances["contraction"]["0.5"]
    assert distances["extension"]["0.5"] > distances["contracted"] + 0.01
    assert distances["extension"]["1.0"] > distances["contracted"] + 0.01
    for kind in ("contraction", "extension"):
        assert probe["tendon_force_n"][kind]["1.0"][kind] == pytest.approx(-40.0)
        assert probe["tendon_force_n"][kind]["0.5"][kind] == pytest.approx(-20.0)


def test_small_commands_move_the_finger_monotonically():
    commands = ("0.05", "0.1", "0.2", "0.35")
    sweep = probe_glove(commands=tuple(map(float, commands)), settle_s=0.5)["pip_wrist_m"]
    contraction = [sweep["contraction"][k] for k in commands]
    extension = [sweep["extension"][k] for k in commands]
    assert all(a > b for a, b in zip(contraction, contraction[1:])), contraction
    assert all(a < b for a, b in zip(extension, extension[1:])), extension
    assert contraction[0] - contraction[-1] > 0.003 and extension[-1] - extension[0] > 0.005


def test_the_force_limit_holds():
    model = build_scene(None, None, GloveConfig(contraction_force_limit_n=15))
    data = mujoco.MjData(model)
    data.ctrl[model.actuator("glove_contraction").id] = 5.0  # beyond the control range
    mujoco.mj_step(model, data, nstep=50)
    assert data.actuator_force[model.actuator("glove_contraction").id] == pytest.approx(-15.0)


def test_a_four_finger_glove_flexes_the_ring_and_little_fingers_the_default_leaves_alone():
    """``fingers`` routes the contraction and extension cables along the named fingers: pulled, the
    four-finger glove flexes ring and little PIP joints, the paper's two-finger glove does not touch them."""
    flexion = {}
    for fingers in (("index", "middle"), ("index", "middle", "ring", "little")):
        model = build_scene(None, None, GloveConfig(fingers=fingers))
        data = mujoco.MjData(model)
        data.ctrl[model.actuator("glove_contraction").id] = 1.0
        mujoco.mj_step(model, data, nstep=250)
        flexion[len(fingers)] = {j: data.qpos[model.jnt_qposadr[model.joint(j).id]] for j in ("pm2_flexion", "pm4_flexion", "pm5_flexion")}
        sites = [model.site(int(model.wrap_objid[a])).name for a in range(model.nwrap)
                 if model.wrap_type[a] == mujoco.mjtWrap.mjWRAP_SITE]
        assert any("_ring_" in s for s in sites) == (len(fingers) == 4)
    assert flexion[4]["pm4_flexion"] > flexion[2]["pm4_flexion"] + 0.1
    assert flexion[4]["pm5_flexion"] > flexion[2]["pm5_flexion"] + 0.1
    assert flexion[2]["pm2_flexion"] > 0.1 and flexion[4]["pm2_flexion"] > 0.1  # the index flexes with both
    with pytest.raises(GloveError, match="fingers"):
        GloveConfig(fingers=("index", "index"))
    with pytest.raises(GloveError, match="fingers"):
        GloveConfig(fingers=())


def _moment_arms(model: mujoco.MjModel, actuators: list[str], joints: list[str]) -> np.ndarray:
    """dL/dq (m) of each actuator's transmission on each joint, at the rest pose."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return actuator_moments(model, data)[[model.actuator(a).id for a in actuators]][:, [model.jnt_dofadr[model.joint(j).id] for j in joints]]


def test_extra_cables_pull_like_the_muscles_they_stand_in_for():
    """Each extra cable's moment arm has the sign of its muscle's on the joint it is for (the muscle's
    pull and the cable's then turn the joint the same way), at least 5 mm; the thumb cables leave the wrist
    alone, the wrist cable the fingers and the forearm, the finger cable the wrist; the paper's glove (the default) has
    none of them."""
    assert glove_actuators(GloveConfig()) == GLOVE_ACTUATORS
    model = build_scene(None, None, GloveConfig(extra_cables=EXTRA_CABLES, extra_cable_force_limit_n=30))
    cables = [f"glove_{c}" for c in EXTRA_CABLES]
    assert [model.actuator(i).name for i in range(model.nu - 9, model.nu)] == list(GLOVE_ACTUATORS) + cables
    np.testing.assert_allclose(model.actuator_forcerange[[model.actuator(c).id for c in cables]], [[-30, 0]] * 6)
    muscle_for = {"glove_thumb_flexion": [("FPL", "ip_flexion")], "glove_thumb_extension": [("EPL", "ip_flexion")],
                  "glove_thumb_cmc_extension": [("EPL", "cmc_flexion")], "glove_forearm_pronation": [("PT", "pro_sup")],
                  "glove_wrist_ulnar_flexion": [("FCU", "flexion"), ("FCU", "deviation")],
                  "glove_finger_ulnar_deviation": [("UI_UB2", "mcp2_abduction"), ("UI_UB3", "mcp3_abduction")]}
    for cable, pairs in muscle_for.items():
        for muscle, joint in pairs:
            cable_arm, muscle_arm = _moment_arms(model, [cable, muscle], [joint])[:, 0]
            branches = len(pairs) if cable == "glove_finger_ulnar_deviation" else 1  # a whiffletree: half the pull each
            assert np.sign(cable_arm) == np.sign(muscle_arm) and abs(cable_arm) > 0.005 / branches, cable
    wrist = _moment_arms(model, cables[:3] + ["glove_finger_ulnar_deviation"], ["flexion", "deviation", "pro_sup"])
    np.testing.assert_allclose(wrist, 0.0, atol=1e-9)  # the thumb cables start at the wrist strap, distal to the wrist
    fingers = _moment_arms(model, ["glove_wrist_ulnar_flexion"], ["pro_sup", "cmc_flexion", "mcp2_flexion", "mcp5_flexion"])
    np.testing.assert_allclose(fingers, 0.0, atol=1e-9)  # it ends on the fifth metacarpal's base
    assert glove_design(GloveConfig(extra_cables=("thumb_cmc_extension",), extra_cable_force_limit_n=50)).endswith(
        "thumb opposition (10 N) + thumb cmc extension (50 N)")
    with pytest.raises(GloveError, match="extra_cables"):
        GloveConfig(extra_cables=("thumb_flexion", "thumb_flexion"))
    with pytest.raises(GloveError, match="extra_cables"):
        GloveConfig(extra_cables=("wrist",))


@pytest.mark.parametrize("cable, muscle, joints, least_rad", [
    ("forearm_pronation", "PT", ("pro_sup",), (0.05,)),
    ("wrist_ulnar_flexion", "FCU", ("flexion", "deviation"), (0.2, 0.05)),
    ("finger_ulnar_deviation", "UI_UB2", ("mcp2_abduction",), (0.05,)),
    ("finger_ulnar_deviation", "UI_UB3", ("mcp3_abduction",), (0.05,)),
])
def test_the_forearm_wrist_and_finger_cables_turn_the_relaxed_joints_as_their_muscles_do(cable, muscle, joints, least_rad):
    """Physics, muscles relaxed, 0.2 s at 50 N: pulling the sleeve cable turns the forearm the way pronator teres
    does; pulling the wrist cable flexes the wrist and deviates it toward the ulna as flexor carpi ulnaris does; pulling
    the finger cable turns the index and middle fingers' MCP joints toward the ulna as their ulnar interossei do."""
    model = build_scene(None, None, GloveConfig(extra_cables=(cable,), extra_cable_force_limit_n=50))
    angles = {}
    for command in (0.0, 1.0):
        data = mujoco.MjData(model)
        data.ctrl[model.actuator(f"glove_{cable}").id] = command
        mujoco.mj_step(model, data, nstep=100)
        angles[command] = np.array([data.qpos[model.jnt_qposadr[model.joint(j).id]] for j in joints])
    arms = _moment_arms(model, [muscle], list(joints))[0]
    # a pull (dL < 0) turns each joint against dL/dq
    assert np.all(-np.sign(arms) * (angles[1.0] - angles[0.0]) > np.array(least_rad))


def test_a_glove_env_with_extra_cables_has_one_action_per_cable_and_reports_each_force():
    reference = synthesize("005_tomato_soup_can")
    glove = GloveConfig(extra_cables=("thumb_cmc_extension", "forearm_pronation"), extra_cable_force_limit_n=50)
    env = GloveEnv(reference, TrackingConfig(), lambda observation: np.zeros(45, np.float32), SARCOPENIA, glove)
    env.reset(seed=0)
    assert env.action_space.shape == (5,)
    *_, info = env.step(np.array([0, 0, 0, 1.0, 0.5], dtype=np.float32))
    assert info["glove_thumb_cmc_extension_force_n"] == pytest.approx(50.0)
    assert info["glove_forearm_pronation_force_n"] == pytest.approx(25.0)
    assert info["glove_force_n"] == pytest.approx(75.0)


def test_probe_command_prints_json():
    out = exoglove("glove", "probe", "--impairment", "sarcopenia", "--finger-force-limit-n", "30", "--json", check=True).stdout
    result = json.loads(out.strip().splitlines()[-1])
    assert set(result["pip_wrist_m"]) >= {"rest", "contraction", "extension"}
    assert set(result["pip_wrist_m"]["contraction"]) == {"0.5", "1.0"}
    assert result["tendon_force_n"]["contraction"]["1.0"]["contraction"] == pytest.approx(-30.0)
    assert result["impairment"] == "sarcopenia"
    bad = exoglove("glove", "probe", "--impairment", "weak")
    assert bad.returncode == 2 and "valid impairments are: healthy, sarcopenia or a YAML file" in bad.stderr


def test_glove_env_drives_the_hand_with_the_frozen_policy_and_the_glove_with_its_action():
    reference = synthesize("005_tomato_soup_can")
    hand_actions = []

    def hand_policy(observation):
        hand_actions.append(observation.copy())
        return np.full(45, 0.3, dtype=np.float32)

    env = GloveEnv(reference, TrackingConfig(), hand_policy, SARCOPENIA)
    observation, _ = env.reset(seed=0)
    assert env.action_space.shape == (3,) and observation.shape == (93,)
    _, _, _, _, info = env.step(np.array([1.0, -1.0, 0.5], dtype=np.float32))  # negative = no pull
    np.testing.assert_array_equal(hand_actions[0], observation)
    glove = [env.model.actuator(n).id for n in GLOVE_ACTUATORS]
    np.testing.assert_allclose(env.data.ctrl[glove], [1.0, 0.0, 0.5])
    assert env.data.ctrl[6] == pytest.approx(1 / (1 + np.exp(-5 * (0.3 - 0.5))))
    assert info["glove_force_n"] == pytest.approx(40.0 + 5.0)
    weak = env.model.actuator_gainprm[6, 2]
    assert weak == pytest.approx(0.5 * shared_scene(reference.object_name).actuator_gainprm[6, 2])


def test_the_effort_term_charges_the_summed_cable_force_and_each_cable_is_reported():
    import dataclasses

    from exoglove.tasks.rewards import RewardConfig

    reference = synthesize("005_tomato_soup_can")
    hand_policy = lambda observation: np.full(45, 0.3, dtype=np.float32)  # noqa: E731
    action = np.array([1.0, -1.0, 0.5], dtype=np.float32)
    steps = {}
    for weight in (0.0, -0.01):
        task = TrackingConfig().with_fields(rewards=dataclasses.replace(RewardConfig(), glove_effort_weight=weight))
        env = GloveEnv(reference, task, hand_policy, SARCOPENIA)
        env.reset(seed=0)
        steps[weight] = env.step(action)
    (_, free, *_, info), (_, charged, *_, charged_info) = steps[0.0], steps[-0.01]
    assert info["reward_glove_effort"] == 0.0
    assert charged_info["reward_glove_effort"] == pytest.approx(-0.01 * 45.0)
    assert charged == pytest.approx(free - 0.01 * 45.0)
    assert [info[f"{name}_force_n"] for name in GLOVE_ACTUATORS] == pytest.approx([40.0, 0.0, 5.0])


def test_glove_cables_are_visible_in_renders():
    from exoglove.sim.render import render_frame

    plain, gloved = build_scene(None), build_scene(None, None, GloveConfig())
    camera = mujoco.MjvCamera()
    data = mujoco.MjData(plain)
    mujoco.mj_kinematics(plain, data)
    camera.lookat[:] = data.xpos[plain.body("thirdmc").id]
    camera.distance, camera.azimuth, camera.elevation = 0.3, 180.0, -20.0
    images = [render_frame(model, mujoco.MjData(model).qpos, 160, 120, camera=camera) for model in (plain, gloved)]
    changed = np.any(images[0] != images[1], axis=-1)
    assert changed.mean() > 0.002  # the cables and their sheath sites show up


@pytest.mark.slow
def test_train_glove_and_evaluate_conditions_through_the_cli(tmp_path):
    from exoglove.tasks.config import TrackingConfig as Task
    from exoglove.training.ppo import PPOConfig
    from exoglove.training.runs import RunConfig
    from exoglove.training.train import train

    reference = synthesize("005_tomato_soup_can").save(tmp_path / "tomato.npz")
    hand = RunConfig(stage="manipulation", references=(str(reference),), steps=256, n_envs=4, tracking=Task(),
                     ppo=PPOConfig(steps_per_update=256, batch_size=128))
    train(tmp_path / "hand", hand, progress=False)
    exoglove("train", "glove", "--hand", str(tmp_path / "hand"), "--impairment", "sarcopenia",
             "--steps", "256", "--out", str(tmp_path / "glove"), "--n-envs", "4", "--steps-per-update", "256",
             "--batch-size", "128", "--contraction-force-limit-n", "30", check=True)
    out = exoglove("evaluate", str(tmp_path / "glove"), "--conditions", "healthy,impaired,assisted",
                   "--trials", "2", "--json", check=True).stdout
    result = json.loads(out.strip().splitlines()[-1])
    assert set(result["conditions"]) == {"healthy", "impaired", "assisted"}
    for summary in result["conditions"].values():
        assert set(summary["floors"]) == {"zero_action", "static"} and "lift_success_rate" in summary
    # 256 steps of training do not lift the can: the ratio is reported, and marked not valid
    assert result["recovery"]["valid"] is False and "zero-action floor" in result["recovery"]["reason"]
    assert set(result["recovery"]["paper"]) == {"success_rate", "lift_success_rate"}
    assisted = result["conditions"]["assisted"]
    assert 0 <= assisted["glove_force_n"] <= 30 + 40 + 10 and "glove_work_j" in assisted
    assert result["impairment"] == "sarcopenia" and result["env_steps"] == 256
    series = np.load(tmp_path / "glove" / "condition_series.npz")
    assert series["assisted/pip_wrist_m"].shape[0] == 2
    cables = assisted["glove_cable_force_n"]
    assert set(cables) == set(GLOVE_ACTUATORS) and cables["glove_contraction"]["mean"] <= 30
    videos = exoglove("figures", "videos", str(tmp_path / "glove"), "--out", str(tmp_path / "videos"),
                      "--seconds", "0.3", check=True).stdout
    for condition in ("healthy", "impaired", "assisted"):
        assert f"{condition}: " in videos and (tmp_path / "videos" / f"{condition}.webm").stat().st_size > 1000
