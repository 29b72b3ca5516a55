"""The throughput benchmarks measure what they say: raw physics on several threads steps the same
physics as on one, and ``bench train`` reports its ratios to the measured ceiling."""

import mujoco
import numpy as np
import pytest

from exoglove.envs.speed import _step_raw, parallel_raw_physics_rate, task_episodes
from exoglove.references.synthetic import synthesize
from exoglove.tasks.config import prior_config
from exoglove.training.envs import tracking_env_fns
from exoglove.training.speed import benchmark_training

pytestmark = pytest.mark.slow  # benchmarks physics and training

OBJECT = "005_tomato_soup_can"


@pytest.fixture(scope="module")
def env():
    return tracking_env_fns([synthesize(OBJECT)], prior_config(), 1)[0]()


def test_raw_physics_replays_the_tasks_own_episodes(env):
    """The raw loop steps what the task steps: from each episode's start (seeded, random phase) with the
    task's controls it reaches the task's own states, bit for bit; several datas in turn each get the
    physics of one alone."""
    actions = np.random.default_rng(0).uniform(-1, 1, (12, env.action_space.shape[0]))
    episodes = task_episodes(env, actions, episode_steps=5)
    assert [len(controls) for _, controls in episodes] == [5, 5, 2]
    env.reset(seed=2)  # the third episode, by the task itself
    start_qpos = env.data.qpos.copy()
    for action in actions[10:]:
        env.step(action)
    alone, pair = mujoco.MjData(env.model), [mujoco.MjData(env.model) for _ in range(2)]
    assert _step_raw(env.model, [alone], episodes, env.config.action.frame_skip) == 12
    assert _step_raw(env.model, pair, episodes, env.config.action.frame_skip) == 24
    assert np.abs(alone.qpos - start_qpos).max() > 1e-4  # it moved
    np.testing.assert_array_equal(alone.qpos, env.data.qpos)
    for data in pair:
        np.testing.assert_array_equal(data.qpos, alone.qpos)
    env.reset(seed=0)
    first_start = env.data.qpos.copy()
    env.reset(seed=1)
    assert np.abs(env.data.qpos - first_start).max() > 1e-3  # the episodes start at different phases


def test_parallel_raw_physics_counts_every_thread_and_data(env):
    actions = np.random.default_rng(0).uniform(-1, 1, (8, env.action_space.shape[0]))
    rate = parallel_raw_physics_rate(env, task_episodes(env, actions), n_threads=2, datas_per_thread=2)
    assert 10 < rate < 1e6


def test_bench_train_reports_the_ratios_to_raw_physics_on_every_core():
    result = benchmark_training(steps=256, n_envs=4, rounds=1)
    for key in ("raw_env_steps_per_s", "raw_parallel_env_steps_per_s", "raw_parallel_vec_layout_env_steps_per_s",
                "vec_env_steps_per_s", "training_env_steps_per_s"):
        assert result[key] > 10, key
    cores = result["cores"]
    assert result["raw_parallel_scaling"] == pytest.approx(result["raw_parallel_env_steps_per_s"]
                                                           / (cores * result["raw_env_steps_per_s"]))
    assert result["vec_env_parallel_ratio"] == pytest.approx(result["vec_env_steps_per_s"]
                                                             / result["raw_parallel_env_steps_per_s"])
    assert result["training_parallel_ratio"] == pytest.approx(result["training_env_steps_per_s"]
                                                              / result["raw_parallel_env_steps_per_s"])
    assert 0 < result["raw_parallel_cpu_ms_per_env_step"] < 100
    split = result["split_ms_per_env_step"]
    assert set(split) == {"physics_cpu", "actions_and_cmc_cpu", "vec_main_thread_cpu", "vec_step_wall",
                          "policy_and_rollout_wall", "ppo_update_wall"}
    assert split["physics_cpu"] > split["actions_and_cmc_cpu"] > 0 and split["ppo_update_wall"] > 0
    # the parts inside PPO's wall clock add up to it
    assert split["vec_step_wall"] + split["policy_and_rollout_wall"] + split["ppo_update_wall"] == pytest.approx(
        1e3 / result["training_env_steps_per_s"], rel=0.05)
