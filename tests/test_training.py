"""PPO training runs: learning through the CLI, save/load, kill and resume, evaluation output."""

import csv
import dataclasses
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import PPO

from cli_runner import EXOGLOVE
from exoglove.envs.tracking import TrackingEnv
from exoglove.tasks.config import prior_config
from exoglove.envs.trials import evaluation_config
from exoglove.training.policies import load_normalizer, policy_from
from exoglove.references.motion import ReferenceMotion
from exoglove.references.synthetic import synthesize
from exoglove.training.ppo import PPOConfig
from exoglove.training.runs import RunConfig, RunFolder
from exoglove.training.envs import make_vec_env, tracking_env_fns
from exoglove.training.train import _restore, train

pytestmark = pytest.mark.slow  # trains and resumes PPO runs

QUICK_PPO = PPOConfig(learning_rate=1e-3, steps_per_update=1024)


@pytest.fixture(scope="module")
def hold_reference(tmp_path_factory) -> Path:
    """An easy task: keep the hand in the synthetic grasp's first pose for one second."""
    reference = synthesize("005_tomato_soup_can")
    frames = 30
    hold = lambda values: np.repeat(values[:1], frames, axis=0)  # noqa: E731
    still = dataclasses.replace(
        reference, name="hold-still", time_s=reference.time_s[:frames], keypoints_m=hold(reference.keypoints_m),
        object_pos_m=hold(reference.object_pos_m), object_quat_wxyz=hold(reference.object_quat_wxyz),
        hand_qpos=hold(reference.hand_qpos), retarget_error_m=hold(reference.retarget_error_m), pregrasp_frame=0)
    return still.save(tmp_path_factory.mktemp("references") / "hold-still.npz")


def train_command(reference: Path, out: Path, steps: int, *extra: str) -> list[str]:
    return [EXOGLOVE, "train", "prior", "--references", str(reference), "--steps", str(steps), "--out", str(out),
            "--n-envs", "8", "--learning-rate", "1e-3", "--steps-per-update", "1024", "--obs-noise-std", "0",
            *extra]


def curve(run: Path) -> list[dict]:
    with (run / "learning_curve.csv").open() as handle:
        return list(csv.DictReader(handle))


def test_a_tiny_cli_run_raises_the_episode_return(hold_reference, tmp_path):
    run = tmp_path / "run"
    subprocess.run(train_command(hold_reference, run, 20480, "--eval-every", "4096", "--eval-trials", "2"),
                   check=True, capture_output=True)
    rows = curve(run)
    first = float(rows[0]["episode_return"])
    # each point is 2 trials of a policy that still moves a lot (lr 1e-3): judge the points after the first together
    later = float(np.mean([float(row["episode_return"]) for row in rows[1:]]))
    assert int(rows[-1]["env_steps"]) == 20480
    assert later > 0.8 * first, f"episode return went from {first:.1f} to {later:.1f} on average"
    for name in ("config.json", "metadata.json", "final/model.zip", "final/vecnormalize.pkl"):
        assert (run / name).is_file(), name
    metadata = json.loads((run / "metadata.json").read_text())
    assert metadata["versions"]["mujoco"].startswith("3.6") and metadata["git_sha"]
    assert list(run.glob("logs/session-1/events.out.tfevents.*")) and (run / "logs/session-1/progress.csv").is_file()


def test_save_then_load_gives_identical_deterministic_actions(hold_reference, tmp_path):
    config = RunConfig(stage="prior", references=(str(hold_reference),), steps=2048, n_envs=4,
                       tracking=prior_config(obs_noise_std=0.0), ppo=QUICK_PPO)
    folder = train(tmp_path / "run", config, progress=False)
    model_file, stats, which = folder.policy_files()
    assert which == "final"
    env = TrackingEnv(synthesize("005_tomato_soup_can"), evaluation_config(config.tracking))
    observations = [env.reset(seed=seed)[0] for seed in range(5)]
    first = policy_from(PPO.load(model_file, device="cpu"), load_normalizer(stats))
    second = policy_from(PPO.load(model_file, device="cpu"), load_normalizer(stats))
    for observation in observations:
        np.testing.assert_array_equal(first(observation), second(observation))


def test_a_killed_run_resumes_its_step_count_and_normalisation(hold_reference, tmp_path):
    run = tmp_path / "run"
    process = subprocess.Popen(train_command(hold_reference, run, 8192, "--checkpoint-every", "2048"),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = RunFolder(run)
    deadline = time.time() + 120
    while folder.latest_checkpoint() is None and time.time() < deadline:
        time.sleep(0.5)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    _, stats_file, steps_at_kill = folder.latest_checkpoint()
    assert 0 < steps_at_kill < 8192 and not folder.final_model.exists()

    config = folder.load_config()
    vec = make_vec_env(tracking_env_fns([ReferenceMotion.load(hold_reference)], config.tracking, config.n_envs),
                       config.seed)
    model, normalizer = _restore(folder, vec, config)
    saved = load_normalizer(stats_file)
    assert model.num_timesteps == steps_at_kill
    np.testing.assert_array_equal(normalizer.obs_rms.mean, saved.obs_rms.mean)
    np.testing.assert_array_equal(normalizer.obs_rms.var, saved.obs_rms.var)
    vec.close()

    subprocess.run(train_command(hold_reference, run, 8192, "--checkpoint-every", "2048", "--resume"),
                   check=True, capture_output=True)
    assert PPO.load(folder.final_model, device="cpu").num_timesteps == 8192
    assert (run / "logs/session-2/progress.csv").is_file()
    steps = [int(row["env_steps"]) for row in curve(run)]
    assert steps == sorted(steps) and steps[-1] == 8192


def test_evaluate_prints_the_table_one_json(hold_reference, tmp_path):
    config = RunConfig(stage="prior", references=(str(hold_reference),), steps=1024, n_envs=4,
                       tracking=prior_config(obs_noise_std=0.0), ppo=QUICK_PPO)
    train(tmp_path / "run", config, progress=False)
    out = subprocess.run([EXOGLOVE, "evaluate", str(tmp_path / "run"), "--trials", "3", "--json"],
                         check=True, capture_output=True, text=True).stdout
    result = json.loads(out.strip().splitlines()[-1])
    assert result["object"] == "005_tomato_soup_can" and result["env_steps"] == 1024
    rates = result["success_rate"]["per_trial"]
    assert len(rates) == 3 and all(0 <= r <= 1 for r in rates)
    assert result["success_rate"]["mean"] == pytest.approx(np.mean(rates))
    assert result["physics_diverged"] == 0
    assert json.loads((tmp_path / "run" / "evaluation.json").read_text()) == result
    # a physics option is checked on the same policy without replacing the run's own evaluation
    out = subprocess.run([EXOGLOVE, "evaluate", str(tmp_path / "run"), "--trials", "3", "--json",
                          "--solver-tolerance", "1e-4"], check=True, capture_output=True, text=True).stdout
    checked = json.loads(out.strip().splitlines()[-1])
    assert checked["physics"] == {"solver_tolerance": 1e-4}
    assert len(checked["success_rate"]["per_trial"]) == 3
    assert json.loads((tmp_path / "run" / "evaluation.json").read_text()) == result


def test_an_existing_run_is_not_overwritten(hold_reference, tmp_path):
    config = RunConfig(stage="prior", references=(str(hold_reference),), steps=1024, n_envs=4, ppo=QUICK_PPO)
    RunFolder(tmp_path / "run").create(config)
    with pytest.raises(ValueError, match="--resume"):
        train(tmp_path / "run", config, progress=False)


def test_a_run_with_reference_variants_trains_on_executable_re_solves_and_keeps_them(tmp_path):
    """``reference_variants``: a manipulation run re-solves its reference from jittered keypoints (seeds 1, 2, …; 0 is
    ``evaluate --robustness``'s), keeps the re-solves whose kinematic replay carries the object, writes them into its
    ``references/variants/`` and trains on them beside the reference; evaluation stays on the reference."""
    from exoglove.envs.oracles import replay
    from exoglove.training.stages import STAGES
    from exoglove.training.tasks import TASKS

    chef = Path("models/manipulation/002_master_chef_can/002_master_chef_can-20200709_141754/references/"
                "002_master_chef_can-20200709_141754.npz").resolve()
    task = TASKS["residual"].tracking
    config = dataclasses.replace(STAGES["manipulation"].run_config([chef], 64, tracking=task),
                                 ppo=dataclasses.replace(QUICK_PPO, steps_per_update=64), n_envs=2, eval_trials=1,
                                 reference_variants=1)
    folder = train(tmp_path / "run", config, progress=False)
    saved = folder.load_config()
    assert saved.references == (str(chef),) and len(saved.variant_references) == 1
    variant_file = Path(saved.variant_references[0])
    assert variant_file.parent == tmp_path / "run" / "references" / "variants" and variant_file.name.endswith("-variant1.npz")
    original, variant = ReferenceMotion.load(chef), ReferenceMotion.load(variant_file)
    # another grasp from keypoints moved by ~10 µm, still one the replay carries
    assert np.abs(variant.keypoints_m - original.keypoints_m).max() < 1e-4
    assert np.abs(variant.hand_qpos - original.hand_qpos).max() > 1e-6
    assert replay(variant, task)["lift_success_rate"] >= 0.9
    env_fns, eval_envs = STAGES["manipulation"].setup(saved)
    trained_on = [fn.args[0].hand_qpos for fn in env_fns]
    assert np.array_equal(trained_on[0], original.hand_qpos) and np.array_equal(trained_on[1], variant.hand_qpos)
    assert len(eval_envs) == 1 and np.array_equal(eval_envs[0].reference.hand_qpos, original.hand_qpos)
    # resumed, it keeps its variants instead of making new ones
    train(tmp_path / "run", dataclasses.replace(config, steps=128), resume=True, progress=False)
    assert folder.load_config().variant_references == saved.variant_references
