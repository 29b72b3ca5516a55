"""The stages of ``exoglove run`` in order: references, prior, impairment, Fig. 5's transfer, then per
object manipulation, glove and evaluation, and the report."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

from exoglove.errors import UserError
from exoglove.files import digest, file_digest, read_json, write_json
from exoglove.references.grasp_config import GRASP_SEARCH_VERSION, METHOD_GRASP, GraspSearchConfig, load_grasp_settings
from exoglove.sim.glove import GloveConfig, glove_design
from exoglove.sim.impairment import Impairment
from exoglove.pipeline.config import PipelineConfig, is_recording_of, reference_files, validate
from exoglove.pipeline.stages import Stages, stage_run_config, train
from exoglove.training.runs import RunFolder, provenance


def _stage_names(config: PipelineConfig, units: dict[str, Path] | None = None) -> list[str]:
    """Every stage of ``config`` in the order they run (before the references exist, per-sequence units
    are shown as ``<object>/*``)."""
    names = list(units) if units is not None else [f"{o}/*" if config.per_sequence else o for o in config.objects]
    return (["references"] + ["prior"] * config.runs_prior + ["impairment"]
            + ["transfer/with-prior", "transfer/scratch"] * config.runs_transfer
            + [f"{stage}/{name}" for name in names for stage in ("manipulation", "glove", "evaluation")]
            + ["report"])


def run_pipeline(config: PipelineConfig, out: str | Path, plan: bool = False, cache=None) -> dict:
    """Run (or continue) every stage into ``out``; returns ``results.json``'s content. With ``plan``,
    run and write nothing: return ``{"stages": [{"name", "action": "run" | "skip", "reason"}]}``.
    ``cache``: a stage cache shared with other runs (see :class:`Stages`; ``exoglove sweep`` gives one)."""
    out = Path(out)
    impairment = validate(config, out)
    if not plan:
        out.mkdir(parents=True, exist_ok=True)
    stages = Stages(out, total=len(_stage_names(config)), plan=plan, cache=cache)
    references = _stage_references(stages, config, out)
    impairment_fields = {"impairment": dataclasses.asdict(impairment), "glove": dataclasses.asdict(config.glove)}
    impairment_key = digest(impairment_fields["impairment"], impairment_fields["glove"])
    if plan and stages.runs("references"):  # nothing downstream can be keyed before the references exist
        for name in _stage_names(config)[1:]:
            if name == "impairment":
                stages.run(name, impairment_key, None, fields=impairment_fields)
            else:
                stages.plan_run(name, "upstream references runs")
        return {"stages": stages.plan, "estimate": plan_estimate(config, stages.plan)}
    prior_key = None
    if config.runs_prior:
        prior_refs = _prior_references(config, references)
        prior_key = train(stages, "prior", out / "prior", stage_run_config(config, "prior", prior_refs, config.prior_steps))
    stages.run("impairment", impairment_key, lambda: _stage_impairment(out, impairment, config.glove),
               fields=impairment_fields)
    if config.runs_transfer:
        _stage_transfer(stages, config, out, prior_key)
    units = config.units(references)
    stages.bar.total = len(_stage_names(config, units))
    evaluations = {unit: _object_stages(stages, config, out, unit, reference, prior_key, impairment)
                   for unit, reference in units.items()}
    if plan:
        upstream = [name for name in _stage_names(config, units)[:-1] if stages.runs(name)]
        if upstream:
            stages.plan_run("report", f"upstream {', '.join(upstream)} runs")
        else:
            stages.run("report", digest(evaluations, dataclasses.asdict(config)), None,
                       fields={"config": dataclasses.asdict(config)})
        return {"stages": stages.plan, "estimate": plan_estimate(config, stages.plan)}
    return finish(stages, config, out, results_of(config, stages.record, evaluations, impairment, out))


#: Training throughput the plan's estimate assumes (env steps/s): PPO on the residual and glove tasks with 16
#: environments on the 2-vCPU AMD EPYC (`exoglove bench train`, BENCHMARKS.md: 341 and ~285 env steps/s).
PLANNED_ENV_STEPS_PER_S = 300.0
#: Seconds the references stage's grasp search takes per recording (BENCHMARKS.md: 25–145 s).
PLANNED_SEARCH_S = 120.0
#: Seconds a manipulation stage takes to make one re-solved variant of its reference (BENCHMARKS.md: ~25 s).
PLANNED_VARIANT_S = 25.0


def plan_estimate(config: PipelineConfig, plan: list[dict]) -> dict:
    """Environment steps and hours of the training stages ``plan`` runs (a stage ``<object>/*`` once per recording
    of that object, at most ``sequences_per_object``), at :data:`PLANNED_ENV_STEPS_PER_S`."""
    budgets = {"prior": config.prior_steps, "transfer": config.transfer_steps, "manipulation": config.manipulation_steps,
               "glove": config.glove_steps}
    files = [] if config.references == "synthetic" else reference_files(config)

    def recordings(name: str) -> int:
        found = sum(1 for p in files if is_recording_of(p, name)) or 1
        return min(found, config.sequences_per_object or found)
    steps, seconds = 0, 0.0
    for stage in plan:
        if stage["action"] != "run":
            continue
        kind, _, unit = stage["name"].partition("/")
        count = recordings(unit.split("/")[0]) if unit.endswith("/*") else 1
        steps += budgets.get(kind, 0) * count
        if kind == "references" and config.grasp_search:
            seconds += len(files) * PLANNED_SEARCH_S
        if kind in ("manipulation", "transfer"):
            seconds += count * config.reference_variants * PLANNED_VARIANT_S
    hours = (steps / PLANNED_ENV_STEPS_PER_S + seconds) / 3600
    return {"training_env_steps": steps, "hours": round(hours, 1), "env_steps_per_s": PLANNED_ENV_STEPS_PER_S}


def describe_plan(plan: dict) -> str:
    """A plan of :func:`run_pipeline` as text, one line a stage: its action (``run`` or ``skip``), name and reason;
    then the estimate."""
    lines = [f"{s['action']:4}  {s['name']}: {s['reason']}" for s in plan["stages"]]
    estimate = plan.get("estimate")
    if estimate:
        lines.append(f"estimate: {estimate['training_env_steps']:,} env steps of training, about {estimate['hours']} h "
                     f"on 2 cores at {estimate['env_steps_per_s']:.0f} env steps/s (training, grasp searches, re-solves; "
                     "an upper bound where recordings are refused)")
    return "\n".join(lines)


def finish(stages: Stages, config: PipelineConfig, out: Path, results: dict) -> dict:
    """Write ``results.json``, run the report stage, and write it again with the stage records."""
    write_json(out / "results.json", results)
    stages.run("report", digest(results["objects"], dataclasses.asdict(config)),
               lambda: {"report": str(_stage_report(config, out, results))}, fields={"config": dataclasses.asdict(config)})
    stages.bar.close()
    results["stages"] = stages.record
    write_json(out / "results.json", results)
    return results


def _prior_references(config: PipelineConfig, references: dict[str, list[Path]]) -> list[Path]:
    """The prior's set: every reference of the prior objects, less the one Fig. 5 keeps unseen when it runs (the
    first object's last recorded sequence, when it has more than one)."""
    chosen = [p for o in (config.prior_objects or config.objects) for p in references[o]]
    first = references[config.objects[0]]
    if config.runs_transfer and config.references != "synthetic" and len(first) > 1:
        chosen = [p for p in chosen if p != first[-1]]
    return chosen


def _stage_references(stages: Stages, config: PipelineConfig, out: Path) -> dict[str, list[Path]]:
    from exoglove.references.synthetic import shipped_grasp

    folder = out / "references"
    objects = tuple(dict.fromkeys(config.objects + config.prior_objects))
    unseen = ", unseen precision grasp" * config.runs_transfer  # Fig. 5's reference
    settings = load_grasp_settings(config.grasp_settings) if config.grasp_settings is not None else None
    synthetic = [(name, "power") for name in objects] + [(config.objects[0], "precision")] * config.runs_transfer
    # the default grasp solve's shipped results, where the package has them (exoglove.references.synthetic.SHIPPED_GRASPS)
    default_solve = config.references == "synthetic" and config.executable_grasps and not config.grasp_search and settings is None
    shipped = {unit: path for unit in synthetic if default_solve and (path := shipped_grasp(*unit))}
    inputs = (f"synthetic{unseen}" + "".join(f", shipped {file_digest([path])}" for path in shipped.values())
              if config.references == "synthetic" else file_digest(reference_files(config)))
    table = {"common": settings.common, "sequences": settings.sequences} if settings else None
    fields = {"inputs": inputs, "objects": objects, "executable_grasps": config.executable_grasps, "grasp_settings": table,
              "grasp_search": config.grasp_search}
    search = ["grasp_search", GRASP_SEARCH_VERSION] if config.grasp_search else []
    key = digest(inputs, objects, config.executable_grasps, *([table] if table else []), *search)

    def work():
        from exoglove.references.grasp import GraspConfig
        from exoglove.references.importing import import_summary, import_references, settings_stage
        from exoglove.references.synthetic import synthesize

        if not config.executable_grasps:
            grasp = None
        elif config.grasp_search:
            from exoglove.envs.grasp_search import search_stage

            grasp = search_stage(METHOD_GRASP, GraspSearchConfig(cache=out / "grasp-search-cache"))
        else:
            grasp = settings_stage(GraspConfig(), settings)
        shutil.rmtree(folder, ignore_errors=True)
        if config.references == "synthetic":
            for name, kind in synthetic:
                target = folder / ("unseen/" if kind == "precision" else "") / f"{name}-synthetic-{kind}.npz"
                if (name, kind) in shipped:
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(shipped[name, kind], target)
                else:
                    reference = synthesize(name, kind)
                    (grasp(reference) if grasp else reference).save(target)
            return {"files": len(list(folder.glob("*.npz"))), "shipped": sorted(path.name for path in shipped.values())}
        results, skipped = import_references(reference_files(config), folder, progress=False, grasp=grasp)
        if not results:
            raise UserError(f"references: nothing imported from {config.references}: {import_summary(results, skipped)}")
        return {"files": len(results), "summary": import_summary(results, skipped)}

    stages.run("references", key, work, fields=fields)
    return {name: sorted(folder.glob(f"{name}*.npz")) for name in objects}


def _transfer_reference(config: PipelineConfig, out: Path) -> Path:
    """A reference of the first object the prior has not seen: the precision grasp (synthetic), or the
    object's last sequence (recordings; it is left out of the prior's set)."""
    name = config.objects[0]
    if config.references == "synthetic":
        return out / "references" / "unseen" / f"{name}-synthetic-precision.npz"  # written by the references stage
    return sorted((out / "references").glob(f"{name}*.npz"))[-1]


def _stage_transfer(stages: Stages, config: PipelineConfig, out: Path, prior_key: str) -> None:
    reference = _transfer_reference(config, out)
    for variant, init_from in (("with-prior", str(out / "prior")), ("scratch", None)):
        run_config = dataclasses.replace(stage_run_config(config, "manipulation", [reference], config.transfer_steps,
                                                     init_from=init_from), eval_every=max(config.transfer_steps // 4, 1))
        train(stages, f"transfer/{variant}", out / "transfer" / variant, run_config, prior_key if init_from else None,
               ("references", "prior") if init_from else ("references",))


def _stage_impairment(out: Path, impairment: Impairment, glove: GloveConfig) -> dict:
    from exoglove.sim.glove_probe import probe_glove

    probe = probe_glove(impairment, glove)
    write_json(out / "impairment" / "probe.json", probe)
    write_json(out / "impairment" / "impairment.json", dataclasses.asdict(impairment))
    return {}


def _object_stages(stages: Stages, config: PipelineConfig, out: Path, name: str, reference: Path,
                   prior_key: str | None, impairment: Impairment) -> dict:
    manipulation_dir, glove_dir = out / "manipulation" / name, out / "glove" / name
    from_prior = config.manipulation_from_prior
    manip_key = train(stages, f"manipulation/{name}", manipulation_dir, stage_run_config(
        config, "manipulation", [reference], config.manipulation_steps, init_from=str(out / "prior") if from_prior else None),
        prior_key if from_prior else None, ("references", "prior") if from_prior else ("references",))
    glove_key = train(stages, f"glove/{name}", glove_dir, stage_run_config(
        config, "glove", [reference], config.glove_steps, hand_run=str(manipulation_dir), impairment=impairment,
        glove=config.glove), manip_key, (f"manipulation/{name}",))
    return evaluation_stage(stages, config, out, name, glove_key)


def evaluation_stage(stages: Stages, config: PipelineConfig, out: Path, name: str, glove_key: str) -> dict:
    """Evaluate ``out/glove/<name>`` under every condition; returns its ``conditions.json``."""
    from exoglove.evaluation.conditions import evaluate_conditions

    glove_dir = out / "glove" / name
    stages.run(f"evaluation/{name}", digest(glove_key, config.trials),
               lambda: {"result": evaluate_conditions(glove_dir, config.trials)}, (f"glove/{name}",),
               {"trials": config.trials})
    conditions = glove_dir / "conditions.json"
    return read_json(conditions) if conditions.is_file() else {}


def results_of(config: PipelineConfig, record: dict, evaluations: dict, impairment: Impairment, out: Path) -> dict:
    from exoglove.evaluation.recovery import mean_recovery

    return {"name": config.name, "impairment": impairment.name, "trials": config.trials, "objects": evaluations,
            "glove_designs": {name: glove_design(RunFolder(out / "glove" / name).load_config().glove) for name in evaluations},
            "recovery": mean_recovery([e["recovery"] for e in evaluations.values()]),
            "stages": record, "config": dataclasses.asdict(config)}


def _stage_report(config: PipelineConfig, out: Path, results: dict) -> Path:
    import numpy as np

    from exoglove.evaluation import figures
    from exoglove.evaluation.conditions import SERIES_FILE
    from exoglove.evaluation.report import write_report

    report_dir = out / "report"
    report_dir.mkdir(parents=True, exist_ok=True)
    curves = {"prior": out / "prior" / "learning_curve.csv"} if config.runs_prior else {}
    if config.runs_transfer:
        curves |= {"unseen, with prior": out / "transfer" / "with-prior" / "learning_curve.csv",
                   "unseen, scratch": out / "transfer" / "scratch" / "learning_curve.csv"}
    units = list(results["objects"])
    for name in units:
        curves[f"manipulation {name}"] = out / "manipulation" / name / "learning_curve.csv"
        curves[f"glove {name}"] = out / "glove" / name / "learning_curve.csv"
    series = {name: dict(np.load(out / "glove" / name / SERIES_FILE)) for name in units}
    first = units[0]
    dt_s = results["objects"][first]["dt_s"]
    pngs = {"Learning curves": figures.learning_curves(curves, report_dir / "learning_curves.png")}
    if config.runs_transfer:
        pngs["Fig. 5: unseen reference, with and without the prior"] = figures.prior_transfer(
            out / "transfer" / "with-prior" / "learning_curve.csv", out / "transfer" / "scratch" / "learning_curve.csv",
            report_dir / "fig5_prior_transfer.png")
    pngs |= {
        f"Fig. 6: PIP-to-wrist distance, {first}": figures.pip_wrist_distance(
            series[first], dt_s, report_dir / "fig6_pip_wrist.png", f"Middle-finger PIP to wrist, {first}"),
        "Fig. 7: accumulated object error": figures.accumulated_error(series, dt_s, report_dir / "fig7_accumulated_error.png"),
    }
    videos = _videos(config, out, report_dir, first)
    return write_report(out / "report.html", results, pngs, videos, dataclasses.asdict(config), provenance(),
                        config.small_budget)


def _videos(config: PipelineConfig, out: Path, report_dir: Path, name: str) -> dict[str, Path]:
    from exoglove.evaluation.conditions import condition_videos

    videos = condition_videos(out / "glove" / name, report_dir, seconds=config.video_seconds)
    return {f"{condition} grasp, {name}": path for condition, path in videos.items()}
