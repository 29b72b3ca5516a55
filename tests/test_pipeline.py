"""`exoglove run` end to end on a tiny budget, its skip logic, the report in Chromium, bad input."""

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from cli_runner import EXOGLOVE

pytestmark = pytest.mark.slow  # runs the whole pipeline (tiny budgets) and a headless browser

TINY = {"name": "tiny", "manipulation_from_prior": False,  # from scratch here; the sweep test takes the prior path
        "prior_steps": 512, "manipulation_steps": 512, "glove_steps": 512, "transfer_steps": 512,
        "trials": 2, "n_envs": 4, "checkpoint_every": 512, "video_seconds": 0.5,
        "ppo": {"learning_rate": 3e-4, "steps_per_update": 256, "batch_size": 128},
        "glove_ppo": {"learning_rate": 3e-4, "steps_per_update": 256, "batch_size": 128}}


def write_config(folder: Path, **changes) -> Path:
    path = folder / "config.yaml"
    path.write_text(yaml.safe_dump({**TINY, **changes}))
    return path


def exoglove_run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([EXOGLOVE, "run", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("pipeline")
    out = folder / "run"
    result = exoglove_run("--config", str(write_config(folder)), "--out", str(out))
    assert result.returncode == 0, result.stderr[-3000:]
    return out


def test_every_artifact_is_written(tiny_run):
    results = json.loads((tiny_run / "results.json").read_text())
    tomato = results["objects"]["005_tomato_soup_can"]
    for condition in ("healthy", "impaired", "assisted"):
        rate = tomato["conditions"][condition]["success_rate"]
        assert len(rate["per_trial"]) == 2 and 0 <= rate["mean"] <= 1
        # the residual task has a feed-forward: the hand's floors add the hand at rest (no feed-forward)
        hand_floors = {"zero_action", "static"} | ({"no_feedforward"} if condition != "assisted" else set())
        assert set(tomato["conditions"][condition]["floors"]) == hand_floors
        assert tomato["conditions"][condition]["lift_success_rate"]["per_trial"]
    assert "glove_work_j" in tomato["conditions"]["assisted"]
    # a 512-step policy does not lift the can: every ratio is reported as not valid, with the reason
    assert tomato["recovery"]["valid"] is False and results["recovery"]["valid"] is False
    assert tomato["recovery"]["reason"] in results["recovery"]["reason"]
    stages = results["stages"]
    for stage in ("references", "prior", "impairment", "transfer/with-prior", "transfer/scratch",
                  "manipulation/005_tomato_soup_can", "glove/005_tomato_soup_can", "evaluation/005_tomato_soup_can"):
        assert stages[stage]["wall_clock_s"] >= 0, stage
    assert stages["prior"]["env_steps"] >= 512 and stages["glove/005_tomato_soup_can"]["env_steps"] >= 512
    for name in ("report.html", "report/learning_curves.png", "report/fig5_prior_transfer.png",
                 "report/fig6_pip_wrist.png", "report/fig7_accumulated_error.png", "report/healthy.webm",
                 "report/impaired.webm", "report/assisted.webm", "impairment/probe.json",
                 "prior/final/model.zip", "glove/005_tomato_soup_can/final/vecnormalize.pkl"):
        assert (tiny_run / name).is_file() and (tiny_run / name).stat().st_size > 0, name
    report = (tiny_run / "report.html").read_text()
    assert "Small budget" in report and "90.5%" in report and "93.8%" in report
    assert "not valid yet" in report and "zero-action floor" in report and "lift-phase success" in report
    # the demo's task is the method's (the residual task) and its glove the method's four-cable design
    assert "glove: contraction and extension on index + middle (40 / 40 N), thumb opposition (10 N) + thumb cmc extension (50 N)" in report
    config = json.loads((tiny_run / "manipulation/005_tomato_soup_can/config.json").read_text())
    assert config["tracking"]["action"]["feedforward"] == "cmc" and config["tracking"]["scene"]["mount"] == "positioner"
    assert config["init_from"] is None  # manipulation_from_prior: false (its own ppo: no task name)
    glove_tracking = json.loads((tiny_run / "glove/005_tomato_soup_can/config.json").read_text())["tracking"]
    assert glove_tracking["rewards"]["glove_effort_weight"] == -0.003
    assert glove_tracking["action"]["feedforward_cmc"]["strength"] == "healthy"  # the frozen hand plans with the healthy muscles
    # the synthetic grasp the package ships made executable is the one the run trains on, byte for byte
    from exoglove.references.synthetic import shipped_grasp
    power = shipped_grasp("005_tomato_soup_can")
    assert (tiny_run / "references" / power.name).read_bytes() == power.read_bytes()
    assert stages["references"]["fields"]["inputs"].startswith("synthetic, unseen precision grasp, shipped ")


def test_unchanged_stages_are_skipped(tiny_run):
    result = exoglove_run("--config", str(tiny_run.parent / "config.yaml"), "--out", str(tiny_run))
    assert result.returncode == 0, result.stderr[-2000:]
    stages = json.loads((tiny_run / "results.json").read_text())["stages"]
    assert all(stage["skipped"] for name, stage in stages.items() if name != "report"), stages


def test_a_damaged_stage_record_is_named_and_its_stage_runs_again(tiny_run):
    record = tiny_run / "impairment" / "stage.json"
    record.write_text(record.read_text()[:33])  # a kill while an older version wrote it
    result = exoglove_run("--config", str(tiny_run.parent / "config.yaml"), "--out", str(tiny_run))
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"{record}: damaged JSON" in result.stderr
    stages = json.loads((tiny_run / "results.json").read_text())["stages"]
    assert stages["impairment"]["skipped"] is False and stages["prior"]["skipped"] is True
    assert json.loads(record.read_text())["key"] == stages["impairment"]["key"]


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="Debian's chromium is not installed here (.ci/run installs it)")
def test_report_images_and_videos_load_in_headless_chromium(tiny_run):
    dom = subprocess.run(["chromium", "--headless=new", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=20000",
                          "--dump-dom", (tiny_run / "report.html").as_uri()], capture_output=True, text=True,
                         timeout=120).stdout
    element = re.search(r'<pre id="media-check"([^>]*)>(.*?)</pre>', dom)
    assert "hidden" in element.group(1)  # the check is for the test, not for the reader
    check = json.loads(element.group(2))
    assert check == {"images": 4, "images_loaded": 4, "videos": 3, "videos_loaded": 3}


@pytest.mark.parametrize("changes, args, message", [
    ({"objects": ["011_banana"]}, [], "valid objects are: 002_master_chef_can"),
    ({"references": "/nonexistent/dexycb"}, [], "reference folder /nonexistent/dexycb does not exist"),
    ({"impairment": "tired"}, [], "valid impairments are: healthy, sarcopenia"),
    ({"glove": {"contraction_force_limit_n": -5}}, [], "contraction_force_limit_n = -5"),
    ({"colour": "red"}, [], "colour: unknown key; valid keys here: name, task, objects"),
    ({"task": "lifting"}, [], "task: unknown task 'lifting'; give one of paper, residual, residual-perturbed"),
])
def test_bad_input_fails_before_any_stage(tmp_path, changes, args, message):
    out = tmp_path / "run"
    result = exoglove_run("--config", str(write_config(tmp_path, **changes)), "--out", str(out), *args)
    assert result.returncode == 2 and message in result.stderr, result.stderr
    assert not out.exists()


def test_an_output_folder_that_cannot_be_created_is_refused(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    result = exoglove_run("--config", str(write_config(tmp_path)), "--out", str(blocker / "run"))
    assert result.returncode == 2 and "is a file" in result.stderr


def test_a_training_stage_key_covers_its_whole_config_and_its_upstream(tmp_path):
    """The stale-results bug: the scratch transfer stage's key once left out ppo and n_envs."""
    import dataclasses

    from exoglove.pipeline import PRESETS, stage_run_config
    from exoglove.training.stages import STAGES
    from exoglove.references.synthetic import synthesize
    from exoglove.training.ppo import PPOConfig

    reference = synthesize("005_tomato_soup_can").save(tmp_path / "tomato.npz")
    config = PRESETS["demo"]
    run_key = STAGES["manipulation"].key
    scratch = stage_run_config(config, "manipulation", [reference], 512)
    key = run_key(scratch, None)
    assert run_key(stage_run_config(config, "manipulation", [reference], 512), None) == key
    changes = {
        "ppo": dataclasses.replace(config, ppo=PPOConfig(learning_rate=1e-3, steps_per_update=2048)),
        "n_envs": dataclasses.replace(config, n_envs=4),
        "tracking": dataclasses.replace(config, tracking=config.tracking.with_fields(success_threshold_m=0.01)),
        "eval_every": dataclasses.replace(config, eval_every=256),
    }
    for field, changed in changes.items():
        assert run_key(stage_run_config(changed, "manipulation", [reference], 512), None) != key, field
    assert run_key(dataclasses.replace(scratch, seed=1), None) != key
    assert run_key(scratch, "another-prior") != key
    moved = synthesize("005_tomato_soup_can").save(tmp_path / "elsewhere.npz")
    assert run_key(stage_run_config(config, "manipulation", [moved], 512), None) == key  # same file content, same key


def _plan(config: Path, out: Path) -> dict[str, dict]:
    result = exoglove_run("--config", str(config), "--out", str(out), "--plan", "--json")
    assert result.returncode == 0, result.stderr[-2000:]
    return {stage["name"]: stage for stage in json.loads(result.stdout)["stages"]}


def _running(plan: dict[str, dict]) -> set[str]:
    return {name for name, stage in plan.items() if stage["action"] == "run"}


TOMATO = "005_tomato_soup_can"
TRAINING = {"prior", "transfer/with-prior", "transfer/scratch", f"manipulation/{TOMATO}", f"glove/{TOMATO}"}
DOWNSTREAM = {f"evaluation/{TOMATO}", "report"}


@pytest.mark.parametrize("changes, expected, reason_stage, reason", [
    ({}, set(), None, None),
    ({"ppo": {**TINY["ppo"], "learning_rate": 1e-3}}, TRAINING | DOWNSTREAM, "transfer/scratch", "ppo.learning_rate"),
    ({"tracking": {"success_threshold_m": 0.02}}, TRAINING | DOWNSTREAM, "prior", "tracking.score.success_threshold_m"),
    ({"seed": 1}, TRAINING | DOWNSTREAM, "prior", "seed"),
    ({"glove": {"contraction_force_limit_n": 30}}, {"impairment", f"glove/{TOMATO}"} | DOWNSTREAM,
     f"glove/{TOMATO}", "glove.contraction_force_limit_n"),
    ({"impairment": "healthy"}, {"impairment", f"glove/{TOMATO}"} | DOWNSTREAM, f"glove/{TOMATO}", "impairment.everything"),
    ({"trials": 3}, DOWNSTREAM, f"evaluation/{TOMATO}", "trials"),
    ({"executable_grasps": False}, {"references"} | TRAINING | DOWNSTREAM, "references", "executable_grasps"),
    # no Fig. 5: neither its transfers nor (the manipulation from scratch) the prior, nor the unseen reference
    ({"transfer_steps": 0}, {"references", f"manipulation/{TOMATO}", f"glove/{TOMATO}"} | DOWNSTREAM, "references", "inputs"),
])
def test_plan_reruns_exactly_the_stages_a_change_reaches(tiny_run, tmp_path, changes, expected, reason_stage, reason):
    before = sorted((p, p.stat().st_mtime_ns) for p in tiny_run.rglob("*"))
    plan = _plan(write_config(tmp_path, **changes), tiny_run)
    assert _running(plan) == expected
    if reason_stage:
        assert reason in plan[reason_stage]["reason"], plan[reason_stage]
    assert sorted((p, p.stat().st_mtime_ns) for p in tiny_run.rglob("*")) == before  # a plan writes nothing


def _models_from(run: Path, folder: Path) -> Path:
    """A models folder like the repository's, made of a finished run's stage folders."""
    for stage in ("prior", "transfer/with-prior", "transfer/scratch", "manipulation/005_tomato_soup_can",
                  "glove/005_tomato_soup_can"):
        shutil.copytree(run / stage, folder / stage, ignore=shutil.ignore_patterns("checkpoints", "logs", "stage*"))
    return folder


def test_from_models_rebuilds_the_report_from_committed_run_folders_without_training(tiny_run, tmp_path):
    models = _models_from(tiny_run, tmp_path / "models")
    out = tmp_path / "from-models"
    config = write_config(tmp_path, objects=["005_tomato_soup_can", "002_master_chef_can"])
    result = exoglove_run("--config", str(config), "--from-models", str(models), "--out", str(out))
    assert result.returncode == 0, result.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    assert results["objects_without_models"] == ["002_master_chef_can"] and list(results["objects"]) == ["005_tomato_soup_can"]
    committed = json.loads((tiny_run / "glove" / "005_tomato_soup_can" / "conditions.json").read_text())
    assert results["objects"]["005_tomato_soup_can"]["conditions"] == committed["conditions"]  # evaluated again, same numbers
    assert results["recovery"] == json.loads((tiny_run / "results.json").read_text())["recovery"]
    stages = results["stages"]
    assert stages["glove/005_tomato_soup_can"]["env_steps"] >= 512 and stages["glove/005_tomato_soup_can"]["model"] == str(
        models / "glove" / "005_tomato_soup_can")
    assert not (out / "references").exists() and not (out / "prior" / "checkpoints").exists()  # nothing trained
    for name in ("report/fig5_prior_transfer.png", "report/fig7_accumulated_error.png", "report/assisted.webm"):
        assert (out / name).stat().st_size > 0, name
    report = (out / "report.html").read_text()
    assert "From committed models" in report and "left out: 002_master_chef_can" in report
    again = exoglove_run("--config", str(config), "--from-models", str(models), "--out", str(out))
    assert again.returncode == 0 and all(s["skipped"] for n, s in json.loads(
        (out / "results.json").read_text())["stages"].items() if n != "report")


def test_from_models_names_a_missing_reference_in_one_line(tiny_run, tmp_path):
    models = _models_from(tiny_run, tmp_path / "models")
    manipulation = models / "manipulation" / "005_tomato_soup_can" / "config.json"
    config = json.loads(manipulation.read_text())
    config["references"] = [str(tmp_path / "gone.npz")]
    manipulation.write_text(json.dumps(config))
    result = exoglove_run("--config", "paper", "--from-models", str(models), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and not (tmp_path / "out").exists()
    assert re.fullmatch(r"exoglove: .*manipulation/005_tomato_soup_can/config.json names .*gone.npz, which does not "
                        r"exist; a committed model carries its references in its references/ folder \(paths relative to "
                        r"the repository root: run from there\)\n", result.stderr)


def test_every_committed_model_carries_the_references_it_was_trained_on():
    """models/ reproduces on any machine without an import step: every reference a committed run names lies in
    that run's own references/ folder (the executable-grasp solve gives other grasps on other CPUs), beside a
    licence notice, and loads."""
    from exoglove.references.motion import ReferenceMotion
    from exoglove.training.runs import RunFolder

    root = Path(__file__).resolve().parents[1]
    folders = sorted(p.parent for p in (root / "models").rglob("config.json"))
    assert len(folders) >= 6
    for folder in folders:
        config = RunFolder(folder).load_config()
        assert config.references, folder
        for path in config.references:
            assert Path(path).parent == folder.relative_to(root) / "references", (folder, path)
            assert ReferenceMotion.load(root / path).name == Path(path).stem
        for path in config.variant_references:  # re-solves of a reference (reference_variants), trained on beside it
            assert Path(path).parent == folder.relative_to(root) / "references" / "variants", (folder, path)
            assert ReferenceMotion.load(root / path).name in {Path(p).stem for p in config.references}
        assert "CC BY-NC 4.0" in (folder / "references" / "NOTICE.md").read_text()


def test_the_plan_estimates_the_paper_runs_training_from_its_budgets_and_recordings(tmp_path, shared_data):
    """``--plan`` adds up the env steps of the stages it would run (per recording where a stage is per sequence) and
    says the hours at the measured rate: the paper run's 6 sequences of its three objects."""
    import dataclasses

    from exoglove.pipeline import load_config, run_job
    from exoglove.pipeline.run import PLANNED_ENV_STEPS_PER_S

    config = dataclasses.replace(load_config("paper"), references=str(shared_data))
    estimate = run_job(config, tmp_path / "paper", plan=True)["estimate"]
    sequences = 6  # chef can, sugar box, tomato can: two recordings each in subject 01
    expected = config.prior_steps + 2 * config.transfer_steps + sequences * (config.manipulation_steps + config.glove_steps)
    assert estimate["training_env_steps"] == expected
    assert estimate["hours"] >= round(expected / PLANNED_ENV_STEPS_PER_S / 3600, 1)
    assert not (tmp_path / "paper").exists()  # a plan writes nothing


def test_the_demo_leaves_fig5_out_and_a_budget_scale_keeps_it_out():
    from exoglove.pipeline import load_config

    demo = load_config("demo")
    assert demo.transfer_steps == 0 and not demo.runs_transfer and not demo.runs_prior and not demo.manipulation_from_prior
    assert demo.scaled(3.0).transfer_steps == 0 and load_config("paper").scaled(0.01).transfer_steps == 1_500
    assert load_config("paper").runs_prior and load_config("paper").runs_transfer


def test_the_paper_preset_runs_the_method_and_paper_faithful_the_papers_setup():
    """``--config paper`` runs the method that lifts (the residual task under perturbation, its glove) on the
    paper's objects with budgets a 2-core machine finishes; ``--config paper-faithful`` is the paper's set-up,
    whatever the fast path adds: its three objects at 26M env
    steps per stage, TCDM's learner, plain muscle excitations with the human's keypoints, the paper's
    reward, no curriculum, MyoSuite's arm mount (its reach widened for the searched grasps) and contacts,
    sarcopenia, and the three-cable glove."""
    from exoglove.pipeline import load_config
    from exoglove.sim.glove import GLOVE_ACTUATORS, glove_actuators
    from exoglove.sim.scene import build_scene
    from exoglove.training.ppo import PPOConfig

    from exoglove.training.tasks import TASKS

    method = load_config("paper")
    assert method.task == "residual-robust" and method.tracking == TASKS["residual-robust"].tracking
    assert method.ppo == TASKS["residual-robust"].settings.ppo and method.glove == TASKS["residual-robust"].glove.glove
    assert method.reference_variants == TASKS["residual-robust"].settings.reference_variants == 6
    assert method.glove_hand_cmc_strength == TASKS["residual-robust"].glove.hand_cmc_strength == "healthy"
    assert method.grasp_search and method.objects == ("002_master_chef_can", "004_sugar_box", "005_tomato_soup_can")
    assert method.manipulation_steps <= 1_000_000 and method.trials == 30
    config = load_config("paper-faithful")
    assert config.task == "paper" and config.objects == method.objects
    assert config.manipulation_steps == config.glove_steps == config.prior_steps == 26_000_000 and config.trials == 30
    assert config.ppo == PPOConfig() and config.ppo.learning_rate == 1e-5
    task = config.tracking
    assert (task.action.feedforward, task.action.muscle_action, task.rewards.demo_targets, task.episode.start) == ("none", "raw", "human", "first_frame")
    assert (task.scene.mount, task.scene.contact, task.scene.collision) == ("actuated", "myodm", "mujoco")
    # the one documented departure: the references' grasps are searched (docs/guide.md, "Automatic grasp search"),
    # solved for the mount's actuator ranges (myodm's ARTz ±0.1 m cannot lift the objects 18–27 cm)
    assert config.executable_grasps and config.grasp_search and config.grasp_settings is None
    assert task.scene.mount_reach == "actuators"
    assert task.curriculum.object_assist == 0.0 and task.curriculum.final_terminate_object_error_m is None
    rewards = task.rewards
    assert not rewards.object_reward_needs_contact and not rewards.lift_bonus_needs_lift_off
    assert rewards.contact_bonus_weight == 0.0 and rewards.lift_bonus_weight == 1.0 and rewards.glove_effort_weight == 0.0
    assert config.impairment == "sarcopenia"
    assert glove_actuators(config.glove) == GLOVE_ACTUATORS and config.glove.fingers == ("index", "middle")
    model = build_scene(None, None, config.glove)
    assert sum(model.actuator(i).name.startswith("glove_") for i in range(model.nu)) == 3
