"""The stage registry: its keys cover every field of a run config, and the CLI, the pipeline and the
trainer take each stage's task, learner and environments from it."""

import dataclasses
import typing
from pathlib import Path

import pytest
import tyro

from exoglove import cli
from exoglove.config import from_dict
from exoglove.errors import UserError
from exoglove.pipeline import PRESETS, stage_run_config
from exoglove.references.synthetic import synthesize
from exoglove.tasks.config import PRIOR_TASK, TrackingConfig, prior_config
from exoglove.training.runs import RunConfig, TrainingSettings
from exoglove.training.stages import STAGES


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return synthesize("005_tomato_soup_can").save(tmp_path_factory.mktemp("stages") / "tomato.npz")


def _leaves(values: dict, prefix: tuple = ()) -> list[tuple]:
    out = []
    for key, value in values.items():
        path = prefix + (key,)
        out += _leaves(value, path) if isinstance(value, dict) else [path]
    return out


def _changed(value, annotation):
    """Another valid value of a field (None where there is no obvious one)."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value * 2 if value else 2
    if isinstance(value, float):
        return value * 0.5 if value else 0.5
    if isinstance(value, str) and typing.get_origin(annotation) is typing.Literal:
        return next(a for a in typing.get_args(annotation) if a != value)
    return None


def _annotation(cls, path):
    for name in path:
        annotation = typing.get_type_hints(cls)[name]
        options = [a for a in typing.get_args(annotation) if dataclasses.is_dataclass(a)]
        cls = options[0] if options else annotation
    return annotation


def test_the_key_changes_with_every_field_of_the_run_config(reference):
    """Complete by construction: change any one setting (task, rewards, curriculum, learner,
    intervals, seed, budget) and the stage's key changes."""
    spec = STAGES["manipulation"]
    run_config = spec.run_config([reference], 4096, TrainingSettings(n_envs=8, ppo=PRESETS["demo"].ppo))
    key, values = spec.key(run_config), dataclasses.asdict(run_config)
    tested = []
    for path in _leaves(values):
        if path[0] in ("references", "stage", "init_from", "hand_run", "impairment", "glove"):
            continue
        new_value = _changed(_get(values, path), _annotation(RunConfig, path))
        if new_value is None:
            continue
        try:
            changed = from_dict(RunConfig, _set(values, path, new_value))
        except UserError:  # a value the field's range check refuses: try the other direction
            changed = from_dict(RunConfig, _set(values, path, _get(values, path) * 0.5 if isinstance(new_value, float)
                                                 else max(_get(values, path) // 2, 1)))
        assert spec.key(changed) != key, ".".join(path)
        tested.append(".".join(path))
    assert len(tested) > 50 and {"seed", "steps", "ppo.learning_rate", "tracking.rewards.object_weight",
                                 "tracking.curriculum.object_assist"} <= set(tested)
    assert spec.key(run_config, upstream="another prior") != key


def _get(values, path):
    for name in path:
        values = values[name]
    return values


def _set(values, path, new_value):
    if not path:
        return new_value
    return {**values, path[0]: _set(values[path[0]], path[1:], new_value)}


def test_the_pipeline_takes_each_stages_task_and_learner_from_the_registry(reference):
    config = PRESETS["demo"]
    prior = stage_run_config(config, "prior", [reference], 512)
    assert prior.tracking == config.tracking.with_fields(**PRIOR_TASK)
    assert prior.settings() == TrainingSettings(ppo=config.ppo, n_envs=config.n_envs, seed=config.seed,
                                                checkpoint_every=config.checkpoint_every, eval_every=config.eval_every)
    assert stage_run_config(config, "manipulation", [reference], 512).tracking == config.tracking


def test_the_train_commands_defaults_are_the_registrys(reference, tmp_path):
    args = ["train", "prior", "--steps", "512", "--out", str(tmp_path / "prior"), "--references", str(reference)]
    command = tyro.cli(cli.Command, args=args, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes))
    run_config = command.command.run_config()
    assert run_config == STAGES["prior"].run_config([reference.resolve()], 512)
    assert run_config.tracking == prior_config() and run_config.settings() == TrainingSettings()
    quiet = tyro.cli(cli.Command, args=args + ["--obs-noise-std", "0"],
                     config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes)).command.run_config()
    assert quiet.tracking == prior_config(obs_noise_std=0.0)  # a flag is not overridden by the stage's preset
    args = ["train", "manipulation", "--steps", "512", "--out", str(tmp_path / "m"), "--references", str(reference),
            "--learning-rate", "1e-3", "--object-assist", "0.5"]
    manipulation = tyro.cli(cli.Command, args=args,
                            config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes)).command.run_config()
    assert manipulation.ppo.learning_rate == 1e-3 and manipulation.tracking.curriculum.object_assist == 0.5
    assert dataclasses.replace(manipulation.tracking, curriculum=TrackingConfig().curriculum) == TrackingConfig()


def test_train_glove_takes_the_hand_runs_task_with_its_own_effort_weight(tmp_path):
    hand = Path("models/manipulation/004_sugar_box/004_sugar_box-20200709_142517")
    args = ["train", "glove", "--hand", str(hand), "--steps", "512", "--out", str(tmp_path / "g"),
            "--glove-effort-weight", "-0.01"]
    glove = tyro.cli(cli.Command, args=args, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes)).command.run_config()
    from exoglove.training.runs import RunFolder

    hand_task = RunFolder(hand).load_config().tracking
    assert glove.tracking.rewards.glove_effort_weight == -0.01 and hand_task.rewards.glove_effort_weight == 0.0
    # the frozen hand's CMC plans with the healthy muscles on the impaired hand (the glove stage's default)
    assert glove.tracking.action.feedforward_cmc.strength == "healthy" and hand_task.action.feedforward_cmc.strength == "scene"
    assert glove.tracking.with_fields(rewards=hand_task.rewards, feedforward_cmc=hand_task.action.feedforward_cmc) == hand_task
    assert glove.hand_run == str(hand.resolve()) and glove.impairment.name == "sarcopenia"


def test_the_paper_preset_trains_every_sequence_and_the_demo_one_per_object():
    """``paper`` runs manipulation, glove and evaluation on each of the subject-01 sequences (folders
    ``<object>/<reference>``), ``demo`` on one reference per object (folders named by the object);
    ``--from-models`` takes a model named by its object as that object's one sequence."""
    import dataclasses
    from pathlib import Path

    from exoglove.pipeline import PRESETS
    from exoglove.pipeline.models import _model_units

    objects = PRESETS["paper"].objects
    references = {name: [Path(f"refs/{name}-20200709_14{i}.npz") for i in (2, 1)][::-1] for name in objects}
    units = PRESETS["paper"].units(references)
    assert len(units) == 6 and units[f"{objects[0]}/{objects[0]}-20200709_142"] == Path(f"refs/{objects[0]}-20200709_142.npz")
    assert dataclasses.replace(PRESETS["paper"], sequences_per_object=1).units(references) == \
        {name: files[0] for name, files in references.items()}
    tomato = {"005_tomato_soup_can": [Path("refs/005_tomato_soup_can-synthetic-power.npz")]}
    assert PRESETS["demo"].units(tomato) == {"005_tomato_soup_can": tomato["005_tomato_soup_can"][0]}
    root = Path(__file__).resolve().parents[1]
    # models/ per sequence: every one with a glove for the paper (no chef-can glove yet), the first per object for the demo
    sugar, tomato = "004_sugar_box/004_sugar_box-20200709_", "005_tomato_soup_can/005_tomato_soup_can-20200709_142853"
    assert _model_units(PRESETS["paper"], root / "models") == (f"{sugar}142517", f"{sugar}142553", tomato)
    assert _model_units(PRESETS["demo"], root / "models") == (tomato,)
    with pytest.raises(ValueError, match="sequences_per_object must be >= 1 or null"):
        dataclasses.replace(PRESETS["paper"], sequences_per_object=0)
