"""Named tasks (``exoglove.training.tasks``): the method as one name, flags laid over it field by field."""

import dataclasses
import typing

import pytest

from exoglove.tasks.config import TrackingConfig
from exoglove.training.runs import TrainingSettings
from exoglove.training.stages import STAGES
from exoglove.training.tasks import TASKS, TaskName, overlay, task_run_settings


def test_every_named_task_is_registered_once_and_the_residual_is_the_method_that_lifts():
    assert set(typing.get_args(TaskName)) == set(TASKS)
    residual = TASKS["residual"].tracking
    assert (residual.action.feedforward, residual.scene.mount, residual.scene.contact, residual.scene.mount_reach) == ("cmc", "positioner", "grip", "actuators")
    assert (residual.action.arm_offset_scale, residual.rewards.demo_targets, residual.curriculum.object_assist) == (0.02, "reference_hand", 1.0)
    assert TASKS["residual"].settings.ppo.learning_rate == 3e-4 and TASKS["residual"].settings.ppo.log_std_init == -2.0
    assert TASKS["paper"].tracking == STAGES["manipulation"].tracking() and TASKS["paper"].tracking.action.feedforward == "none"


def test_flags_beside_a_task_change_only_their_fields():
    default_tracking, default_settings = STAGES["manipulation"].tracking(), STAGES["manipulation"].settings
    # no flag: the task as registered
    assert task_run_settings("residual", default_tracking, default_settings) == (TASKS["residual"].tracking, TASKS["residual"].settings)
    # one nested flag each: that field changes, the task's other values (nested ones too) stay
    given = default_tracking.with_fields(curriculum=dataclasses.replace(default_tracking.curriculum, duration_steps=150_000),
                                obs_noise_std=0.03)
    settings = dataclasses.replace(default_settings, ppo=dataclasses.replace(default_settings.ppo, n_epochs=10))
    tracking, training = task_run_settings("residual", given, settings)
    assert tracking.curriculum.duration_steps == 150_000 and tracking.curriculum.object_assist == 1.0
    assert tracking.observation.obs_noise_std == 0.03 and tracking.action.feedforward == "cmc" and tracking.scene.mount == "positioner"
    assert training.ppo.n_epochs == 10 and training.ppo.learning_rate == 3e-4 and training.eval_every == 100_000
    assert overlay(TrainingSettings(seed=3), TrainingSettings(), TrainingSettings()).seed == 3
    assert overlay(TrackingConfig(), TrackingConfig().with_fields(frame_skip=5), TrackingConfig()).action.frame_skip == 5


def test_a_typed_flag_overrides_the_task_even_at_the_commands_default(tmp_path):
    """``--task residual-robust --object-assist 0``: 0 is the plain command's default, and the flag must still take
    the task's assist (1.0) away; a flag not typed leaves the task's value (session 19: it did not)."""
    from pathlib import Path

    import tyro

    from exoglove import cli
    from exoglove.cli.typed import TYPED_FIELDS, typed_fields

    assert {"object_assist", "seed", "hold_last_frame", "no_hold_last_frame"} <= typed_fields(
        ["train", "--object-assist", "0", "--seed=3", "--no-hold-last-frame"])
    reference = Path(__file__).resolve().parents[1] / "src/exoglove/data/005_tomato_soup_can-synthetic-power.npz"

    def resolve(*flags):
        args = ["train", "manipulation", "--task", "residual-robust", "--references", str(reference), "--steps", "1000", "--out",
                str(tmp_path / "run"), *flags]
        token = TYPED_FIELDS.set(typed_fields(args))  # what exoglove.cli.main does
        try:
            return tyro.cli(cli.Command, args=args, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes)).command.run_config()
        finally:
            TYPED_FIELDS.reset(token)

    assert STAGES["manipulation"].tracking().curriculum.object_assist == 0.0
    assert resolve().tracking.curriculum.object_assist == TASKS["residual-robust"].tracking.curriculum.object_assist == 1.0
    assert STAGES["manipulation"].tracking().scene.mount == "actuated" != TASKS["residual-robust"].tracking.scene.mount
    typed = resolve("--object-assist", "0", "--mount", "actuated")  # both the command's defaults, neither the task's
    assert typed.tracking.curriculum.object_assist == 0.0 and typed.tracking.scene.mount == "actuated"
    assert typed.tracking.action == TASKS["residual-robust"].tracking.action  # nothing else of the command's defaults


@pytest.mark.parametrize("folder, task, flags", [
    ("manipulation-single-grasp/002_master_chef_can/002_master_chef_can-20200709_141754", "residual-perturbed", []),
    # fine-tuned from it on its reference and three re-solves (the assist withdrawn at once), then on six
    ("manipulation-three-re-solves/002_master_chef_can/002_master_chef_can-20200709_141754", "residual-robust",
     ["--duration-steps", "1", "--eval-every", "50000", "--reference-variants", "3"]),
    ("manipulation/002_master_chef_can/002_master_chef_can-20200709_141754", "residual-robust",
     ["--duration-steps", "1", "--eval-every", "50000"]),
    # trained before the task's lr became 3e-4 (session 16)
    ("manipulation-nominal/005_tomato_soup_can", "residual", ["--learning-rate", "1e-4"]),
    ("manipulation-single-grasp/005_tomato_soup_can/005_tomato_soup_can-20200709_142853", "residual-perturbed",
     ["--duration-steps", "1", "--learning-rate", "1e-4"]),
    # fine-tuned from it on its reference and three re-solves (session 16), then on six (session 18)
    ("manipulation-three-re-solves/005_tomato_soup_can/005_tomato_soup_can-20200709_142853", "residual-robust",
     ["--duration-steps", "1", "--eval-every", "50000", "--reference-variants", "3"]),
    ("manipulation/005_tomato_soup_can/005_tomato_soup_can-20200709_142853", "residual-robust",
     ["--duration-steps", "1", "--eval-every", "50000"]),
])
def test_a_named_task_alone_reproduces_the_committed_policys_config(tmp_path, folder, task, flags):
    """``exoglove train manipulation --task NAME --references FILE`` with no other flag (the chef can) or only the
    flags that changed since (the tomato can's lr; the perturbed fine-tune: its assist withdrawn at once) resolves to
    the run config the committed policy was trained with (its task, learner and intervals)."""
    import json
    from pathlib import Path

    import tyro

    from exoglove import cli
    from exoglove.training.runs import RunConfig

    root = Path(__file__).resolve().parents[1]
    committed = RunConfig.from_dict(json.loads((root / "models" / folder / "config.json").read_text()))
    args = ["train", "manipulation", "--task", task, "--references", str(root / committed.references[0]),
            "--steps", str(committed.steps), "--out", str(tmp_path / "run"), *flags]
    resolved = tyro.cli(cli.Command, args=args, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes)).command.run_config()
    assert resolved.task == committed.task == task
    assert resolved.tracking == committed.tracking and resolved.settings() == committed.settings()


def test_the_hand_runs_task_alone_reproduces_the_committed_tomato_gloves_config(tmp_path):
    """``exoglove train glove --hand RUN --steps N`` with no other flag takes the glove design, effort term,
    learner and the hand's CMC planning (with the healthy muscles) of the hand run's named task: the run config the
    committed tomato-can glove was trained with."""
    import json
    from pathlib import Path

    import tyro

    from exoglove import cli
    from exoglove.training.runs import RunConfig

    root = Path(__file__).resolve().parents[1]
    glove = root / "models/glove/005_tomato_soup_can/005_tomato_soup_can-20200709_142853"
    committed = RunConfig.from_dict(json.loads((glove / "config.json").read_text()))
    args = ["train", "glove", "--hand", str(root / committed.hand_run), "--steps", str(committed.steps), "--out", str(tmp_path / "glove")]
    parse = lambda args: tyro.cli(cli.Command, args=args, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes)).command.run_config()
    resolved = parse(args)
    assert resolved.tracking.action.feedforward_cmc.strength == "healthy"
    assert parse(args + ["--hand-cmc-strength", "scene"]).tracking.action.feedforward_cmc.strength == "scene"
    assert resolved.glove == committed.glove and resolved.glove.extra_cables == ("thumb_cmc_extension",)
    assert resolved.tracking == committed.tracking and resolved.tracking.rewards.glove_effort_weight == -0.003
    assert resolved.settings() == committed.settings() and resolved.impairment == committed.impairment
    # a flag changes its one field; a hand run without a task gets the paper's glove
    args += ["--glove-effort-weight", "-0.01"]
    changed = parse(args)
    assert changed.tracking.rewards.glove_effort_weight == -0.01 and changed.glove == committed.glove
    from exoglove.training.tasks import GloveTask, glove_run_settings
    assert glove_run_settings(None, GloveTask()) == GloveTask() and GloveTask().glove.extra_cables == ()


def test_the_perturbed_residual_task_draws_each_episodes_mass_and_friction_and_evaluation_runs_the_nominal_scene():
    import numpy as np

    from exoglove.envs.tracking import TrackingEnv
    from exoglove.envs.trials import evaluation_config
    from exoglove.references.synthetic import synthesize
    from exoglove.tasks.config import task_scene

    task = TASKS["residual-perturbed"].tracking
    assert task.episode.physics_perturbation == 0.2 and task.observation.obs_noise_std == 0.03
    from exoglove.references.grasp_config import GraspSearchConfig
    assert task.episode.physics_perturbation == GraspSearchConfig().mass_change == GraspSearchConfig().friction_change
    assert task.with_fields(physics_perturbation=0.0, obs_noise_std=0.0) == TASKS["residual"].tracking
    reference = synthesize("005_tomato_soup_can")
    shared = task_scene(reference.object_name, task)
    nominal_mass, nominal_friction = shared.body_mass.copy(), shared.geom_friction.copy()
    env = TrackingEnv(reference, task)
    body = env.model.body(reference.object_name).id
    masses, frictions = [], []
    for seed in range(12):
        env.reset(seed=seed)
        masses.append(env.model.body_mass[body] / nominal_mass[body])
        frictions.append(env.model.geom_friction[0, 0] / nominal_friction[0, 0])
    assert 0.8 <= min(masses) < 0.95 and 1.05 < max(masses) <= 1.2 and 0.8 <= min(frictions) < 0.95 and 1.05 < max(frictions) <= 1.2
    env.reset(seed=3)
    again = env.model.body_mass[body]
    env.reset(seed=3)
    assert env.model.body_mass[body] == again  # the same seed draws the same physics
    # the shared scene every other environment builds from is never changed
    assert np.array_equal(shared.body_mass, nominal_mass) and np.array_equal(shared.geom_friction, nominal_friction)
    assert evaluation_config(task).episode.physics_perturbation == 0.0 and TrackingEnv(reference, evaluation_config(task)).model is shared


def test_the_bench_train_command_offers_every_benchmark_task():
    import typing

    from exoglove import cli
    from exoglove.training.speed import BENCH_TASKS

    assert typing.get_args(typing.get_type_hints(cli.BenchTrain)["task"]) == BENCH_TASKS


def test_train_prior_with_a_task_is_the_paper_pipelines_prior_stage(tmp_path):
    """``exoglove train prior --task residual-perturbed`` trains what ``exoglove run --config paper``'s prior stage
    trains: the task's tracking with the prior's R_demo, random phases and noise, and the task's learner."""
    from pathlib import Path

    import tyro

    from exoglove import cli
    from exoglove.pipeline import load_config
    from exoglove.pipeline.stages import stage_run_config

    root = Path(__file__).resolve().parents[1]
    reference = root / "models/manipulation/005_tomato_soup_can/005_tomato_soup_can-20200709_142853/references/005_tomato_soup_can-20200709_142853.npz"
    args = ["train", "prior", "--task", "residual-perturbed", "--references", str(reference), "--steps", "1000",
            "--out", str(tmp_path / "prior")]
    resolved = tyro.cli(cli.Command, args=args, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes)).command.run_config()
    pipeline = stage_run_config(load_config("paper"), "prior", [reference], 1000)
    assert resolved.tracking == pipeline.tracking
    assert (resolved.tracking.mode, resolved.tracking.action.feedforward, resolved.tracking.episode.start) == ("prior", "cmc", "random_phase")
    assert resolved.tracking.episode.physics_perturbation == 0.2 and resolved.ppo == pipeline.ppo == TASKS["residual-perturbed"].settings.ppo
    # a flag beside the task changes its one field
    flagged = tyro.cli(cli.Command, args=args + ["--obs-noise-std", "0.05"],
                       config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes)).command.run_config()
    assert flagged.tracking == pipeline.tracking.with_fields(obs_noise_std=0.05)


def test_the_task_is_composed_of_parts_set_by_field_name_and_a_flat_config_of_before_them_loads():
    from exoglove.config import from_dict, to_dict
    from exoglove.errors import UserError

    config = TrackingConfig().with_fields(mode="prior", mount="positioner", feedforward="cmc", demo_targets="reference_hand",
                                          demo_weight=2.0, success_threshold_m=0.01, object_assist=1.0, episode_steps=7)
    assert (config.mode, config.scene.mount, config.action.feedforward, config.rewards.demo_targets) == \
        ("prior", "positioner", "cmc", "reference_hand")
    assert (config.rewards.demo_weight, config.score.success_threshold_m, config.curriculum.object_assist,
            config.episode.episode_steps) == (2.0, 0.01, 1.0, 7)
    assert config.action.frame_skip == TrackingConfig().action.frame_skip  # the parts' other fields stay
    # the run configs written before the parts (every field at the top level) read into them
    flat = {"mode": "prior", "mount": "positioner", "feedforward": "cmc", "demo_targets": "reference_hand",
            "rewards": {"demo_weight": 2.0}, "success_threshold_m": 0.01, "curriculum": {"object_assist": 1.0},
            "episode_steps": 7}
    assert from_dict(TrackingConfig, flat) == config == from_dict(TrackingConfig, to_dict(config))
    with pytest.raises(UserError, match="TrackingConfig has no field 'mounts'"):
        TrackingConfig().with_fields(mounts="positioner")
    with pytest.raises(UserError, match="tracking.scene.mount: 'wall' is not valid"):
        from_dict(TrackingConfig, {"mount": "wall"}, "tracking")
