"""The batched vec env against the reference: ``BatchedTrackingVecEnv`` (physics on worker threads, the
task half batched with numpy) gives a ``DummyVecEnv`` of the same ``TrackingEnv``s' results, step for
step, for every task option; environments it does not batch fall back to their own ``step``."""

import functools

import numpy as np
import pytest
import torch
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from exoglove.envs.glove import GloveEnv
from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.vector import BatchedTrackingVecEnv
from exoglove.references.synthetic import synthesize
from exoglove.sim.impairment import SARCOPENIA
from exoglove.tasks.config import TrackingConfig, prior_config
from exoglove.tasks.curriculum import CurriculumConfig
from exoglove.tasks.rewards import RewardConfig

OBJECT = "005_tomato_soup_can"
TOLERANCE = 1e-9

#: Every option of the task half of the step, and short episodes so that the auto-reset runs.
CONFIGS = {
    "prior": prior_config(episode_steps=5),
    "gated_terms": TrackingConfig().with_fields(rewards=RewardConfig(object_reward_needs_contact=True, contact_bonus_weight=0.5,
                                                       lift_bonus_needs_lift_off=True),
                                  start="pregrasp", reset_noise_std=0.05, episode_steps=6, hold_last_frame=False),
    "myosuite_rotation": TrackingConfig().with_fields(rewards=RewardConfig(rotation_error="myosuite", wrist_object_weight=1.0),
                                        object_target="reference_position", arm_action="absolute", start="random_phase"),
    "terminations": TrackingConfig().with_fields(terminate_wrist_object_m=0.02, terminate_object_error_m=0.004, start="pregrasp"),
    "assist_curriculum": TrackingConfig().with_fields(curriculum=CurriculumConfig(object_assist=1.0, duration_steps=100,
                                                                    final_terminate_object_error_m=0.05),
                                        start="random_phase"),
    "synergies_reference_hand": TrackingConfig().with_fields(muscle_action="synergy", demo_targets="reference_hand",
                                               mount="positioner", contact="grip", obs_noise_std=0.01),
}
#: Terms each configuration's seeded run makes nonzero somewhere (so that their equality is tested).
EXERCISED = {"prior": {"reward_demo"}, "gated_terms": {"reward_contact", "reward_object", "reward_termination"},
             "myosuite_rotation": {"reward_lift_bonus", "reward_wrist_object"}, "terminations": {"reward_termination"},
             "assist_curriculum": {"reward_lift_bonus", "reward_object"}, "synergies_reference_hand": {"reward_object"}}


@pytest.fixture(scope="module")
def reference():
    return synthesize(OBJECT)


def assert_same_step(expected, actual):
    """Observations, rewards and dones equal, every info value within TOLERANCE."""
    (obs, rewards, dones, infos), (batched_obs, batched_rewards, batched_dones, batched_infos) = expected, actual
    np.testing.assert_allclose(batched_obs, obs, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(batched_rewards, rewards, rtol=0, atol=TOLERANCE)
    np.testing.assert_array_equal(batched_dones, dones)
    for info, batched_info in zip(infos, batched_infos):
        assert batched_info.keys() == info.keys()
        for key, value in info.items():
            if key == "episode":  # Monitor's episode summary: its wall-clock time "t" differs
                assert (batched_info[key]["r"], batched_info[key]["l"]) == pytest.approx((value["r"], value["l"]))
            else:
                np.testing.assert_allclose(batched_info[key], value, rtol=0, atol=TOLERANCE, err_msg=key)


def run_side_by_side(fns, steps: int, action_dim: int = 45, before_step=None) -> tuple[BatchedTrackingVecEnv, int, set]:
    """Step a DummyVecEnv and a BatchedTrackingVecEnv of ``fns`` with the same seeded actions,
    asserting the same results each step; the batched vec env, the number of episode ends and the
    reward terms that were nonzero."""
    sequential, batched = DummyVecEnv(fns), BatchedTrackingVecEnv(fns, n_threads=2)
    for vec in (sequential, batched):
        vec.seed(3)
    np.testing.assert_array_equal(batched.reset(), sequential.reset())
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, len(fns), action_dim)).astype(np.float32)
    episode_ends, nonzero = 0, set()
    for step, action in enumerate(actions):
        if before_step is not None:
            for vec in (sequential, batched):
                before_step(vec, step)
        expected = sequential.step(action)
        assert_same_step(expected, batched.step(action))
        episode_ends += int(expected[2].sum())
        nonzero |= {key for info in expected[3] for key, value in info.items() if key.startswith("reward_") and value}
    batched.close()
    return batched, episode_ends, nonzero


@pytest.mark.parametrize("name", list(CONFIGS))
def test_batched_steps_equal_the_sequential_env_for_every_task_option(reference, name):
    config = CONFIGS[name]
    fns = [functools.partial(TrackingEnv, reference, config)] * 3

    def curriculum(vec, step):
        vec.env_method("set_training_steps", 10 * step)

    hook = curriculum if config.curriculum.active else None
    batched, episode_ends, nonzero = run_side_by_side(fns, 12, 65 if config.action.muscle_action == "synergy" else 45, hook)
    assert batched.batched
    assert EXERCISED[name] <= nonzero
    if config.episode.episode_steps or name == "terminations":
        assert episode_ends >= 3  # the auto-reset and terminal observations were compared too


def test_batched_steps_equal_the_sequential_env_with_two_objects_and_the_feedforward(reference):
    other = synthesize("006_mustard_bottle")
    config = TrackingConfig().with_fields(feedforward="cmc", mount="positioner", contact="grip", episode_steps=3)
    fns = [functools.partial(TrackingEnv, motion, config) for motion in (reference, other, reference)]
    batched, *_ = run_side_by_side(fns, 4)
    assert batched.batched


def test_a_divergence_in_one_environment_is_flagged_as_sequentially(reference):
    fns = [functools.partial(TrackingEnv, reference)] * 3

    def blow_up(vec, step):
        if step == 1:
            vec.envs[1].unwrapped.data.qvel[10] = np.nan

    run_side_by_side(fns, 3, before_step=blow_up)
    vec = BatchedTrackingVecEnv(fns, n_threads=2)
    vec.seed(0)
    vec.reset()
    vec.envs[1].data.qvel[10] = np.nan
    _, rewards, dones, infos = vec.step(np.zeros((3, 45), np.float32))
    assert [info["physics_diverged"] for info in infos] == [False, True, False]
    assert rewards[1] == 0.0 and dones.tolist() == [False, True, False]
    vec.close()


class _ElementwiseHand:
    """A frozen hand whose batched and single answers are exactly equal (elementwise arithmetic only)."""

    def __init__(self):
        self.batches = 0

    def __call__(self, observation):
        return np.tanh(0.1 * observation[:45]).astype(np.float32)

    def batch(self, observations):
        self.batches += 1
        return np.tanh(0.1 * observations[:, :45]).astype(np.float32)


def test_glove_environments_step_batched_with_one_hand_policy_call_per_chunk(reference):
    """The glove task on the batched path (one frozen-hand evaluation per chunk, the glove's forces and effort term
    per environment) gives what each environment's own step gives; a hand policy without ``batch`` is called per
    environment, still on the batched path."""
    config = TrackingConfig().with_fields(episode_steps=4, rewards=RewardConfig(glove_effort_weight=-0.01))
    elementwise = _ElementwiseHand()
    for hand in (elementwise, lambda observation: np.full(45, 0.2, dtype=np.float32)):
        fns = [functools.partial(GloveEnv, reference, config, hand, SARCOPENIA)] * 5
        batched, episode_ends, nonzero = run_side_by_side(fns, 9, 3)
        assert batched.batched and episode_ends >= 5 and "reward_glove_effort" in nonzero
        if hand is elementwise:
            assert elementwise.batches == 9 * len(batched.chunks) < 9 * 5  # one call per chunk, chunks of 1-2 envs


def test_wrapped_or_mixed_environments_step_one_by_one_with_the_same_results(reference):
    monitored = [lambda: Monitor(TrackingEnv(reference, TrackingConfig().with_fields(episode_steps=4)))] * 2
    mixed = [functools.partial(TrackingEnv, reference, config) for config in (TrackingConfig(), prior_config())]
    for fns, action_dim in ((monitored, 45), (mixed, 45)):
        batched, *_ = run_side_by_side(fns, 5, action_dim)
        assert not batched.batched


def test_one_thread_steps_inline_with_the_same_results(reference):
    fns = [functools.partial(TrackingEnv, reference, prior_config(episode_steps=4))] * 2
    actions = np.random.default_rng(1).uniform(-1, 1, (6, 2, 45)).astype(np.float32)
    vecs = [BatchedTrackingVecEnv(fns, n_threads=threads) for threads in (1, 2)]
    for vec in vecs:
        vec.seed(5)
        vec.reset()
    for action in actions:
        assert_same_step(vecs[0].step(action), vecs[1].step(action))
    assert [len(vec.chunks) for vec in vecs] == [1, 2]  # one thread: the physics inline, one chunk
    for vec in vecs:
        vec.close()


def test_training_on_the_batched_env_equals_training_on_the_sequential_env(reference):
    from stable_baselines3.common.vec_env import VecMonitor

    from exoglove.training.envs import normalized, tracking_env_fns
    from exoglove.training.ppo import PPOConfig, make_ppo

    fns = tracking_env_fns([reference], prior_config(episode_steps=20), 2)
    parameters = []
    for vec in (DummyVecEnv(fns), BatchedTrackingVecEnv(fns, n_threads=2)):
        vec.seed(0)
        model = make_ppo(normalized(VecMonitor(vec)), PPOConfig(steps_per_update=32, batch_size=16, n_epochs=2), seed=0)
        model.learn(64)
        parameters.append(torch.cat([p.detach().flatten() for p in model.policy.parameters()]))
        vec.close()
    # the same rollouts to the bit, so the same updates: the learned parameters are equal, not merely close
    assert torch.equal(parameters[0], parameters[1])
