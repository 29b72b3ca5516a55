"""The MJX backend's training: Brax PPO into a run folder that the CPU ``exoglove evaluate`` runs
(one compile of MJX's step inside Brax's training step; see ``test_mjx.py`` for the cost)."""

import json

import jax
import numpy as np
import pytest

from exoglove.cli import main
from exoglove.references.synthetic import synthesize
from exoglove.tasks.config import TrackingConfig
from exoglove.training.mjx_ppo import BraxPPOConfig, train_mjx
from exoglove.training.ppo import PPOConfig
from exoglove.training.runs import TrainingSettings
from exoglove.training.stages import STAGES

pytestmark = pytest.mark.slow  # compiles MJX and trains with Brax

OBJECT = "005_tomato_soup_can"


@pytest.fixture(scope="module")
def reference():
    return synthesize(OBJECT)


def test_a_brax_smoke_run_writes_a_run_folder_that_evaluate_runs(reference, tmp_path, capsys):
    path = reference.save(tmp_path / "reference.npz")
    tracking = TrackingConfig().with_fields(collision="mjx", frame_skip=1, episode_steps=8)
    settings = TrainingSettings(ppo=PPOConfig(net_arch=(16, 8)), eval_trials=1)
    config = STAGES["manipulation"].run_config([path], steps=40, settings=settings, tracking=tracking)
    brax = BraxPPOConfig(num_envs=4, batch_size=4, num_minibatches=1, unroll_length=5, num_updates_per_batch=1,
                         num_evals=3, run_evals=False)  # two updates of 20 env steps
    folder, (make_policy, params) = train_mjx(tmp_path / "run", config, brax, progress=False)
    for name in ("config.json", "metadata.json", "brax_ppo.json", "final/model.zip", "final/vecnormalize.pkl"):
        assert (folder.path / name).is_file(), name
    curve = folder.learning_curve.read_text().splitlines()
    assert len(curve) == 4 and curve[0].startswith("env_steps,")  # header, before and after each update
    assert [row.split(",")[0] for row in curve[1:]] == ["0", "20", "40"]
    assert folder.load_config().steps == 40

    from exoglove.training.policies import load_run_policy

    cpu_policy, env_steps, _ = load_run_policy(folder.path)
    assert env_steps == 40
    observations = np.random.default_rng(1).normal(size=(6, params[0].mean.shape[0])).astype(np.float32)
    brax_actions = np.asarray(make_policy(params, deterministic=True)(observations, jax.random.PRNGKey(0))[0])
    exported = np.stack([cpu_policy(o) for o in observations])
    np.testing.assert_allclose(exported, np.clip(brax_actions, -1, 1), atol=1e-5)
    assert np.abs(brax_actions).max() > 1e-3  # a real network, not zeros

    main(["evaluate", str(folder.path), "--trials", "1", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert result["trials"] == 1 and result["env_steps"] == 40 and 0.0 <= result["success_rate"]["mean"] <= 1.0


def test_training_on_mjx_refuses_the_cpu_collision_geometry_in_one_line(reference, tmp_path, capsys):
    path = reference.save(tmp_path / "reference.npz")
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "manipulation", "--references", str(path), "--steps", "10", "--out", str(tmp_path / "run"),
              "--backend", "mjx"])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err == ("exoglove: error: TrackingConfig.scene.collision='mujoco' is not supported by the MJX "
                                       "backend; valid: 'mjx' (MJX has no ellipsoid–box or cylinder–box collision)\n")
    assert not (tmp_path / "run").exists()
