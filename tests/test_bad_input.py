"""Bad input and interrupted writes: one clear line and exit 2, nothing left behind, nothing that
blocks a retry; damaged checkpoints and stage records are recovered from."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3 import PPO

from cli_runner import exoglove
from exoglove.references.synthetic import synthesize

TINY_TRAIN = ("--n-envs", "4", "--steps-per-update", "256", "--batch-size", "128", "--checkpoint-every", "256")


def assert_user_error(result: subprocess.CompletedProcess, *fragments: str) -> None:
    """Exit 2, one line on stderr naming the problem, no traceback."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2, result.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("exoglove: error: "), result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.fixture(scope="module")
def tomato(tmp_path_factory) -> Path:
    return synthesize("005_tomato_soup_can").save(tmp_path_factory.mktemp("refs") / "tomato.npz")


@pytest.fixture(scope="module")
def damaged_npz(tmp_path_factory, tomato) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("damaged")
    empty, half = folder / "empty.npz", folder / "half.npz"
    empty.write_bytes(b"")
    data = tomato.read_bytes()
    half.write_bytes(data[: len(data) // 2])
    return {"empty": empty, "half": half}


@pytest.fixture(scope="module")
def trained(tmp_path_factory, tomato) -> Path:
    """A finished 512-step manipulation run with checkpoints at 256 and 512 steps."""
    out = tmp_path_factory.mktemp("trained") / "run"
    result = exoglove("train", "manipulation", "--references", tomato, "--steps", "512", "--out", out, *TINY_TRAIN)
    assert result.returncode == 0, result.stderr[-2000:]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("which", ["empty", "half"])
def test_an_invalid_npz_is_named_on_import_and_in_training(tmp_path, damaged_npz, which):
    path = damaged_npz[which]
    assert_user_error(exoglove("reference", "import", path, "--out", tmp_path / "refs"), f"{path}: not a valid npz")
    assert_user_error(exoglove("train", "manipulation", "--references", path, "--steps", "256",
                               "--out", tmp_path / "run", *TINY_TRAIN), f"{path}: not a valid npz")
    assert not (tmp_path / "refs").exists() and not (tmp_path / "run").exists()


@pytest.mark.parametrize("steps", ["0", "-5"])
def test_a_step_budget_below_one_is_refused(tmp_path, tomato, steps):
    assert_user_error(exoglove("train", "manipulation", "--references", tomato, "--steps", steps,
                               "--out", tmp_path / "run", *TINY_TRAIN), f"steps must be >= 1, got {steps}")
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_budgets_are_rounded_up_to_whole_updates_and_the_trained_number_recorded(tmp_path, tomato):
    out = tmp_path / "run"
    result = exoglove("train", "manipulation", "--references", tomato, "--steps", "300", "--out", out, *TINY_TRAIN)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "trained to 512 steps" in result.stdout
    assert json.loads((out / "config.json").read_text())["steps"] == 512
    assert PPO.load(out / "final" / "model.zip", device="cpu").num_timesteps == 512


@pytest.mark.slow
def test_an_invalid_reference_leaves_nothing_and_the_retry_works(tmp_path, tomato):
    arrays = dict(np.load(tomato))
    arrays["keypoints_m"] = arrays["keypoints_m"].copy()
    arrays["keypoints_m"][3, 0, 0] = np.nan
    bad = tmp_path / "nan.npz"
    np.savez(bad, **arrays)
    out = tmp_path / "run"
    assert_user_error(exoglove("train", "manipulation", "--references", bad, "--steps", "256", "--out", out,
                               *TINY_TRAIN), "nan.npz", "keypoints_m")
    assert not out.exists()
    retry = exoglove("train", "manipulation", "--references", tomato, "--steps", "256", "--out", out, *TINY_TRAIN)
    assert retry.returncode == 0, retry.stderr[-2000:]


@pytest.mark.parametrize("values, fragment", [
    ({"ppo": {"learning_rate": "fast"}}, "ppo.learning_rate: 'fast' is not valid; expected float"),
    ({"glove": {"bogus": 1}}, "glove.bogus: unknown key"),
    ({"glove": 5}, "glove: expected a mapping of GloveConfig fields"),
    ({"trials": "many"}, "trials: 'many' is not valid; expected int"),
    ({"manipulation_steps": -100}, "manipulation_steps must be >= 1, got -100"),
    ({"trials": 0}, "trials must be >= 1, got 0"),
    ({"ppo": {"learning_rate": -1.0}}, "learning_rate must be > 0"),
    ({"tracking": {"success_threshold": 0.01}}, "tracking.success_threshold: unknown key"),
    ({"tracking": {"success_threshold_m": "near"}}, "tracking.score.success_threshold_m: 'near' is not valid"),
])
def test_bad_pipeline_config_fields_are_named_before_anything_is_written(tmp_path, values, fragment):
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump(values))
    out = tmp_path / "run"
    assert_user_error(exoglove("run", "--config", config, "--out", out), str(config), fragment)
    assert not out.exists()


@pytest.mark.parametrize("values, fragment", [
    ({"grasp_settings": "checked", "tracking": {"mount_reach": "model"}},
     "grasp_settings checked: common solves grasps for mount_reach 'actuators' but tracking.scene.mount_reach is 'model'"),
    ({"grasp_settings": "no-such-table"}, "--grasp-settings: 'no-such-table' is neither 'checked' nor a JSON file"),
    ({"grasp_settings": "checked", "executable_grasps": False}, "grasp_settings needs executable_grasps: true"),
    ({"task": "paper", "grasp_search": True},  # the paper's task keeps myodm's reach
     "grasp_search solves grasps for mount_reach 'actuators' but tracking.scene.mount_reach is 'model'"),
    ({"grasp_search": True, "grasp_settings": "checked", "tracking": {"mount_reach": "actuators"}},
     "grasp_search needs executable_grasps: true and no grasp_settings"),
])
def test_grasp_settings_that_do_not_fit_the_task_are_refused_before_anything_is_written(tmp_path, values, fragment):
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump(values))
    out = tmp_path / "run"
    assert_user_error(exoglove("run", "--config", config, "--out", out), fragment)
    assert not out.exists()


@pytest.mark.slow
def test_unwritable_output_folders_are_refused_for_every_command(tomato):
    target = Path("/proc/exoglove-test")
    for args in (("run", "--out", target), ("reference", "import", tomato, "--out", target),
                 ("train", "manipulation", "--references", tomato, "--steps", "256", "--out", target, *TINY_TRAIN)):
        assert_user_error(exoglove(*args), f"--out {target} is not writable")
    assert not target.exists()


@pytest.mark.slow
@pytest.mark.parametrize("trials", ["0", "-3"])
def test_evaluate_refuses_fewer_than_one_trial(trained, trials):
    assert_user_error(exoglove("evaluate", trained, "--trials", trials), f"--trials must be >= 1, got {trials}")


@pytest.mark.slow
def test_evaluate_names_its_policy_and_refuses_an_unfinished_run(trained, tmp_path):
    result = json.loads(exoglove("evaluate", trained, "--trials", "1", "--json").stdout)
    assert result["model"] == "final" and result["env_steps"] == 512
    unfinished = tmp_path / "unfinished"
    shutil.copytree(trained, unfinished)
    (unfinished / "final" / "model.zip").unlink()
    assert_user_error(exoglove("evaluate", unfinished, "--trials", "1"), "has no final policy",
                      "--model latest evaluates its checkpoint at 512 steps")
    latest = json.loads(exoglove("evaluate", unfinished, "--trials", "1", "--model", "latest", "--json").stdout)
    assert latest["model"] == "checkpoint 512"
    older = unfinished / "checkpoints" / "ckpt_256_steps.zip"
    at_256 = json.loads(exoglove("evaluate", unfinished, "--trials", "1", "--model", older, "--json").stdout)
    assert at_256["model"] == "checkpoint 256" and at_256["env_steps"] == 256


@pytest.mark.slow
def test_evaluate_robustness_scores_every_perturbation_at_both_thresholds(trained):
    """``evaluate --robustness``: the object's mass and the friction ±20%, observation noise and the reference
    re-imported from jittered keypoints, each with the trials' rates at 2.5 cm and 1 cm; robustness.json
    beside evaluation.json, which it leaves alone."""
    from exoglove.evaluation.robustness import PERTURBATIONS

    before = (trained / "evaluation.json").read_bytes() if (trained / "evaluation.json").exists() else None
    result = json.loads(exoglove("evaluate", trained, "--trials", "1", "--robustness", "--json").stdout)
    [reference] = result["references"]
    assert list(reference["perturbations"]) == list(PERTURBATIONS) and result["trials"] == 1
    for rates in reference["perturbations"].values():
        assert 0.0 <= rates["success_rate_1cm"]["mean"] <= rates["success_rate"]["mean"] <= 1.0
    assert json.loads((trained / "robustness.json").read_text()) == result
    assert ((trained / "evaluation.json").read_bytes() if before is not None else None) == before
    assert_user_error(exoglove("evaluate", trained, "--robustness", "--conditions", "healthy"), "--robustness", "--conditions")


@pytest.mark.slow
def test_resume_skips_a_truncated_newest_checkpoint(trained, tmp_path, tomato):
    run = tmp_path / "run"
    shutil.copytree(trained, run)
    newest = run / "checkpoints" / "ckpt_512_steps.zip"
    newest.write_bytes(newest.read_bytes()[:1000])  # a kill during the save
    result = exoglove("train", "manipulation", "--references", tomato, "--steps", "768", "--out", run, "--resume",
                      *TINY_TRAIN)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "checkpoint at 512 steps is damaged" in result.stderr and "trained to 768 steps" in result.stdout
    assert PPO.load(run / "final" / "model.zip", device="cpu").num_timesteps == 768


def test_checkpoints_are_written_atomically_with_the_umask_permissions(trained):
    files = list((trained / "checkpoints").iterdir()) + [trained / "config.json"]
    assert not [f for f in files if f.name.endswith(".part")]
    mask = os.umask(0)
    os.umask(mask)
    for path in files:
        assert path.stat().st_mode & 0o777 == 0o666 & ~mask, path


def test_imported_references_get_the_umask_permissions(tmp_path, tomato):
    result = exoglove("reference", "import", tomato, "--out", tmp_path / "refs", "--no-executable")
    assert result.returncode == 0, result.stderr[-2000:]
    mask = os.umask(0)
    os.umask(mask)
    [written] = (tmp_path / "refs").glob("*.npz")
    assert written.stat().st_mode & 0o777 == 0o666 & ~mask


@pytest.mark.slow
def test_a_folder_import_skips_objects_without_a_model_and_strict_refuses(tmp_path, paper_sequences, shared_data):
    folder = tmp_path / "recordings"
    folder.mkdir()
    banana = next(shared_data.glob("ycb-011_banana-*.npz"))
    for source in (paper_sequences[4], banana):
        (folder / source.name).symlink_to(source)
    result = exoglove("reference", "import", folder, "--out", tmp_path / "refs", "--json", "--no-executable")
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"{folder / banana.name}: skipped: no simulation model for 011_banana; catalogued: " in result.stderr
    assert len(result.stdout.splitlines()) == 1 and len(list((tmp_path / "refs").glob("*.npz"))) == 1
    assert_user_error(exoglove("reference", "import", folder, "--out", tmp_path / "strict", "--strict"),
                      "no simulation model for 011_banana", "--strict")
    assert not (tmp_path / "strict").exists()


@pytest.mark.slow
def test_a_run_committed_without_checkpoints_resumes_from_its_final_policy(trained, tmp_path, tomato):
    run = tmp_path / "model"
    shutil.copytree(trained, run)
    shutil.rmtree(run / "checkpoints")  # what models/ keeps: final/, config, metadata, learning curve
    result = exoglove("train", "manipulation", "--references", tomato, "--steps", "768", "--out", run, "--resume",
                      *TINY_TRAIN)
    assert result.returncode == 0, result.stderr[-2000:]
    assert PPO.load(run / "final" / "model.zip", device="cpu").num_timesteps == 768


@pytest.mark.slow
def test_training_accepts_a_recording_wherever_a_reference_is_taken(tmp_path, paper_sequences):
    """`exoglove run --references` takes DexYCB files; so does `exoglove train` (imported into --out)."""
    [recording] = [p for p in paper_sequences if "142853" in p.name]
    out = tmp_path / "run"
    result = exoglove("train", "manipulation", "--references", recording, "--steps", "256", "--out", out, *TINY_TRAIN)
    assert result.returncode == 0, result.stderr[-2000:]
    [reference] = json.loads((out / "config.json").read_text())["references"]
    assert Path(reference) == (out / "references" / "005_tomato_soup_can-20200709_142853.npz").resolve()
    missing_prior = exoglove("train", "manipulation", "--references", recording, "--steps", "256",
                             "--out", tmp_path / "other", "--init-from", tmp_path / "no-prior", *TINY_TRAIN)
    assert_user_error(missing_prior, "no-prior")
    assert not (tmp_path / "other").exists()  # refused before the recording was imported


@pytest.mark.parametrize("flags, fragments", [
    (["--no-executable", "--approach-lift-clearance-m", "0.03"], ["need --executable"]),
    (["--workers", "0"], ["--workers must be >= 1"]),
    (["--max-checked", "0"], ["--max-checked must be >= 1"]),
    (["--mass-change", "1.5"], ["--mass-change must be in [0, 1)", "1.5"]),
    (["--executable", "--approach-lift-clearance-m", "0.5"], ["--approach-lift-clearance-m", "(0.001, 0.1)", "0.5"]),
    (["--executable", "--approach-lift-smoothing-frames", "0"], ["--approach-lift-smoothing-frames", "> 0"]),
    (["--executable", "--pregrasp-blend-frames", "-1"], ["--pregrasp-blend-frames", ">= 0", "-1"]),
    (["--grasp-settings", "no-such-table"], ["--grasp-settings", "'no-such-table'", "'checked'"]),
    (["--grasp-settings", "checked", "--mount-reach", "model", "--squeeze-m", "0.002"],
     ["--squeeze-m is set by the grasp settings checked-grasps.json"]),
])
def test_bad_executable_grasp_settings_are_refused_before_anything_is_written(tmp_path, paper_sequences, flags, fragments):
    out = tmp_path / "refs"
    assert_user_error(exoglove("reference", "import", paper_sequences[0], "--out", out, *flags), *fragments)
    assert not out.exists() or not any(out.iterdir())


def test_a_solver_tolerance_outside_its_range_is_refused_in_one_line(tomato):
    assert_user_error(exoglove("reference", "check", tomato, "--solver-tolerance", "2"), "--solver-tolerance", "(0, 1)")


@pytest.mark.parametrize("table, fragments", [
    ({"sequences": {"005_tomato_soup_can-20200709_142853": {"squeze_m": 0.001}}},
     ["settings.json", "sequences.005_tomato_soup_can-20200709_142853.squeze_m", "unknown key", "squeeze_m"]),
    ({"common": {"pregrasp_blend_frames": "many"}}, ["settings.json", "common.pregrasp_blend_frames", "'many'"]),
    ({"common": {"approach_lift_clearance_m": 0.5}}, ["settings.json", "--approach-lift-clearance-m", "0.5"]),
    ({"sequence": {}}, ["settings.json", "sequence: unknown key", "common, sequences"]),
    ([1, 2], ["settings.json", "expected an object"]),
    ({"sequences": {"tomato-20200709_142853": {}}}, ["settings.json", "sequences.tomato-20200709_142853", "not a reference name"]),
    ({"common": {"grasp_start_lifts_m": []}}, ["settings.json", "common", "--grasp-start-lifts-m", "at least one"]),
])
def test_a_bad_grasp_settings_file_is_named_before_anything_is_written(tmp_path, paper_sequences, table, fragments):
    settings, out = tmp_path / "settings.json", tmp_path / "refs"
    settings.write_text(json.dumps(table))
    result = exoglove("reference", "import", paper_sequences[0], "--out", out, "--grasp-settings", settings)
    assert_user_error(result, *fragments)
    assert not out.exists()  # the settings are read before the output folder is made
