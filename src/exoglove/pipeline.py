"""``exoglove run``: reference -> prior -> manipulation -> impairment -> glove -> evaluation -> report.

Every stage writes its outputs under the run folder and a ``stage.json`` with a key of its inputs and
settings; a stage whose key is unchanged is skipped, a training stage that was interrupted resumes
from its newest checkpoint. All settings are checked before the first stage starts, and nothing is
written when they are wrong.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import shutil
import time
from pathlib import Path

from tqdm import tqdm

from exoglove.config import from_dict
from exoglove.errors import UserError
from exoglove.files import DamagedFileError, check_writable_folder, digest, file_digest, read_json, read_yaml, write_json, write_text
from exoglove.envs.tracking import TrackingConfig
from exoglove.references.grasp_config import GRASP_SEARCH_VERSION, METHOD_GRASP, GraspSearchConfig, load_grasp_settings
from exoglove.sim.glove import GloveConfig, glove_design
from exoglove.sim.impairment import Impairment, load_impairment
from exoglove.sim.objects import PAPER_OBJECTS, check_object_name
from exoglove.training.ppo import PPOConfig
from exoglove.training.runs import RunConfig, RunFolder, TrainingSettings, provenance
from exoglove.training.stages import STAGES
from exoglove.training.tasks import TASKS, GloveTask, TaskName

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class PipelineConfig:
    """What ``exoglove run`` does; ``demo``, ``paper`` and ``paper-faithful`` are presets, a YAML file may set
    any field. ``task`` names the task (``exoglove.training.tasks.TASKS``) that ``tracking``, ``ppo``, ``glove``,
    ``glove_effort_weight`` and ``glove_ppo`` come from (:func:`with_task`); a YAML file's fields are laid over
    the task it names."""

    name: str = "demo"
    """Label of the run."""
    task: TaskName = "residual"
    """The named task the task fields below were taken from (what the runs' ``config.json`` name)."""
    objects: tuple[str, ...] = ("005_tomato_soup_can",)
    """Objects whose manipulation, glove and evaluation stages run."""
    references: str = "synthetic"
    """``synthetic`` (offline: a scripted grasp per object) or a folder of DexYCB-derived files."""
    executable_grasps: bool = True
    """Make every reference's grasp executable after the IK (``exoglove.references.grasp``): the
    fingers on the object, not through it (the synthetic tomato-can grasp then passes the replay and
    torque-PD oracles; see BENCHMARKS.md for the DexYCB sequences)."""
    grasp_settings: str | None = None
    """Per-sequence settings of the executable grasps (``checked``: the packaged table under which the
    paper objects' six subject-01 sequences pass ``reference check``, or a JSON file; see
    ``exoglove reference import --grasp-settings``); ``None``: the default settings for every reference.
    Its mount reach must be the task's (``tracking.mount_reach``)."""
    grasp_search: bool = False
    """Search every recording's executable-grasp settings, oracles in the loop, and keep the grasp that
    passes under perturbation (``exoglove.envs.grasp_search``, what ``reference import`` does by default);
    its grasps are solved for the arm mount's actuator reach, so ``tracking.mount_reach`` must be
    ``actuators``. ``False``: the default settings (or ``grasp_settings``) for every reference."""
    prior_objects: tuple[str, ...] = ()
    """Objects whose references train the prior (default: ``objects``)."""
    prior_steps: int = 16_384
    """Behaviour-prior budget (environment steps)."""
    manipulation_steps: int = 16_384
    """Per-object manipulation budget."""
    glove_steps: int = 8_192
    """Per-object glove budget."""
    transfer_steps: int = 8_192
    """Budget of each of Fig. 5's two runs on a reference the prior has not seen."""
    trials: int = 10
    """Evaluation trials per object and condition."""
    impairment: str = "sarcopenia"
    """Impairment profile name (healthy, sarcopenia) or a YAML file (name, everything, groups, muscles)."""
    glove: GloveConfig = TASKS["residual"].glove.glove
    """The glove design."""
    glove_effort_weight: float = TASKS["residual"].glove.effort_weight
    """The glove stage's reward per newton of summed cable force."""
    tracking: TrackingConfig = TASKS["residual"].tracking
    """The task of the manipulation, transfer and glove stages and of the evaluation; the prior's is the
    same with ``PRIOR_TASK`` (R_demo only, random phases, 3% observation noise)."""
    ppo: PPOConfig = TASKS["residual"].settings.ppo
    """PPO hyperparameters of the prior, transfer and manipulation stages."""
    glove_ppo: PPOConfig = TASKS["residual"].glove.settings.ppo
    """PPO hyperparameters of the glove stage."""
    n_envs: int = 8
    """Parallel environments of every training stage."""
    seed: int = 0
    """Seed of every training stage's environments and learner."""
    checkpoint_every: int = 8_192
    """Checkpoint interval of every training stage."""
    eval_every: int = 0
    """Learning-curve interval (0: start and end only)."""
    video_seconds: float = 3.0
    """Length of each video."""
    small_budget: bool = True
    """Say in the report that the budget is small."""

    def __post_init__(self):
        for label in ("prior_steps", "manipulation_steps", "glove_steps", "transfer_steps", "trials", "n_envs",
                      "checkpoint_every"):
            if getattr(self, label) < 1:
                raise UserError(f"{label} must be >= 1, got {getattr(self, label)}")
        if self.eval_every < 0:
            raise UserError(f"eval_every must be >= 0 (0: start and end only), got {self.eval_every}")
        if self.video_seconds <= 0:
            raise UserError(f"video_seconds must be > 0, got {self.video_seconds}")
        for ppo in (self.ppo, self.glove_ppo):
            ppo.n_steps(self.n_envs)  # steps_per_update must split evenly over the environments

    def scaled(self, factor: float) -> PipelineConfig:
        """Every training budget and the trial count multiplied by ``factor``."""
        if factor <= 0:
            raise UserError(f"--budget-scale must be > 0, got {factor}")
        steps = lambda n: max(int(n * factor), 1)  # noqa: E731
        return dataclasses.replace(self, prior_steps=steps(self.prior_steps), manipulation_steps=steps(self.manipulation_steps),
                                   glove_steps=steps(self.glove_steps), transfer_steps=steps(self.transfer_steps),
                                   trials=max(int(round(self.trials * factor)), 1))


def with_task(config: PipelineConfig, task: str) -> PipelineConfig:
    """``config`` running the named task: its scene, rewards and learner, its glove's design, effort and learner."""
    if task not in TASKS:
        raise UserError(f"unknown task {task!r}; give one of {', '.join(TASKS)}")
    spec = TASKS[task]
    return dataclasses.replace(config, task=task, tracking=spec.tracking, ppo=spec.settings.ppo, glove=spec.glove.glove,
                               glove_effort_weight=spec.glove.effort_weight, glove_ppo=spec.glove.settings.ppo)


_PAPER_OBJECTS = ("002_master_chef_can", "004_sugar_box", "005_tomato_soup_can")
#: ``demo``: the method (the residual task) on the synthetic tomato-can grasp, small budgets (minutes, offline).
#: ``paper``: the method trained under the perturbations a real grasp meets, on the paper's objects of the
#: subject-01 recordings, with budgets sized for a 2-core machine (BENCHMARKS.md: 0.3–0.7M env steps lifted
#: the committed sequences). ``paper-faithful``: the paper's own set-up (its task, TCDM's learner, 26M env steps
#: per stage, the three-cable glove), the documented comparison; both search the references' grasps.
PRESETS = {
    "demo": PipelineConfig(),
    "paper": with_task(PipelineConfig(
        name="paper", objects=_PAPER_OBJECTS, references="../shared/data/dexycb-subject01", grasp_search=True,
        prior_objects=PAPER_OBJECTS, prior_steps=1_000_000, manipulation_steps=600_000, glove_steps=150_000,
        transfer_steps=150_000, trials=30, n_envs=16, checkpoint_every=50_000, eval_every=25_000, small_budget=False),
        "residual-perturbed"),
    "paper-faithful": dataclasses.replace(with_task(PipelineConfig(
        name="paper-faithful", objects=_PAPER_OBJECTS, references="../shared/data/dexycb-subject01", grasp_search=True,
        prior_objects=PAPER_OBJECTS, prior_steps=26_000_000, manipulation_steps=26_000_000, glove_steps=26_000_000,
        transfer_steps=5_000_000, trials=30, n_envs=16, checkpoint_every=500_000, eval_every=1_000_000,
        small_budget=False), "paper"), tracking=TrackingConfig(mount_reach=METHOD_GRASP.mount_reach)),
}


def load_config(name_or_file: str) -> PipelineConfig:
    """A preset (``demo``, ``paper``) or a YAML file of :class:`PipelineConfig` fields (on top of demo)."""
    if name_or_file in PRESETS:
        return PRESETS[name_or_file]
    path = Path(name_or_file)
    if not path.is_file():
        raise UserError(f"unknown config {name_or_file!r}; give {', '.join(PRESETS)} or a YAML file")
    fields = read_yaml(path) or {}
    task = fields.get("task", PRESETS["demo"].task) if isinstance(fields, dict) else PRESETS["demo"].task
    if task not in TASKS:
        raise UserError(f"{path}: task: unknown task {task!r}; give one of {', '.join(TASKS)}")
    return from_dict(PipelineConfig, fields, base=with_task(PRESETS["demo"], task), source=str(path))


def _reference_files(config: PipelineConfig) -> list[Path]:
    folder = Path(config.references)
    wanted = set(config.objects) | set(config.prior_objects)
    return sorted(p for p in folder.glob("*.npz") if any(f"-{o}-" in p.name or p.name.startswith(o) for o in wanted))


def validate(config: PipelineConfig, out: Path) -> Impairment:
    """Check everything a stage will need; raises ``ValueError`` naming what is wrong and what is valid."""
    for name in config.objects + config.prior_objects:
        check_object_name(name)
    if not config.objects:
        raise UserError("the config names no objects")
    if config.references != "synthetic":
        folder = Path(config.references)
        if not folder.is_dir():
            raise UserError(f"reference folder {folder} does not exist; give a folder of DexYCB-derived files "
                             "(exoglove data fetch dexycb-subject01) or references: synthetic")
        files = _reference_files(config)
        missing = [o for o in config.objects if not any(o in p.name for p in files)]
        if missing:
            raise UserError(f"{folder} has no reference files for {', '.join(missing)}")
    if config.grasp_settings is not None:
        _check_grasp_settings(config)
    if config.grasp_search:
        _check_grasp_search(config)
    impairment = load_impairment(config.impairment)
    check_writable_folder(out)
    return impairment


def _check_grasp_settings(config: PipelineConfig) -> None:
    """The grasp settings load, and every reference they build is solved for the task's mount reach."""
    if not config.executable_grasps:
        raise UserError("grasp_settings needs executable_grasps: true")
    for where, grasp in load_grasp_settings(config.grasp_settings).configs():
        if grasp.mount_reach != config.tracking.mount_reach:
            raise UserError(f"grasp_settings {config.grasp_settings}: {where} solves grasps for mount_reach "
                            f"{grasp.mount_reach!r} but tracking.mount_reach is {config.tracking.mount_reach!r}; set them alike")


def _check_grasp_search(config: PipelineConfig) -> None:
    """Searched grasps need executable grasps, no fixed table, and the task's mount reach to be theirs."""
    if not config.executable_grasps or config.grasp_settings is not None:
        raise UserError("grasp_search needs executable_grasps: true and no grasp_settings (a fixed table is not searched)")
    if config.tracking.mount_reach != METHOD_GRASP.mount_reach:
        raise UserError(f"grasp_search solves grasps for mount_reach {METHOD_GRASP.mount_reach!r} but tracking.mount_reach "
                        f"is {config.tracking.mount_reach!r}; set tracking.mount_reach: {METHOD_GRASP.mount_reach}")


def _flatten(values, prefix: str = "") -> dict:
    """Nested mappings as one mapping of dotted key paths (``ppo.learning_rate``)."""
    if not isinstance(values, dict):
        return {prefix: values}
    out = {}
    for key, value in values.items():
        out.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


class _Stages:
    """Runs stages with their skip markers and keeps the compute record; with ``plan``, runs nothing
    and writes nothing, but records for each stage whether it would run and why.

    With a shared stage ``cache`` (``exoglove sweep``'s), a stage that must run is first looked up
    there: ``cache.hold(name, key)`` is a context that holds it exclusively (no two processes compute
    the same key at once), ``cache.restore(name, key, out)`` copies a published stage folder to
    ``out/name`` (its record then says ``"reused": true``), and after a stage runs,
    ``cache.publish(name, key, out)`` offers its folder to the others."""

    UNCACHED = ("evaluation/", "report")
    """Stages whose outputs are not all in their own folder (the evaluation writes into the glove's)."""

    def __init__(self, out: Path, total: int, plan: bool = False, cache=None):
        self.out, self.record = out, {}
        self.plan: list[dict] | None = [] if plan else None
        self.cache = None if plan else cache
        self.bar = tqdm(total=total, desc="exoglove run", unit="stage", disable=plan)

    def runs(self, name: str) -> bool:
        """Whether the plan has stage ``name`` run."""
        return any(entry["name"] == name and entry["action"] == "run" for entry in self.plan or ())

    def run(self, name: str, key: str, work, after: tuple[str, ...] = (), fields: dict | None = None) -> dict:
        """Run stage ``name`` unless its record holds ``key``; ``after``: the stages it reads from;
        ``fields``: what ``key`` digests (kept in the record, so a plan can say what changed)."""
        marker = self.out / name / "stage.json"
        done = _stage_record(marker)
        fields = None if fields is None else json.loads(json.dumps(fields, default=str))  # as a record holds it
        if self.plan is not None:
            return self._plan(name, key, done, after, fields)
        self.bar.set_postfix_str(name)
        if done is not None and done.get("key") == key:
            self.record[name] = {**done, "skipped": True}
        elif self.cache is None or name.startswith(self.UNCACHED):
            self.record[name] = self._work(marker, key, work, fields)
        else:
            with self.cache.hold(name, key):
                self.record[name] = self._reuse(name, key, marker) or self._work(marker, key, work, fields)
                if not self.record[name].get("reused"):
                    self.cache.publish(name, key, self.out)
        self.bar.update()
        return self.record[name]

    def _work(self, marker: Path, key: str, work, fields: dict | None) -> dict:
        start = time.perf_counter()
        info = work() or {}
        entry = {"key": key, "wall_clock_s": time.perf_counter() - start, **info,
                 **({"fields": fields} if fields is not None else {})}
        write_json(marker, entry)
        return {**entry, "skipped": False}

    def _reuse(self, name: str, key: str, marker: Path) -> dict | None:
        """The record of stage ``name`` restored from the cache, or None when it holds no ``key``."""
        start = time.perf_counter()
        if not self.cache.restore(name, key, self.out):
            return None
        computed = read_json(marker)
        entry = {**computed, "reused": True, "wall_clock_s": time.perf_counter() - start,
                 "computed_wall_clock_s": computed["wall_clock_s"]}
        write_json(marker, entry)
        return {**entry, "skipped": False}

    def _plan(self, name: str, key: str, done: dict | None, after: tuple[str, ...], fields: dict | None) -> dict:
        upstream = [stage for stage in after if self.runs(stage)]
        if upstream:
            reason = f"upstream {', '.join(upstream)} runs"
        elif done is None:
            reason = "no record of a finished run (new, interrupted or damaged)"
        elif done.get("key") == key:
            reason = "unchanged"
        else:
            reason = _changes(done.get("fields"), fields)
        action = "skip" if reason == "unchanged" else "run"
        self.plan.append({"name": name, "action": action, "reason": reason})
        self.record[name] = {**(done or {}), "skipped": action == "skip"}
        return self.record[name]

    def plan_run(self, name: str, reason: str) -> None:
        """Add stage ``name`` to the plan as running, for ``reason``."""
        self.plan.append({"name": name, "action": "run", "reason": reason})


def _changes(before: dict | None, after: dict | None) -> str:
    """Which key fields differ between a stage's record and its new settings."""
    if before is None or after is None:
        return "settings or inputs changed"
    old, new = _flatten(before), _flatten(after)
    changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    shown = ", ".join(changed[:6]) + (f" (+{len(changed) - 6} more)" if len(changed) > 6 else "")
    return f"changed: {shown}" if changed else "settings or inputs changed"


def _stage_record(marker: Path) -> dict | None:
    """A finished stage's record; a damaged one is named, and the stage runs again."""
    if not marker.is_file():
        return None
    try:
        return read_json(marker)
    except DamagedFileError as error:
        log.warning("%s; the stage runs again", error)
        return None


def _train_stage(run_dir: Path, run_config: RunConfig, key: str) -> dict:
    from exoglove.training.train import train

    marker_key = run_dir / "stage-key"
    if run_dir.exists() and (not marker_key.is_file() or marker_key.read_text() != key):
        shutil.rmtree(run_dir)  # settings changed: the old checkpoints do not belong to this stage
    run_dir.mkdir(parents=True, exist_ok=True)
    write_text(marker_key, key)
    train(run_dir, run_config, resume=True)
    from stable_baselines3 import PPO

    return {"env_steps": int(PPO.load(RunFolder(run_dir).final_model, device="cpu").num_timesteps)}


def _stage_names(config: PipelineConfig) -> list[str]:
    """Every stage of ``config`` in the order they run."""
    return (["references", "prior", "impairment", "transfer/with-prior", "transfer/scratch"]
            + [f"{stage}/{name}" for name in config.objects for stage in ("manipulation", "glove", "evaluation")]
            + ["report"])


def run_pipeline(config: PipelineConfig, out: str | Path, plan: bool = False, cache=None) -> dict:
    """Run (or continue) every stage into ``out``; returns ``results.json``'s content. With ``plan``,
    run and write nothing: return ``{"stages": [{"name", "action": "run" | "skip", "reason"}]}``.
    ``cache``: a stage cache shared with other runs (see :class:`_Stages`; ``exoglove sweep`` gives one)."""
    out = Path(out)
    impairment = validate(config, out)
    if not plan:
        out.mkdir(parents=True, exist_ok=True)
    stages = _Stages(out, total=len(_stage_names(config)), plan=plan, cache=cache)
    references = _stage_references(stages, config, out)
    impairment_fields = {"impairment": dataclasses.asdict(impairment), "glove": dataclasses.asdict(config.glove)}
    impairment_key = digest(impairment_fields["impairment"], impairment_fields["glove"])
    if plan and stages.runs("references"):  # nothing downstream can be keyed before the references exist
        for name in _stage_names(config)[1:]:
            if name == "impairment":
                stages.run(name, impairment_key, None, fields=impairment_fields)
            else:
                stages.plan_run(name, "upstream references runs")
        return {"stages": stages.plan}
    prior_refs = _prior_references(config, references)
    prior_key = _train(stages, "prior", out / "prior", _run_config(config, "prior", prior_refs, config.prior_steps))
    stages.run("impairment", impairment_key, lambda: _stage_impairment(out, impairment, config.glove),
               fields=impairment_fields)
    _stage_transfer(stages, config, out, prior_key)
    evaluations = {}
    for name in config.objects:
        evaluations[name] = _object_stages(stages, config, out, name, references[name][0], prior_key, impairment)
    if plan:
        upstream = [name for name in _stage_names(config)[:-1] if stages.runs(name)]
        if upstream:
            stages.plan_run("report", f"upstream {', '.join(upstream)} runs")
        else:
            stages.run("report", digest(evaluations, dataclasses.asdict(config)), None,
                       fields={"config": dataclasses.asdict(config)})
        return {"stages": stages.plan}
    return _finish(stages, config, out, _results(config, stages.record, evaluations, impairment, out))


def _finish(stages: _Stages, config: PipelineConfig, out: Path, results: dict) -> dict:
    """Write ``results.json``, run the report stage, and write it again with the stage records."""
    write_json(out / "results.json", results)
    stages.run("report", digest(results["objects"], dataclasses.asdict(config)),
               lambda: {"report": str(_stage_report(config, out, results))}, fields={"config": dataclasses.asdict(config)})
    stages.bar.close()
    results["stages"] = stages.record
    write_json(out / "results.json", results)
    return results


#: Stages ``--from-models`` copies from the models folder when it holds them (same relative path).
MODEL_STAGES = ("prior", "transfer/with-prior", "transfer/scratch")


def run_from_models(config: PipelineConfig, out: str | Path, models: str | Path = "models") -> dict:
    """``exoglove run --from-models``: ``config``'s report from committed run folders, without training.

    ``models/prior``, ``models/transfer/{with-prior,scratch}`` (Fig. 5), ``models/manipulation/<object>``
    and ``models/glove/<object>`` are copied into ``out`` as their stages' outputs (a stage whose
    folder is absent is left out, its figure empty); then every object's evaluation (all conditions,
    ``config.trials`` trials, deterministic: the committed numbers again) and the report run as usual.
    Objects of ``config`` without a committed glove model are left out of the report and listed under
    ``objects_without_models``. Paths inside the models are relative to the repository root (run from
    there; each model carries the references it was trained on in its ``references/`` folder); a reference
    they name that is missing is an error naming the file."""
    out, models = Path(out), Path(models)
    available = tuple(name for name in config.objects if (models / "glove" / name / "config.json").is_file())
    if not available:
        raise UserError(f"{models} has no glove model (glove/<object>/config.json) for any of {', '.join(config.objects)}")
    folders = {stage: models / stage for stage in MODEL_STAGES if (models / stage / "config.json").is_file()}
    for name in available:
        folders[f"manipulation/{name}"] = models / "manipulation" / name
        folders[f"glove/{name}"] = models / "glove" / name
    for folder in folders.values():
        _check_model_inputs(folder)
    check_writable_folder(out)
    missing = [name for name in config.objects if name not in available]
    config = dataclasses.replace(config, objects=available)
    impairment = RunFolder(folders[f"glove/{available[0]}"]).load_config().impairment
    stages = _Stages(out, total=len(folders) + len(available) + 1)  # copies, evaluations, report
    keys = {stage: stages.run(stage, _folder_key(folder), lambda s=stage, f=folder: _copy_model(f, out / s),
                              fields={"model": str(folder)})["key"] for stage, folder in folders.items()}
    evaluations = {name: _evaluation_stage(stages, config, out, name, keys[f"glove/{name}"]) for name in available}
    results = _results(config, stages.record, evaluations, impairment, out)
    return _finish(stages, config, out, {**results, "objects_without_models": missing, "from_models": str(models)})


def _check_model_inputs(folder: Path) -> None:
    """Every reference and upstream run a committed model names exists."""
    config = RunFolder(folder).load_config()
    for path in [*config.references, config.init_from, config.hand_run]:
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


def _prior_references(config: PipelineConfig, references: dict[str, list[Path]]) -> list[Path]:
    """The prior's set: every reference of the prior objects, less the one Fig. 5 keeps unseen (the
    first object's last recorded sequence, when it has more than one)."""
    chosen = [p for o in (config.prior_objects or config.objects) for p in references[o]]
    first = references[config.objects[0]]
    if config.references != "synthetic" and len(first) > 1:
        chosen = [p for p in chosen if p != first[-1]]
    return chosen


def _stage_references(stages: _Stages, config: PipelineConfig, out: Path) -> dict[str, list[Path]]:
    folder = out / "references"
    objects = tuple(dict.fromkeys(config.objects + config.prior_objects))
    inputs = "synthetic, unseen precision grasp" if config.references == "synthetic" else file_digest(_reference_files(config))
    settings = load_grasp_settings(config.grasp_settings) if config.grasp_settings is not None else None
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
            for name, kind in [(name, "power") for name in objects] + [(config.objects[0], "precision")]:
                reference = synthesize(name, kind)
                target = folder / ("unseen/" if kind == "precision" else "") / f"{name}-synthetic-{kind}.npz"
                (grasp(reference) if grasp else reference).save(target)
            return {"files": len(list(folder.glob("*.npz")))}
        results, skipped = import_references(_reference_files(config), folder, progress=False, grasp=grasp)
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


def _settings(config: PipelineConfig, stage: str) -> TrainingSettings:
    """The learner settings of a training stage of ``config`` (the glove's learner is its own)."""
    return TrainingSettings(ppo=config.glove_ppo if stage == "glove" else config.ppo, n_envs=config.n_envs, seed=config.seed,
                            checkpoint_every=config.checkpoint_every, eval_every=config.eval_every)


def _run_config(config: PipelineConfig, stage: str, references: list[Path], steps: int, **inputs) -> RunConfig:
    """A training stage's run config: the registry's stage with the pipeline's task and learner (the glove's:
    its effort term); the manipulation runs name the task when they run it as registered."""
    spec = STAGES[stage]
    tracking = spec.tracking(config.tracking)
    if stage == "glove":
        tracking = GloveTask(config.glove, config.glove_effort_weight).tracking(tracking)
    task = TASKS[config.task]
    as_registered = stage == "manipulation" and tracking == task.tracking and config.ppo == task.settings.ppo
    return spec.run_config(references, steps, _settings(config, stage), tracking,
                           **({"task": config.task} if as_registered else {}), **inputs)


def _train(stages: _Stages, name: str, run_dir: Path, run_config: RunConfig, upstream: str | None = None,
           after: tuple[str, ...] = ("references",)) -> str:
    """Run (or skip, or resume) one training stage; returns its key."""
    spec = STAGES[run_config.stage]
    key = spec.key(run_config, upstream)
    stages.run(name, key, lambda: _train_stage(run_dir, run_config, key), after, spec.key_fields(run_config))
    return key


def _stage_transfer(stages: _Stages, config: PipelineConfig, out: Path, prior_key: str) -> None:
    reference = _transfer_reference(config, out)
    for variant, init_from in (("with-prior", str(out / "prior")), ("scratch", None)):
        run_config = dataclasses.replace(_run_config(config, "manipulation", [reference], config.transfer_steps,
                                                     init_from=init_from), eval_every=max(config.transfer_steps // 4, 1))
        _train(stages, f"transfer/{variant}", out / "transfer" / variant, run_config, prior_key if init_from else None,
               ("references", "prior") if init_from else ("references",))


def _stage_impairment(out: Path, impairment: Impairment, glove: GloveConfig) -> dict:
    from exoglove.sim.glove_probe import probe_glove

    probe = probe_glove(impairment, glove)
    write_json(out / "impairment" / "probe.json", probe)
    write_json(out / "impairment" / "impairment.json", dataclasses.asdict(impairment))
    return {}


def _object_stages(stages: _Stages, config: PipelineConfig, out: Path, name: str, reference: Path,
                   prior_key: str, impairment: Impairment) -> dict:
    manipulation_dir, glove_dir = out / "manipulation" / name, out / "glove" / name
    manip_key = _train(stages, f"manipulation/{name}", manipulation_dir, _run_config(
        config, "manipulation", [reference], config.manipulation_steps, init_from=str(out / "prior")), prior_key,
        ("references", "prior"))
    glove_key = _train(stages, f"glove/{name}", glove_dir, _run_config(
        config, "glove", [reference], config.glove_steps, hand_run=str(manipulation_dir), impairment=impairment,
        glove=config.glove), manip_key, (f"manipulation/{name}",))
    return _evaluation_stage(stages, config, out, name, glove_key)


def _evaluation_stage(stages: _Stages, config: PipelineConfig, out: Path, name: str, glove_key: str) -> dict:
    """Evaluate ``out/glove/<name>`` under every condition; returns its ``conditions.json``."""
    from exoglove.evaluation.conditions import evaluate_conditions

    glove_dir = out / "glove" / name
    stages.run(f"evaluation/{name}", digest(glove_key, config.trials),
               lambda: {"result": evaluate_conditions(glove_dir, config.trials)}, (f"glove/{name}",),
               {"trials": config.trials})
    conditions = glove_dir / "conditions.json"
    return read_json(conditions) if conditions.is_file() else {}


def _results(config: PipelineConfig, record: dict, evaluations: dict, impairment: Impairment, out: Path) -> dict:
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
    curves = {"prior": out / "prior" / "learning_curve.csv",
              "unseen, with prior": out / "transfer" / "with-prior" / "learning_curve.csv",
              "unseen, scratch": out / "transfer" / "scratch" / "learning_curve.csv"}
    for name in config.objects:
        curves[f"manipulation {name}"] = out / "manipulation" / name / "learning_curve.csv"
        curves[f"glove {name}"] = out / "glove" / name / "learning_curve.csv"
    series = {name: dict(np.load(out / "glove" / name / SERIES_FILE)) for name in config.objects}
    dt_s = results["objects"][config.objects[0]]["dt_s"]
    first = config.objects[0]
    pngs = {
        "Learning curves": figures.learning_curves(curves, report_dir / "learning_curves.png"),
        "Fig. 5: unseen reference, with and without the prior": figures.prior_transfer(
            out / "transfer" / "with-prior" / "learning_curve.csv", out / "transfer" / "scratch" / "learning_curve.csv",
            report_dir / "fig5_prior_transfer.png"),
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
