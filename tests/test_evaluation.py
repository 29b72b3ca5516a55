"""Honest evaluation: floors, lift-phase success, recovery with its validity, whole-reference series,
the glove's zero point and videos that show the hand."""

import dataclasses

import numpy as np
import pytest

from exoglove.envs.glove import GloveEnv
from exoglove.envs.tracking import TrackingEnv
from exoglove.tasks.config import TrackingConfig
from exoglove.evaluation.recovery import MIN_MARGIN, clearly_above, describe_recovery, mean_recovery, recovery
from exoglove.envs.trials import evaluation_config, floors, run_trials, summarize, zero_action
from exoglove.references.motion import ReferenceMotion
from exoglove.references.synthetic import synthesize
from exoglove.sim.glove import GloveConfig
from exoglove.sim.impairment import SARCOPENIA
from exoglove.sim.scene import shared_scene

OBJECT = "005_tomato_soup_can"


@pytest.fixture(scope="module")
def reference() -> ReferenceMotion:
    return synthesize(OBJECT)


@pytest.fixture(scope="module")
def evaluated(reference) -> TrackingEnv:
    return TrackingEnv(reference, evaluation_config(TrackingConfig()))


def test_lift_phase_is_where_the_reference_object_left_its_start_ball(evaluated):
    target = evaluated.step_targets()["target_com_m"]
    moved = np.linalg.norm(target - target[0], axis=1)
    np.testing.assert_array_equal(evaluated.lift_phase, moved > 0.025)
    assert 0 < evaluated.lift_phase.sum() < len(moved)  # the synthetic grasp rests, then lifts
    evaluated.reset(seed=0)
    assert evaluated.static_floor() == pytest.approx(1 - evaluated.lift_phase[1:].mean())


def test_zero_action_floor_equals_a_zero_action_rollout_and_never_lifts(evaluated):
    measured = floors(evaluated, trials=2)
    by_hand = run_trials(evaluated, lambda observation: np.zeros(45, dtype=np.float32), 2)
    assert measured["zero_action"]["success_rate"]["per_trial"] == [r.success_rate for r in by_hand]
    assert measured["zero_action"]["lift_success_rate"]["per_trial"] == [r.lift_success_rate for r in by_hand]
    # doing nothing leaves the can on the table: 0 in the lift phase, about the static floor overall
    assert measured["zero_action"]["lift_success_rate"]["mean"] == 0.0
    assert measured["zero_action"]["success_rate"]["mean"] <= measured["static"] + 1e-12
    summary = summarize(by_hand)
    assert summary["lift_success_rate"]["mean"] == 0.0


def test_a_feedforward_task_has_the_hand_at_rest_as_its_extra_floor(reference, evaluated):
    """With the CMC feed-forward, action 0 is the feed-forward alone; ``no_feedforward`` is action 0 with it
    off — the plain task's zero action, trial for trial. A glove's floor is its idle glove only."""
    residual = TrackingEnv(reference, evaluation_config(TrackingConfig().with_fields(feedforward="cmc")))
    measured = floors(residual, trials=1)
    assert measured["no_feedforward"] == floors(evaluated, trials=1)["zero_action"]
    assert measured["zero_action"] != measured["no_feedforward"]  # the feed-forward moves the hand
    assert evaluated.at_rest() is None
    glove = GloveEnv(reference, TrackingConfig().with_fields(feedforward="cmc"), lambda observation: np.zeros(45, np.float32), SARCOPENIA)
    assert glove.at_rest() is None


def test_lift_success_counts_only_lift_phase_steps(evaluated):
    result = run_trials(evaluated, zero_action(evaluated), 1)[0]
    lift, success = result.series["lift_phase"].astype(bool), result.series["success"].astype(bool)
    assert result.lift_success_rate == pytest.approx((success & lift).sum() / lift.sum())
    assert result.success_rate == pytest.approx(success.mean())


def test_success_at_1cm_is_the_same_count_at_tcdms_threshold_and_never_above_the_papers(evaluated):
    """TCDM's and ViViDex's 1 cm threshold beside the paper's 2.5 cm, for the whole episode and the lift phase;
    the summaries and floors carry both (Table I at both thresholds)."""
    [result] = run_trials(evaluated, zero_action(evaluated), 1)
    error, lift = result.series["object_error_m"], result.series["lift_phase"].astype(bool)
    tight = result.series["success"].astype(bool) & (error <= 0.01)
    assert result.success_rate_1cm == pytest.approx(tight.mean()) and result.success_rate_1cm <= result.success_rate
    assert result.lift_success_rate_1cm == pytest.approx(tight[lift].mean())
    # counted per step: within 2.5 cm and within 1 cm; lost steps (success False) fail at both thresholds
    counted = dataclasses.replace(result, series={"success": np.array([1.0, 1.0, 1.0, 0.0, 0.0]),
                                                  "object_error_m": np.array([0.005, 0.015, 0.009, 0.004, 0.03]),
                                                  "lift_phase": np.array([0.0, 0.0, 1.0, 1.0, 1.0])})
    assert counted.success_rate_1cm == pytest.approx(2 / 5) and counted.lift_success_rate_1cm == pytest.approx(1 / 3)
    summary = summarize([result])
    assert summary["success_rate_1cm"]["per_trial"] == [result.success_rate_1cm]
    assert set(floors(evaluated, trials=1)["zero_action"]) == {"success_rate", "lift_success_rate", "success_rate_1cm",
                                                               "lift_success_rate_1cm"}


def test_series_cover_the_whole_reference_after_an_early_termination(reference):
    # a 1 mm object-error limit terminates every trial as soon as the reference object starts to move
    env = TrackingEnv(reference, evaluation_config(TrackingConfig().with_fields(terminate_object_error_m=0.001)))
    results = run_trials(env, zero_action(env), 3)
    planned = env.schedule.steps - 1
    for result in results:
        assert result.steps < planned - 10
        for key, values in result.series.items():
            assert values.shape == (planned,), key
        assert not result.series["success"][result.steps:].any()
        assert np.all(np.diff(result.series["accumulated_error_m"]) > 0)  # carried forward, never dips
        pip = result.series["pip_wrist_m"]
        assert np.all(pip[result.steps:] == pip[result.steps - 1])
        assert result.success_rate == pytest.approx(result.series["success"].mean())


def _rate(values):
    values = np.asarray(values, dtype=float)
    return {"mean": float(values.mean()), "std": float(values.std()), "per_trial": list(values)}


def _conditions(healthy, impaired, assisted, lift=(0.9, 0.1, 0.6)):
    return {name: {"success_rate": _rate([value] * 10), "lift_success_rate": _rate([lift_value] * 10)}
            for name, value, lift_value in zip(("healthy", "impaired", "assisted"), (healthy, impaired, assisted), lift)}


def test_recovery_ratios_against_hand_computed_values():
    conditions = _conditions(0.8, 0.4, 0.7)
    floor = {"success_rate": _rate([0.47] * 10), "lift_success_rate": _rate([0.0] * 10)}
    result = recovery(conditions, {"zero_action": floor})
    assert result["paper"]["success_rate"] == pytest.approx(0.7 / 0.8)
    assert result["normalised"]["success_rate"] == pytest.approx((0.7 - 0.4) / (0.8 - 0.4))
    assert result["paper"]["lift_success_rate"] == pytest.approx(0.6 / 0.9)
    assert result["normalised"]["lift_success_rate"] == pytest.approx(0.5 / 0.8)
    assert result["valid"] is True


def test_recovery_is_not_valid_when_healthy_is_at_the_floor_or_below_impaired():
    floor = {"success_rate": _rate([0.478] * 10), "lift_success_rate": _rate([0.0] * 10)}
    # the situation of the first trained runs: healthy below doing nothing
    at_floor = recovery(_conditions(0.361, 0.206, 0.273, lift=(0.0, 0.0, 0.0)), {"zero_action": floor})
    assert at_floor["valid"] is False and "zero-action floor" in at_floor["reason"]
    assert at_floor["paper"]["lift_success_rate"] is None  # 0 / 0
    below = recovery(_conditions(0.9, 0.95, 0.9), {"zero_action": floor})
    assert below["valid"] is False and "not clearly above impaired" in below["reason"]
    assert mean_recovery([at_floor, recovery(_conditions(0.8, 0.4, 0.7), {"zero_action": floor})])["valid"] is False


def test_recovery_with_a_feedforward_is_judged_against_the_hand_at_rest():
    """The tomato can's case: the CMC feed-forward alone lifts in most trials (a controller, not doing
    nothing); validity asks healthy above the hand at rest, the margin over the feed-forward is reported."""
    feedforward = {"success_rate": _rate([1.0] * 26 + [0.4] * 4), "lift_success_rate": _rate([1.0] * 27 + [0.0] * 3)}
    at_rest = {"success_rate": _rate([0.478] * 30), "lift_success_rate": _rate([0.0] * 30)}
    conditions = _conditions(1.0, 0.65, 0.9, lift=(1.0, 0.32, 0.81))
    result = recovery(conditions, {"zero_action": feedforward, "no_feedforward": at_rest})
    assert result["valid"] is True, result["reason"]
    # lift: 1.0 - 0.9 = 0.1 < 2 SE (2 * 0.3 / sqrt(30) = 0.110): not clearly above the feed-forward alone
    assert result["above_feedforward"] == {"success_rate": True, "lift_success_rate": False}
    judged_by_feedforward = recovery(conditions, {"zero_action": feedforward})
    assert judged_by_feedforward["valid"] is False and "zero-action floor (90.0%)" in judged_by_feedforward["reason"]
    assert "above_feedforward" not in judged_by_feedforward
    assert describe_recovery(result).endswith("valid (healthy not clearly above the feed-forward alone on lift-phase success)")
    at_rest_only = recovery(_conditions(0.5, 0.2, 0.4, lift=(0.0, 0.0, 0.0)), {"zero_action": feedforward, "no_feedforward": at_rest})
    assert at_rest_only["valid"] is False and "hand-at-rest floor (47.8%)" in at_rest_only["reason"]


def test_clearly_above_needs_the_margin_and_two_standard_errors():
    assert not clearly_above(_rate([0.5 + MIN_MARGIN / 2] * 4), _rate([0.5] * 4))
    assert clearly_above(_rate([0.5 + 2 * MIN_MARGIN] * 4), _rate([0.5] * 4))
    noisy = _rate([0.0, 1.0] * 2)  # mean 0.5, std 0.5: standard error 0.25
    assert not clearly_above(noisy, _rate([0.3] * 4))


def test_glove_at_zero_action_leaves_the_impaired_hand_unchanged(reference):
    task = evaluation_config(TrackingConfig()).with_fields(episode_steps=25)
    hand_policy = lambda observation: np.clip(np.sin(observation[:45]), -1, 1).astype(np.float32)  # noqa: E731
    impaired = TrackingEnv(reference, task, model=shared_scene(OBJECT, SARCOPENIA))
    idle_glove = GloveEnv(reference, task, hand_policy, SARCOPENIA, GloveConfig(sheath_friction_n=0.0))
    without, with_glove = run_trials(impaired, hand_policy, 1)[0], run_trials(idle_glove, zero_action(idle_glove), 1)[0]
    for key in without.series:
        np.testing.assert_allclose(with_glove.series[key], without.series[key], atol=1e-9, err_msg=key)
    assert with_glove.series["glove_force_n"].max() == 0.0


@pytest.mark.parametrize("step, shadows", [(0, True), (60, False)])  # videos render without shadows (3.5-6x faster)
def test_video_frames_show_the_hand_and_the_object(evaluated, step, shadows):
    import mujoco

    from exoglove.evaluation.videos import EpisodeRenderer
    from exoglove.sim.scene import hand_geoms, subtree_geoms

    evaluated.reset(seed=0)
    for _ in range(step):
        evaluated.step(zero_action(evaluated)(None))
    renderer = EpisodeRenderer(evaluated, shadows=shadows)
    try:
        frame, ids = renderer.frame(), renderer.segmentation()
        assert renderer.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] == shadows
    finally:
        renderer.close()
    assert frame.shape == (480, 640, 3)
    model = evaluated.model
    hand = np.isin(ids, hand_geoms(model, colliding=None))
    obj = np.isin(ids, subtree_geoms(model, OBJECT))
    assert 0.05 < hand.mean() < 0.8, hand.mean()  # the hand is in the frame and takes a fair share of it
    assert obj.mean() > 0.005, obj.mean()


def test_paper_config_rewards_r_demo_plus_r_obj_only(reference):
    from exoglove.tasks.config import paper_config

    env = TrackingEnv(reference, paper_config(terminate_object_error_m=0.001))
    observation, _ = env.reset(seed=0)
    terminated = False
    while not terminated:
        observation, reward, terminated, truncated, info = env.step(zero_action(env)(observation))
        assert reward == pytest.approx(info["reward_demo"] + info["reward_object"])
        assert info["reward_lift_bonus"] == 0.0 and info["reward_termination"] == 0.0
        assert not truncated


def test_env_steps_count_the_prior_share_per_object():
    """The committed Fig. 5 policy fine-tuned from the prior counts its own 61,440 steps plus the prior's
    300k shared over the prior's six objects (11 sequences); the scratch one only its own."""
    from exoglove.evaluation.evaluate import prior_share_env_steps
    from exoglove.training.runs import RunFolder

    with_prior = RunFolder("models/transfer/with-prior").load_config()
    assert with_prior.init_from == "models/prior"
    assert prior_share_env_steps(with_prior.init_from) == 303_104 // 6
    assert prior_share_env_steps(RunFolder("models/transfer/scratch").load_config().init_from) == 0


@pytest.mark.slow
def test_an_evaluation_split_over_worker_processes_gives_the_trials_of_one_process():
    """``play`` spreads the seeds over spawned workers; each trial is its seed's, so the committed tomato policy's
    trials, floors and rates are the same with two workers as in this process (and it lifts the can)."""
    import functools

    from exoglove.evaluation.evaluate import run_setups
    from exoglove.envs.trials import play

    run = "models/manipulation/005_tomato_soup_can/005_tomato_soup_can-20200709_142853"
    setups = functools.partial(run_setups, run, "final", None)
    alone, split = play(setups, 3, first_seed=1, workers=1), play(setups, 3, first_seed=1, workers=2)
    assert list(alone) == list(split) and len(alone) == 1
    for a, b in zip(alone.values(), split.values()):
        assert [t.seed for t in b.trials] == [1, 2, 3] and a.summary == b.summary and a.floors == b.floors
        assert all(np.array_equal(x.series["object_error_m"], y.series["object_error_m"]) for x, y in zip(a.trials, b.trials))
        assert a.summary["lift_success_rate"]["mean"] >= 0.9 and a.floors["no_feedforward"]["lift_success_rate"]["mean"] < 0.1
