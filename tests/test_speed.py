"""The throughput benchmarks measure what they say: raw physics on several threads steps the same
physics as on one, and ``bench train`` reports its ratios to the measured ceiling."""

import mujoco
import numpy as np
import pytest

from exoglove.envs.speed import _raw_controls, _step_raw, parallel_raw_physics_rate
from exoglove.envs.tracking import prior_config
from exoglove.references.synthetic import synthesize
from exoglove.training.envs import tracking_env_fns
from exoglove.training.speed import benchmark_training

OBJECT = "005_tomato_soup_can"


@pytest.fixture(scope="module")
def env():
    return tracking_env_fns([synthesize(OBJECT)], prior_config(), 1)[0]()


def test_stepping_several_datas_in_turn_gives_each_the_physics_of_one_alone(env):
    actions = np.random.default_rng(0).uniform(-1, 1, (12, env.action_space.shape[0]))
    controls, initial_qpos = _raw_controls(env, actions)
    alone, pair = mujoco.MjData(env.model), [mujoco.MjData(env.model) for _ in range(2)]
    _step_raw(env.model, [alone], controls, initial_qpos, env.config.frame_skip, episode_steps=5)
    _step_raw(env.model, pair, controls, initial_qpos, env.config.frame_skip, episode_steps=5)
    assert np.abs(alone.qpos - initial_qpos).max() > 1e-3  # it moved
    for data in pair:
        np.testing.assert_array_equal(data.qpos, alone.qpos)
        assert data.time == pytest.approx(alone.time)  # the reset every 5 steps ran: 2 steps since the last one
    assert alone.time == pytest.approx(2 * env.config.frame_skip * env.model.opt.timestep)


def test_parallel_raw_physics_counts_every_thread_and_data(env):
    actions = np.random.default_rng(0).uniform(-1, 1, (8, env.action_space.shape[0]))
    rate = parallel_raw_physics_rate(env, actions, n_threads=2, datas_per_thread=2)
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
