"""The training curriculum: its schedules, the object-assist force and its physical effect, the batched
vec env carrying the force, the training callback, and evaluation without help."""

import dataclasses
import functools

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import evaluation_config
from exoglove.envs.vector import BatchedTrackingVecEnv
from exoglove.errors import UserError
from exoglove.references.synthetic import synthesize
from exoglove.tasks.config import TrackingConfig
from exoglove.tasks.curriculum import CurriculumConfig

OBJECT = "005_tomato_soup_can"
ASSIST = CurriculumConfig(object_assist=1.0, duration_steps=1000, final_terminate_object_error_m=0.05)


@pytest.fixture(scope="module")
def reference():
    return synthesize(OBJECT)


def test_help_is_withdrawn_linearly_and_the_threshold_tightens():
    assert [ASSIST.assist_strength(n) for n in (0, 250, 1000, 5000)] == [1.0, 0.75, 0.0, 0.0]
    assert ASSIST.terminate_object_error_m(0.25, 500) == pytest.approx(0.15)
    assert ASSIST.terminate_object_error_m(0.25, 2000) == pytest.approx(0.05)
    assert ASSIST.terminate_object_error_m(None, 500) is None
    assert not CurriculumConfig().active and ASSIST.active
    with pytest.raises(UserError, match="curriculum.object_assist"):
        CurriculumConfig(object_assist=-1)


def test_assist_force_cancels_the_weight_and_pulls_toward_the_reference(reference):
    env = TrackingEnv(reference, TrackingConfig().with_fields(curriculum=ASSIST))
    env.reset(seed=0)
    index = env.scene_index
    weight_n = env.model.body_subtreemass[index.object_root] * 9.81
    target = env.step_targets()["target_com_m"][1]
    expected = 100.0 * (target - env.data.xipos[index.object_com])  # at rest: no damping term
    expected[2] += weight_n
    np.testing.assert_allclose(env.assist_force_n(), expected, rtol=1e-3)
    env.set_training_steps(500)
    np.testing.assert_allclose(env.assist_force_n(), 0.5 * expected, rtol=1e-3)
    assert env.terminate_object_error_m == pytest.approx(0.15)


def _passive_lift_success(reference, curriculum: CurriculumConfig) -> float:
    env = TrackingEnv(reference, TrackingConfig().with_fields(curriculum=curriculum))
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    action[6:] = -1.0  # muscles relaxed: the hand does not hold the object
    done, info = False, {}
    while not done:
        _, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return info["lift_success_rate"]


def test_full_assist_carries_the_object_along_the_reference_without_the_hand(reference):
    assisted = _passive_lift_success(reference, dataclasses.replace(ASSIST, final_terminate_object_error_m=None))
    assert _passive_lift_success(reference, CurriculumConfig()) == 0.0
    assert assisted > 0.6


def test_batched_vec_env_applies_the_assist_force_like_sequential_stepping(reference):
    fns = [functools.partial(TrackingEnv, reference, TrackingConfig().with_fields(curriculum=ASSIST))] * 2
    actions = np.random.default_rng(0).uniform(-1, 1, (2, 45)).astype(np.float32)
    sequential, batched = DummyVecEnv(fns), BatchedTrackingVecEnv(fns, n_threads=2)
    for vec in (sequential, batched):
        vec.seed(3)
        vec.reset()
    np.testing.assert_array_equal(sequential.step(actions)[0], batched.step(actions)[0])
    batched.env_method("set_training_steps", 1000)
    assert batched.get_attr("assist_strength") == [0.0, 0.0]
    batched.close()


def test_evaluation_never_assists():
    task = evaluation_config(TrackingConfig().with_fields(curriculum=ASSIST))
    assert task.curriculum == CurriculumConfig()


def test_training_callback_sets_each_rollouts_strength(reference):
    from exoglove.training.envs import make_vec_env, normalized, tracking_env_fns
    from exoglove.training.ppo import PPOConfig, make_ppo
    from exoglove.training.train import CurriculumCallback

    vec = normalized(make_vec_env(tracking_env_fns([reference], TrackingConfig().with_fields(curriculum=ASSIST), 2), seed=0))
    model = make_ppo(vec, PPOConfig(steps_per_update=128, batch_size=64, n_epochs=1), seed=0)
    model.learn(256, callback=CurriculumCallback())
    # the second rollout started after 128 steps of the 1000-step curriculum
    assert vec.get_attr("assist_strength") == [pytest.approx(1 - 128 / 1000)] * 2
    assert vec.get_attr("terminate_object_error_m") == [pytest.approx(0.25 - 0.2 * 128 / 1000)] * 2
    vec.close()


def test_the_start_curriculum_moves_the_start_from_the_pregrasp_frame_back_to_the_first(reference):
    """Episodes start at the pregrasp frame when training begins, between a step halfway back and the pregrasp frame
    halfway through, at the task's start (the first frame) once it is done; evaluation starts at the first frame."""
    curriculum = CurriculumConfig(start_from_pregrasp=True, duration_steps=1000)
    env = TrackingEnv(reference, TrackingConfig().with_fields(curriculum=curriculum))
    pregrasp = env.schedule.pregrasp_step
    assert pregrasp > 10 and curriculum.active

    def starts(env_steps):
        env.set_training_steps(env_steps)
        return {env.reset(seed=seed)[1]["reference_step"] for seed in range(12)}

    assert starts(0) == {pregrasp}
    halfway = starts(500)
    assert min(halfway) >= round(pregrasp / 2) and max(halfway) <= pregrasp and len(halfway) > 2
    assert starts(1000) == {0}
    assert TrackingEnv(reference, evaluation_config(env.config)).reset(seed=0)[1]["reference_step"] == 0
