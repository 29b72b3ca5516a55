"""The MJX backend: the JAX task against the CPU env (Brax PPO into a run folder: ``test_mjx_training.py``,
a file of its own so that the two slow compiles run on different pytest-xdist workers).

CPU JAX compiles MJX's step slowly, so each of the two slow tests compiles it once: short episodes, a
batch of two, two physics steps per control step in the parity test and one in the Brax run
(``frame_skip`` is a task setting both backends share). Measured on the 2-core machine under load
(load average 5–9): parity ≈ 270 s (130 s of it compiling the step), the Brax smoke run ≈ 275 s — over
the 60 s the project aims at; XLA's CPU compile of MJX's step is the floor.
"""

import jax
import numpy as np
import pytest

from exoglove.envs.mjx_tracking import MjxTrackingEnv, cpu_rollout, max_differences, rollout
from exoglove.errors import UserError
from exoglove.references.synthetic import synthesize
from exoglove.tasks.config import TrackingConfig

pytestmark = pytest.mark.slow  # compiles the MJX task

OBJECT = "005_tomato_soup_can"
PARITY_STEPS = 4
#: Parity tolerances (float64 on both sides). Measured: qpos within 3e-8 until the fingers first touch
#: (step 4), then 1.7e-5; joint velocities then 8.6e-3 rad/s of up to 11.5 rad/s; rewards 4.4e-6. MJX
#: and MuJoCo C differ in contact generation and solver details, so states drift apart once in contact.
QPOS_TOLERANCE = 1e-4
VELOCITY_TOLERANCE = 2e-2
REWARD_TOLERANCE = 1e-4
#: The observation's joint velocities (after the 29 joint positions).
VELOCITIES = slice(29, 58)


@pytest.fixture(scope="module")
def reference():
    return synthesize(OBJECT)


@pytest.fixture(scope="module")
def parity(reference):
    """The same small actions played on the MJX task (batch 2) and the CPU env, in float64."""
    config = TrackingConfig().with_fields(collision="mjx", frame_skip=2, episode_steps=PARITY_STEPS)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (PARITY_STEPS, 2, 45))
    with jax.enable_x64(True):
        env = MjxTrackingEnv(reference, config)
        record = rollout(env, actions)
    return record, cpu_rollout(env.cpu_env, actions)


def test_the_mjx_task_matches_the_cpu_env_over_an_episode(parity):
    mjx_record, cpu_record = parity
    differences = max_differences(mjx_record, cpu_record)
    assert differences["qpos"] <= QPOS_TOLERANCE
    obs_error = np.abs(mjx_record["obs"] - cpu_record["obs"])
    assert obs_error[..., VELOCITIES].max() <= VELOCITY_TOLERANCE
    obs_error[..., VELOCITIES] = 0.0
    assert obs_error.max() <= QPOS_TOLERANCE
    assert differences["reward"] <= REWARD_TOLERANCE
    for name in ("object_error_m", "accumulated_error_m", "pip_wrist_m", "reward_demo", "reward_object"):
        assert differences[name] <= REWARD_TOLERANCE, name
    for name in ("success", "success_rate", "lift_phase", "lift_success_rate", "reference_step", "physics_diverged"):
        assert differences[name] == 0.0, name
    assert mjx_record["done"][-1].tolist() == [1.0, 1.0] and not mjx_record["done"][:-1].any()
    assert mjx_record["reward"].std() > 0  # the actions moved the hand: the rewards are not a constant


@pytest.mark.parametrize("part, field, value", [("action", "feedforward", "cmc"), ("action", "muscle_action", "synergy"),
                                                ("scene", "collision", "mujoco")])
def test_the_mjx_task_refuses_what_it_cannot_run_naming_the_field(reference, part, field, value):
    config = TrackingConfig().with_fields(**{"collision": "mjx", field: value})
    with pytest.raises(UserError, match=rf"^TrackingConfig\.{part}\.{field}='{value}' is not supported by the MJX backend; valid: "):
        MjxTrackingEnv(reference, config)
