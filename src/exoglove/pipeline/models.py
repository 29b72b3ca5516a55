"""``exoglove run --from-models``: the report of committed run folders, without training; :func:`run_job`, which
of the run, its plan or this report ``exoglove run`` does."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

from exoglove.errors import UserError
from exoglove.files import check_writable_folder, file_digest
from exoglove.pipeline.config import PipelineConfig
from exoglove.pipeline.run import evaluation_stage, finish, results_of, run_pipeline
from exoglove.pipeline.stages import Stages
from exoglove.training.runs import RunFolder


#: Stages ``--from-models`` copies from the models folder when it holds them (same relative path).
MODEL_STAGES = ("prior", "transfer/with-prior", "transfer/scratch")


def run_from_models(config: PipelineConfig, out: str | Path, models: str | Path = "models") -> dict:
    """``exoglove run --from-models``: ``config``'s report from committed run folders, without training.

    ``models/prior``, ``models/transfer/{with-prior,scratch}`` (Fig. 5), ``models/manipulation/<unit>``
    and ``models/glove/<unit>`` (``<object>/<reference>``, or ``<object>`` where a run wrote one sequence) are
    copied into ``out`` as their stages' outputs (a stage whose folder is absent is left out, its figure
    empty); then every object's evaluation (all conditions, ``config.trials`` trials, deterministic: the
    committed numbers again) and the report run as usual.
    Objects of ``config`` without a committed glove model are left out of the report and listed under
    ``objects_without_models``. Paths inside the models are relative to the repository root (run from
    there; each model carries the references it was trained on in its ``references/`` folder); a reference
    they name that is missing is an error naming the file."""
    out, models = Path(out), Path(models)
    available = _model_units(config, models)
    if not available:
        raise UserError(f"{models} has no glove model (glove/<object>[/<reference>]/config.json) for any of "
                        f"{', '.join(config.objects)}")
    folders = {stage: models / stage for stage in MODEL_STAGES if (models / stage / "config.json").is_file()}
    for name in available:
        folders[f"manipulation/{name}"] = models / "manipulation" / name
        folders[f"glove/{name}"] = models / "glove" / name
    for folder in folders.values():
        _check_model_inputs(folder)
    check_writable_folder(out)
    missing = [name for name in config.objects if not any(unit.split("/")[0] == name for unit in available)]
    config = dataclasses.replace(config, objects=tuple(dict.fromkeys(unit.split("/")[0] for unit in available)))
    impairment = RunFolder(folders[f"glove/{available[0]}"]).load_config().impairment
    stages = Stages(out, total=len(folders) + len(available) + 1)  # copies, evaluations, report
    keys = {stage: stages.run(stage, _folder_key(folder), lambda s=stage, f=folder: _copy_model(f, out / s),
                              fields={"model": str(folder)})["key"] for stage, folder in folders.items()}
    evaluations = {name: evaluation_stage(stages, config, out, name, keys[f"glove/{name}"]) for name in available}
    results = results_of(config, stages.record, evaluations, impairment, out)
    return finish(stages, config, out, {**results, "objects_without_models": missing, "from_models": str(models)})


def run_job(config: PipelineConfig, out: str | Path, plan: bool = False, from_models: str | Path | None = None) -> dict:
    """``exoglove run``: with ``plan``, :func:`run_pipeline`'s plan (nothing run or written); with ``from_models``,
    :func:`run_from_models` of that folder; else :func:`run_pipeline`. Both at once is an error."""
    if from_models is not None and plan:
        raise UserError("--plan and --from-models do not go together (--from-models trains nothing)")
    if plan:
        return run_pipeline(config, out, plan=True)
    return run_from_models(config, out, from_models) if from_models is not None else run_pipeline(config, out)


def _model_units(config: PipelineConfig, models: Path) -> tuple[str, ...]:
    """The units of ``config`` that ``models`` holds a glove model for: ``glove/<object>`` where it exists (one
    sequence, named by the object; what a run with ``sequences_per_object: 1`` writes), else up to
    ``sequences_per_object`` of ``glove/<object>/<reference>`` (``models/``' layout), in name order."""
    units = []
    for name in config.objects:
        if (models / "glove" / name / "config.json").is_file():
            units.append(name)
        else:
            found = sorted(p.parent.name for p in (models / "glove" / name).glob("*/config.json"))
            units += [f"{name}/{reference}" for reference in found[:config.sequences_per_object]]
    return tuple(units)


def _check_model_inputs(folder: Path) -> None:
    """Every reference and upstream run a committed model names exists."""
    config = RunFolder(folder).load_config()
    for path in [*config.references, *config.variant_references, config.init_from, config.hand_run]:
        if path and not Path(path).exists():
            raise UserError(f"{folder}/config.json names {path}, which does not exist; a committed model carries its "
                            f"references in its references/ folder (paths relative to the repository root: run from there)")


def _folder_key(folder: Path) -> str:
    """A digest of every file in ``folder`` (a model's stage key)."""
    return file_digest(sorted(p for p in folder.rglob("*") if p.is_file()))


def _copy_model(folder: Path, destination: Path) -> dict:
    """Copy a committed model to its stage folder; its training steps and time from its learning curve."""
    from exoglove.evaluation.figures import read_curve

    shutil.rmtree(destination, ignore_errors=True)
    shutil.copytree(folder, destination)
    curve = read_curve(folder / "learning_curve.csv")
    return {"model": str(folder), "env_steps": int(curve["env_steps"][-1]),
            "trained_wall_clock_s": float(curve["wall_clock_s"][-1])}
