"""Parity with a real peer: MyoSuite 2.12.2's TrackEnv on its own MyoDex task and model.

Both environments read the same states (MyoSuite's, after each of its steps under random actions);
with :func:`myodex_config` the object reward terms, the lift bonus and the termination must agree.
"""

import mujoco
import numpy as np
import pytest

from exoglove.envs.tracking import TrackingEnv
from exoglove.references.importers.myodex import load_myodex
from exoglove.sim.assets import myodex_motions_dir
from exoglove.tasks.config import myodex_config


@pytest.fixture(scope="module")
def pair():
    from myosuite.utils import gym as myosuite_gym

    myosuite = myosuite_gym.make("MyoHandCylindermediumLift-v0").unwrapped
    reference = load_myodex(myodex_motions_dir() / "MyoHand_cylindermedium_lift.npz")
    return myosuite, TrackingEnv(reference, myodex_config(), model=myosuite.mj_model)


def _compare(pair, seed: int, actions: str) -> tuple[int, int]:
    """Step MyoSuite with random or zero actions; at each step assert that our object reward, lift
    bonus and termination read from its state equal its own; return (steps compared, bonus steps)."""
    myosuite, ours = pair
    myosuite.reset(seed=seed)
    rng = np.random.default_rng(seed)
    compared, bonuses = 0, 0
    for step in range(1, 75):
        myosuite.step(rng.uniform(-1, 1, 45) if actions == "random" else np.zeros(45))
        expected = myosuite.rwd_dict
        ours.set_reference_state(min(step, ours.schedule.steps - 1))  # compared with that reference step; the state is MyoSuite's
        ours.data.qpos[:], ours.data.qvel[:], ours.data.act[:] = (
            myosuite.mj_data.qpos, myosuite.mj_data.qvel, myosuite.mj_data.act)
        mujoco.mj_kinematics(ours.model, ours.data)
        measurement = ours.measure()
        terminated = ours.terminated(measurement)
        terms = ours.reward_terms(measurement, terminated)
        assert terms["object"] + terms["wrist_object"] == pytest.approx(float(expected["object"]), abs=1e-6)
        assert terms["lift_bonus"] == float(expected["bonus"])
        assert terminated == bool(expected["done"])
        compared += 1
        bonuses += terms["lift_bonus"] > 0
        if terminated:
            break
    return compared, bonuses


@pytest.mark.parametrize("seed", [0, 1])
def test_object_reward_bonus_and_termination_match_myosuite(pair, seed):
    compared, _ = _compare(pair, seed, "random")
    assert compared >= 10


def test_the_lift_bonus_fires_and_matches_at_zero_action(pair):
    """MyoSuite's own hand at zero action lifts the cylinder for a few steps: the bonus is compared firing."""
    compared, bonuses = _compare(pair, 0, "zero")
    assert compared >= 10 and bonuses >= 1
