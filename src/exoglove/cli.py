"""The ``exoglove`` command line: typed configs, one dataclass per command (tyro)."""

from __future__ import annotations

import dataclasses
import json
import logging
import sys
from pathlib import Path
from typing import Annotated, Literal, Union

import tyro

from exoglove.errors import UserError
from exoglove.envs.tracking import RESIDUAL_SCENE, TrackingConfig
from exoglove.files import check_writable_folder
from exoglove.references.grasp_config import METHOD_GRASP, GraspConfig, GraspSearchConfig, load_grasp_settings

from exoglove.sim.glove import GloveConfig
from exoglove.sim.impairment import load_impairment
from exoglove.sim.scene import MountReach, PhysicsConfig
from exoglove.training.mjx_ppo import BraxPPOConfig
from exoglove.training.runs import RunConfig, RunFolder, TrainingSettings
from exoglove.training.stages import STAGES
from exoglove.training.tasks import GloveTask, TaskName, glove_run_settings


def _refuse_flags_the_table_sets(grasp: GraspConfig, settings) -> None:
    """A grasp flag given beside ``--grasp-settings`` for a field the table sets would be silently overridden."""
    table, default = set(settings.common).union(*map(set, settings.sequences.values())), METHOD_GRASP
    for field in dataclasses.fields(GraspConfig):
        if field.name in table and getattr(grasp, field.name) != getattr(default, field.name):
            raise UserError(f"--{field.name.replace('_', '-')} is set by the grasp settings {settings.source} "
                            f"(which are laid over the flags); drop the flag or edit a copy of the table")


@dataclasses.dataclass(frozen=True)
class ReferenceImport:
    """Import recordings (DexYCB trajectory npz, raw DexYCB sequence folders, MyoDex npz), retarget
    them onto the MyoHand, make each grasp executable (its settings searched with the oracles in the loop,
    ``exoglove.envs.grasp_search``) and write one reference npz each. A recording that cannot be used is
    refused with its reason and the batch goes on; the last line sums up."""

    src: tyro.conf.Positional[tuple[Path, ...]]
    """Files or folders to import; the format of each is detected."""
    out: Path
    """Folder for the reference files."""
    json: bool = False
    """Print one JSON object per reference instead of a table."""
    strict: bool = False
    """Refuse the batch at the first recording that cannot be imported (an object without a simulation
    model: before anything is written); by default such recordings are named and the batch goes on."""
    executable: bool = True
    """Make each grasp executable after the keypoint IK (fingers on the object, not through it; see
    ``exoglove.references.grasp``); ``--no-executable``: the keypoint-IK reference alone."""
    search: bool = True
    """Search the grasp settings per recording (candidates over the settings below, scored by penetration,
    replay, torque PD and CMC, accepted only where they pass under perturbation); ``--no-search``: the
    settings below as they are."""
    grasp: GraspConfig = METHOD_GRASP
    """Settings of the executable-grasp stage (the base every searched candidate is laid over)."""
    grasp_search: GraspSearchConfig = GraspSearchConfig()
    """Settings of the grasp search."""
    grasp_settings: str | None = None
    """Per-sequence executable-grasp settings laid over the ones above instead of a search (implies
    ``--no-search``; a flag for a field the table sets is refused): ``checked`` (the packaged table of
    session 9, found by hand on the developers' machine) or a JSON file of the same form
    (``{"common": {...}, "sequences": {"<object>-<sequence>": {...}}}``)."""

    def run(self) -> None:
        from exoglove.references.importing import import_references, import_summary, settings_stage

        if not self.src:
            raise UserError("reference import needs at least one SRC file or folder")
        if self.grasp != METHOD_GRASP and not self.executable:
            raise UserError("the executable-grasp settings (e.g. --approach-lift-clearance-m) need --executable")
        if self.grasp_settings is not None and not self.executable:
            raise UserError("--grasp-settings needs --executable")
        self.grasp.check()
        self.grasp_search.check()
        settings = load_grasp_settings(self.grasp_settings) if self.grasp_settings is not None else None
        if settings is not None:
            _refuse_flags_the_table_sets(self.grasp, settings)
        check_writable_folder(self.out)
        from exoglove.references.penetration import MAX_PENETRATION_M

        stage = None
        if self.executable and (settings is not None or not self.search):
            stage = settings_stage(self.grasp, settings)
        elif self.executable:
            from exoglove.envs.grasp_search import search_stage

            stage = search_stage(self.grasp, self.grasp_search)
        results, skipped = import_references(list(self.src), self.out, progress=not self.json, strict=self.strict,
                                             grasp=stage)
        if not results:
            if len(skipped) == 1 and skipped[0].object_name is None:
                raise UserError(f"{skipped[0].source}: {skipped[0].reason}")
            raise UserError(f"nothing imported from {', '.join(map(str, self.src))}: {import_summary(results, skipped)}")
        for skip in skipped:
            print(skip.message, file=sys.stderr)
        for result in results:
            if result.penetrates:
                hint = "" if self.executable else ", or import without --no-executable"
                print(f"{result.path}: warning: the hand sits {result.penetration.max_m * 1000:.1f} mm inside the object "
                      f"(a checked reference: <= {MAX_PENETRATION_M * 1000:.0f} mm); see `exoglove reference check`{hint}",
                      file=sys.stderr)
            if result.executable is False:
                print(f"{result.path}: warning: no searched grasp passes every perturbed check (its candidates' scores: "
                      f"`exoglove reference check {result.path}`)", file=sys.stderr)
        for result in results:
            summary = result.summary()
            if self.json:
                print(json.dumps(summary), flush=True)
            else:
                error = summary["retarget_error_m"]
                print(f"{summary['name']}: {summary['frames']} frames, retarget error median "
                      f"{error['median'] * 100:.2f} cm, p95 {error['p95'] * 100:.2f} cm -> {summary['path']}")
        print(import_summary(results, skipped), file=sys.stderr)


@dataclasses.dataclass(frozen=True)
class ReferenceCheck:
    """Check that references are executable: hand–object penetration, and the success and lift-phase
    success of the kinematic-replay, joint-torque PD and computed-muscle-control oracles (healthy and
    sarcopenic hand; see ``exoglove.envs.oracles``, ``exoglove.envs.cmc``)."""

    files: tyro.conf.Positional[tuple[Path, ...]]
    """Reference npz files or folders of them."""
    json: bool = False
    """Print one JSON object per reference."""
    kp: float = 5.0
    """Finger stiffness of the torque-PD oracle (N·m/rad)."""
    kd: float = 0.02
    """Finger damping of the torque-PD oracle (N·m·s/rad)."""
    squeeze_rad: float = 0.1
    """Flexion offset of the torque-PD oracle's targets while the reference touches the object."""
    mount: Literal["actuated", "positioner"] = RESIDUAL_SCENE["mount"]
    """The arm mount CMC runs on (replay and torque PD make it kinematic); default the residual task's."""
    mount_reach: MountReach = RESIDUAL_SCENE["mount_reach"]
    """The arm mount's joint ranges: myodm's (``model``), or widened to its actuators' control ranges (what
    the searched grasps are solved for); default the residual task's."""
    contact: Literal["myodm", "grip"] = RESIDUAL_SCENE["contact"]
    """Contact friction: MyoSuite's, or ``grip`` (elliptic cone, impratio 10; the residual task's)."""
    collision: Literal["mujoco", "mjx"] = "mujoco"
    """Collision geometry: myodm's, or ``mjx`` (fingertip spheres, a table plane; what MJX can run)."""
    physics: PhysicsConfig = PhysicsConfig()
    """Solver options (default: myodm's physics as it is)."""

    def run(self) -> None:
        from exoglove.envs.check import check_reference, search_table
        from exoglove.evaluation.recovery import percent
        from exoglove.references.motion import ReferenceMotion

        for path in _reference_files(self.files):
            task = TrackingConfig(mount=self.mount, mount_reach=self.mount_reach, contact=self.contact,
                                  collision=self.collision, physics=self.physics)
            result = check_reference(ReferenceMotion.load(path), self.kp, self.kd, self.squeeze_rad, task)
            if self.json:
                print(json.dumps(result), flush=True)
                continue
            oracles = "; ".join(f"{name} {percent(o['success_rate'])} (lift-phase {percent(o['lift_success_rate'])})"
                                for name, o in result["oracles"].items())
            print(f"{result['name']}: penetration max {result['penetration_m']['max'] * 1000:.1f} mm, p95 "
                  f"{result['penetration_m']['p95'] * 1000:.1f} mm, {result['contacts_per_step']:.1f} contacts; {oracles}",
                  flush=True)
            if result["grasp_search"]:
                print(search_table(result["grasp_search"]), flush=True)


@dataclasses.dataclass(frozen=True)
class ReferenceSynth:
    """Write a synthetic reference (approach, grasp, lift 0.2 m, hold) for a catalogued object."""

    object: tyro.conf.Positional[str]
    """YCB object name, e.g. 005_tomato_soup_can."""
    out: Path
    """Reference file to write (.npz)."""
    grasp: Literal["power", "precision"] = "power"
    """Grasp type of the script."""

    def run(self) -> None:
        from exoglove.references.synthetic import synthesize

        reference = synthesize(self.object, self.grasp)
        print(f"{reference.name}: {reference.frames} frames -> {reference.save(self.out)}")


@dataclasses.dataclass(frozen=True)
class ReferenceShow:
    """Plot a reference's trajectories and render its retargeted hand (set MUJOCO_GL, see docs/guide.md)."""

    file: tyro.conf.Positional[Path]
    """Reference file (.npz)."""
    png: Path
    """Figure to write."""
    frame: int | None = None
    """Frame to render (default: 10 frames after pregrasp)."""

    def run(self) -> None:
        from exoglove.references.motion import ReferenceMotion
        from exoglove.references.plot import show

        print(show(ReferenceMotion.load(self.file), self.png, self.frame))


@dataclasses.dataclass(frozen=True)
class DataFetch:
    """Download a dataset by pinned URL and verify its checksums."""

    dataset: tyro.conf.Positional[Literal["dexycb-subject01"]]
    """Dataset to fetch."""
    out: Path = Path("data")
    """Folder the dataset goes into (a sub-folder named after it)."""
    base_url: str | None = None
    """Mirror to download from instead of the pinned URL (same file names)."""

    def run(self) -> None:
        from exoglove.references.fetch import fetch, manifest

        print(f"Licence: {manifest(self.dataset)['licence']}")
        paths = fetch(self.dataset, self.out / self.dataset, self.base_url)
        print(f"{len(paths)} files verified in {self.out / self.dataset}")


@dataclasses.dataclass(frozen=True)
class DataVerify:
    """Check a local copy of a dataset against the pinned checksums."""

    dataset: tyro.conf.Positional[Literal["dexycb-subject01"]]
    """Dataset to check."""
    folder: tyro.conf.Positional[Path]
    """Folder holding the dataset's files."""

    def run(self) -> None:
        from exoglove.references.fetch import verify

        print(f"{len(verify(self.dataset, self.folder))} files verified in {self.folder}")


@dataclasses.dataclass(frozen=True)
class _TrainRun:
    steps: int
    """Total environment steps (with --resume: the new total)."""
    out: Path
    """Run folder."""
    resume: bool = False
    """Continue the run in --out from its newest checkpoint."""
    training: TrainingSettings = TrainingSettings()
    """How the run learns (the stage's defaults: ``exoglove.training.stages.STAGES``)."""

    def run_config(self) -> RunConfig:
        raise NotImplementedError

    def run(self) -> None:
        from exoglove.training.train import train

        check_writable_folder(self.out)
        config = None if self.resume and (self.out / "config.json").is_file() else self.run_config()
        folder = train(self.out, config or dataclasses.replace(RunFolder(self.out).load_config(), steps=self.steps),
                       resume=self.resume)
        print(f"{folder.path}: trained to {folder.load_config().steps} steps -> {folder.final_model}")


def _reference_files(sources: tuple[Path, ...], import_to: Path | None = None) -> tuple[str, ...]:
    """The reference files of ``sources``. With ``import_to``, recordings in any importable format
    (DexYCB, ViViDex, MyoDex) are accepted too: they are imported there first, as ``reference import``
    does (everything is read and checked before anything is written)."""
    from exoglove.references.importing import expand_sources, import_references
    from exoglove.references.motion import is_reference_file

    paths = expand_sources(list(sources))
    if not paths:
        raise UserError(f"no reference files in {', '.join(map(str, sources))}")
    recordings = [p for p in paths if not is_reference_file(p)]
    if recordings and import_to is None:
        raise UserError(f"{recordings[0]}: not an exoglove reference; import it first (exoglove reference import)")
    imported = {}
    if recordings:
        results, _ = import_references(recordings, import_to, progress=False, strict=True)
        imported = dict(zip(recordings, (r.path for r in results)))
    return tuple(str(Path(imported.get(p, p)).resolve()) for p in paths)


@dataclasses.dataclass(frozen=True)
class TrainPrior(_TrainRun):
    """Train the behaviour prior on many references at once (R_demo, random phases, 3% obs noise)."""

    references: tuple[Path, ...] = ()
    """Reference npz files or folders of them; recordings (DexYCB, ViViDex, MyoDex) are imported into
    ``--out``/references first."""
    training: TrainingSettings = STAGES["prior"].settings
    """How the run learns."""
    tracking: TrackingConfig = STAGES["prior"].tracking()
    """The task."""

    def run_config(self) -> RunConfig:
        references = _reference_files(self.references, self.out / "references")
        return STAGES["prior"].run_config(references, self.steps, self.training, self.tracking)


@dataclasses.dataclass(frozen=True)
class TrainManipulation(_TrainRun):
    """Fine-tune a policy for one object–trajectory pair (R_demo + R_obj), from the prior if given."""

    references: tuple[Path, ...] = ()
    """Reference npz file (or folder) of the object–trajectory pair; a recording (DexYCB, ViViDex,
    MyoDex) is imported into ``--out``/references first."""
    init_from: Path | None = None
    """Run folder of the behaviour prior to start from."""
    training: TrainingSettings = STAGES["manipulation"].settings
    """How the run learns."""
    tracking: TrackingConfig = STAGES["manipulation"].tracking()
    """The task."""
    task: TaskName | None = None
    """A named task (``exoglove.training.tasks.TASKS``) whose task and learner settings this run takes:
    ``residual`` (the method that lifts) or ``paper`` (the paper's task as written); the other flags given
    change single fields of it."""
    backend: Literal["cpu", "mjx"] = "cpu"
    """``cpu``: SB3 PPO on MuJoCo C; ``mjx``: Brax PPO on MJX (JAX's device; needs ``--collision mjx``),
    the policy exported to the same run-folder format."""
    brax: BraxPPOConfig = BraxPPOConfig()
    """Brax PPO settings (``--backend mjx`` only)."""

    def run(self) -> None:
        if self.backend == "cpu":
            return super().run()
        from exoglove.training.mjx_ppo import train_mjx

        if self.resume:
            raise UserError("--resume is not supported with --backend mjx; train into a new --out")
        check_writable_folder(self.out)
        folder, _ = train_mjx(self.out, self.run_config(), self.brax)
        print(f"{folder.path}: trained to {folder.load_config().steps} steps on MJX -> {folder.final_model}")

    def run_config(self) -> RunConfig:
        init_from = str(self.init_from.resolve()) if self.init_from else None
        if init_from:
            RunFolder(init_from).policy_files()  # before any reference is imported into --out
        tracking, training = self.tracking, self.training
        if self.task is not None:
            from exoglove.training.tasks import task_run_settings

            tracking, training = task_run_settings(self.task, tracking, training)
        references = _reference_files(self.references, self.out / "references")
        return STAGES["manipulation"].run_config(references, self.steps, training, tracking, init_from=init_from,
                                                 task=self.task)


@dataclasses.dataclass(frozen=True)
class TrainGlove(_TrainRun):
    """Train the exoglove controller on the impaired hand, the hand run's policy frozen. The glove design,
    its effort term and its learner are the hand run's named task's (``exoglove.training.tasks``; the
    paper's glove for a run without one); a flag given changes that one field."""

    hand: Path = Path("runs/manipulation")
    """Manipulation run whose policy drives the hand."""
    impairment: str = "sarcopenia"
    """Impairment profile name (healthy, sarcopenia) or YAML file."""
    glove: GloveConfig = GloveTask().glove
    """The glove design."""
    glove_effort_weight: float = GloveTask().effort_weight
    """Reward per newton of the summed cable force (negative, e.g. -0.01, penalises the glove's effort);
    the rest of the task is the hand run's."""
    training: TrainingSettings = GloveTask().settings
    """How the run learns."""

    def run_config(self) -> RunConfig:
        hand = RunFolder(self.hand).load_config()
        glove = glove_run_settings(hand.task, GloveTask(self.glove, self.glove_effort_weight, self.training))
        return STAGES["glove"].run_config(hand.references, self.steps, glove.settings, glove.tracking(hand.tracking),
                                          hand_run=str(self.hand.resolve()), impairment=load_impairment(self.impairment),
                                          glove=glove.glove)


@dataclasses.dataclass(frozen=True)
class TrainCommands:
    """Train PPO policies."""

    command: Union[
        Annotated[TrainPrior, tyro.conf.subcommand("prior")],
        Annotated[TrainManipulation, tyro.conf.subcommand("manipulation")],
        Annotated[TrainGlove, tyro.conf.subcommand("glove")],
    ]


def _physics_over_run(run_dir: Path, options: PhysicsConfig) -> PhysicsConfig | None:
    """The run's physics with the options set in ``options`` (those not at their default) laid over;
    ``None`` when none is set."""
    default = PhysicsConfig()
    changed = {f.name: getattr(options, f.name) for f in dataclasses.fields(PhysicsConfig)
               if getattr(options, f.name) != getattr(default, f.name)}
    if not changed:
        return None
    return dataclasses.replace(RunFolder(run_dir).load_config().tracking.physics, **changed)


@dataclasses.dataclass(frozen=True)
class Evaluate:
    """Success rate of a run's policy over deterministic trials (the paper's Table I)."""

    run_dir: tyro.conf.Positional[Path]
    """Run folder."""
    trials: int = 30
    """Trials per reference (seeds 0..trials-1)."""
    conditions: str | None = None
    """For a glove run: comma-separated conditions among healthy, impaired, assisted."""
    model: str = "final"
    """Which policy: ``final``, ``latest`` (the newest intact checkpoint) or a checkpoint file."""
    json: bool = False
    """Print the result as one JSON object."""
    physics: PhysicsConfig = PhysicsConfig()
    """Physics options to check the policy on: each one set here replaces the run's own (the result then
    is not written to the run's evaluation.json); default: the run's physics."""
    robustness: bool = False
    """Score the policy under a fixed set of perturbations instead (object mass and friction ±20%, 3%
    observation noise, the reference re-imported from jittered keypoints; ``exoglove.evaluation.robustness``),
    written to the run's robustness.json."""

    def run(self) -> None:
        from exoglove.evaluation.evaluate import describe

        if self.trials < 1:
            raise UserError(f"--trials must be >= 1, got {self.trials}")
        if self.robustness:
            if self.conditions:
                raise UserError("--robustness scores a hand policy; it does not take --conditions")
            from exoglove.evaluation.robustness import describe_robustness, evaluate_robustness

            result = evaluate_robustness(self.run_dir, self.trials, self.model)
            print(json.dumps(result) if self.json else "\n".join(describe_robustness(result)))
            return
        physics = _physics_over_run(self.run_dir, self.physics)
        if physics is not None and self.conditions:
            raise UserError("--solver-tolerance applies to a run's own evaluation, not to --conditions")
        if self.conditions:
            from exoglove.evaluation.conditions import evaluate_conditions

            result = evaluate_conditions(self.run_dir, self.trials, tuple(self.conditions.split(",")), self.model)
        else:
            from exoglove.evaluation.evaluate import evaluate_run

            result = evaluate_run(self.run_dir, self.trials, which=self.model, physics=physics)
        print(json.dumps(result) if self.json else "\n".join(describe(result)))


@dataclasses.dataclass(frozen=True)
class Run:
    """The main job: reference -> prior -> manipulation -> impairment -> glove -> evaluation -> report."""

    config: str = "demo"
    """``demo`` (the method offline, small budgets), ``paper`` (the method on DexYCB subject-01, budgets for a 2-core
    machine), ``paper-faithful`` (the paper's own set-up, 26M env steps per stage) or a YAML file (its ``task:`` first)."""
    out: Path = Path("runs/demo")
    """Run folder (continued if it exists: unchanged stages are skipped)."""
    budget_scale: float = 1.0
    """Multiply every training budget and the trial count."""
    objects: tuple[str, ...] = ()
    """Objects to run (default: the config's)."""
    references: Path | None = None
    """Folder of DexYCB-derived files instead of the config's reference source."""
    plan: bool = False
    """Only say which stages would run or be skipped, and why (changed key fields); run and write nothing."""
    json: bool = False
    """With --plan: print the plan as one JSON object."""
    from_models: Path | None = None
    """Train nothing: the report from the committed run folders in this folder (e.g. ``models``: prior,
    transfer/, manipulation/<object>[/<reference>], glove/<object>[/<reference>]), every number evaluated again."""

    def run(self) -> None:
        from exoglove.pipeline import load_config, run_from_models, run_pipeline

        config = load_config(self.config).scaled(self.budget_scale)
        if self.objects:
            config = dataclasses.replace(config, objects=self.objects)
        if self.references is not None:
            config = dataclasses.replace(config, references=str(self.references))
        from exoglove.evaluation.recovery import describe_recovery

        if self.from_models is not None and self.plan:
            raise UserError("--plan and --from-models do not go together (--from-models trains nothing)")
        if self.plan:
            plan = run_pipeline(config, self.out, plan=True)
            print(json.dumps(plan) if self.json else
                  "\n".join(f"{s['action']:4}  {s['name']}: {s['reason']}" for s in plan["stages"]))
            return
        results = run_from_models(config, self.out, self.from_models) if self.from_models is not None \
            else run_pipeline(config, self.out)
        print(f"{self.out / 'report.html'}: {describe_recovery(results['recovery'])}")


@dataclasses.dataclass(frozen=True)
class Sweep:
    """Many runs at once (patients × objects × glove designs × seeds) as Ray tasks: each point is an
    ordinary run folder under OUT/points/, stages shared by several points run once, finished points
    are skipped; writes sweep.csv, sweep.json, the recovery curves and sweep.html."""

    spec: tyro.conf.Positional[Path]
    """Sweep file: ``base`` (demo, paper or a YAML file), ``grid`` (dotted config fields -> lists of values,
    e.g. ``glove.contraction_force_limit_n: [20, 40]``, ``impairment.everything: [0.3, 0.7]``), ``points``
    (a list of explicit overrides)."""
    out: Path = Path("runs/sweep")
    """Sweep folder (continued if it exists: finished points are skipped)."""
    address: str | None = None
    """An existing Ray cluster (``auto``, ``ray://HOST:10001``); default: a local Ray on this machine."""
    cpus: int | None = None
    """Local Ray only: CPUs it may use (default: the available cores)."""
    cpus_per_task: int = 2
    """CPUs each point's task takes: its physics (mujoco.rollout), torch and renderer threads."""
    max_concurrent: int | None = None
    """Points in flight at most (default: as many as the free CPUs allow)."""
    budget_scale: float = 1.0
    """Multiply every point's training budgets and trial count."""

    def run(self) -> None:
        from exoglove.sweep import SweepOptions, run_sweep
        from exoglove.sweep.engine import Engine

        engine = Engine(self.address, self.cpus, self.cpus_per_task, self.max_concurrent)
        try:
            rows = run_sweep(self.spec, self.out, SweepOptions(engine, self.budget_scale))
        except KeyboardInterrupt:
            print(f"exoglove sweep: stopped; {self.out / 'sweep.json'} has the finished points, the same command "
                  "finishes the rest", file=sys.stderr)
            sys.exit(130)
        failed = [row["point"] for row in rows if row["status"] == "failed"]
        print(f"{self.out / 'sweep.html'}: {len(rows)} points, {len(failed)} failed"
              + (f" ({', '.join(failed)}; see each point's sweep.log)" if failed else ""))
        if failed:
            sys.exit(1)


@dataclasses.dataclass(frozen=True)
class FigureCurves:
    """Learning curves (evaluation success rate vs environment steps) of training runs, one PNG."""

    runs: tyro.conf.Positional[tuple[Path, ...]]
    """Run folders."""
    png: Path
    """Figure to write."""

    def run(self) -> None:
        from exoglove.evaluation.figures import learning_curves

        print(learning_curves({run.name: RunFolder(run).learning_curve for run in self.runs}, self.png))


@dataclasses.dataclass(frozen=True)
class FigureTransfer:
    """The paper's Fig. 5: demo error vs steps on an unseen reference, with and without the prior."""

    with_prior: Path
    """Run started from the prior."""
    scratch: Path
    """Run started from scratch, same reference, budget and seed."""
    png: Path
    """Figure to write."""

    def run(self) -> None:
        from exoglove.evaluation.figures import prior_transfer

        print(prior_transfer(RunFolder(self.with_prior).learning_curve, RunFolder(self.scratch).learning_curve,
                             self.png))


@dataclasses.dataclass(frozen=True)
class FigureVideos:
    """Videos of a glove run's three conditions (healthy, impaired, assisted): the hand, the object and
    the reference object as a translucent ghost (set MUJOCO_GL, see docs/guide.md)."""

    glove_run: tyro.conf.Positional[Path]
    """Glove run folder (its hand run's policy drives the hand)."""
    out: Path
    """Folder for healthy.webm, impaired.webm, assisted.webm."""
    seconds: float = 3.0
    """Length of each video."""
    seed: int = 0
    """Trial seed (the evaluation's trial of that number)."""

    def run(self) -> None:
        from exoglove.evaluation.conditions import condition_videos

        if self.seconds <= 0:
            raise UserError(f"--seconds must be > 0, got {self.seconds}")
        check_writable_folder(self.out)
        for condition, path in condition_videos(self.glove_run, self.out, self.seconds, self.seed).items():
            print(f"{condition}: {path}")


@dataclasses.dataclass(frozen=True)
class FigureCommands:
    """Figures from run folders."""

    command: Union[Annotated[FigureCurves, tyro.conf.subcommand("curves")],
                   Annotated[FigureTransfer, tyro.conf.subcommand("transfer")],
                   Annotated[FigureVideos, tyro.conf.subcommand("videos")]]


@dataclasses.dataclass(frozen=True)
class BenchEnv:
    """Measure env steps/s side by side: raw mj_step, exoglove's env, MyoSuite's TrackEnv, the vec env;
    with ``--backend mjx``, the MJX task on the JAX device: throughput, compile time and parity with
    the CPU env."""

    steps: int = 600
    """Control steps per measurement."""
    rounds: int = 3
    """Interleaved rounds; the median is reported."""
    n_envs: int = 16
    """Environments in the vectorised measurement."""
    json: bool = False
    """Print the result as one JSON object."""
    backend: Literal["cpu", "mjx"] = "cpu"
    """``cpu``: the CPU measurements above; ``mjx``: the MJX task (``--batch-sizes``, ``--mjx-steps``)."""
    batch_sizes: tuple[int, ...] = (8,)
    """MJX: batch sizes to measure (each compiles once)."""
    mjx_steps: int = 5
    """MJX: control steps per throughput measurement."""
    parity_steps: int = 5
    """MJX: control steps of the parity rollout against the CPU env."""
    reference: Path | None = None
    """MJX: reference npz to run (default: the tomato can's synthetic reference)."""

    def run(self) -> None:
        if self.backend == "mjx":
            if min(self.batch_sizes, default=0) < 1 or self.mjx_steps < 1 or self.parity_steps < 1:
                raise UserError("--batch-sizes (at least one), --mjx-steps and --parity-steps must be >= 1")
            from exoglove.envs.mjx_speed import benchmark_mjx
            from exoglove.training.mjx_ppo import require_jax

            require_jax()
            result = benchmark_mjx(self.batch_sizes, self.mjx_steps, self.parity_steps, reference=self.reference)
        else:
            from exoglove.envs.speed import benchmark_env

            result = benchmark_env(self.steps, self.rounds, self.n_envs)
        if self.json:
            print(json.dumps(result))
        else:
            for key, value in result.items():
                print(f"{key}: {value:.3f}" if isinstance(value, float) else f"{key}: {value}")


@dataclasses.dataclass(frozen=True)
class GloveProbe:
    """Settle the relaxed hand, pull each glove cable, print the PIP-to-wrist distances and forces."""

    impairment: str = "healthy"
    """Impairment profile name or YAML file."""
    force_limit: float | None = None
    """Force limit (N) of both finger cables (default: the glove's 40 N)."""
    json: bool = False
    """Print the result as one JSON object."""

    def run(self) -> None:
        from exoglove.sim.glove_probe import probe_glove

        glove = GloveConfig()
        if self.force_limit is not None:
            glove = dataclasses.replace(glove, contraction_force_limit_n=self.force_limit,
                                        extension_force_limit_n=self.force_limit)
        result = probe_glove(load_impairment(self.impairment), glove)
        print(json.dumps(result) if self.json else json.dumps(result, indent=2))


@dataclasses.dataclass(frozen=True)
class GloveShow:
    """Render the hand wearing the glove, relaxed and with the contraction cable pulled (set MUJOCO_GL)."""

    png: Path
    """Image to write (two views side by side)."""
    contraction: float = 1.0
    """Contraction command of the second view."""

    def run(self) -> None:
        from exoglove.sim.glove_render import render_glove

        print(render_glove(self.png, self.contraction))


@dataclasses.dataclass(frozen=True)
class GloveCommands:
    """The exoglove."""

    command: Union[Annotated[GloveProbe, tyro.conf.subcommand("probe")],
                   Annotated[GloveShow, tyro.conf.subcommand("show")]]


@dataclasses.dataclass(frozen=True)
class BenchTrain:
    """Measure PPO training throughput (env steps/s including updates) beside the vec env's and raw
    physics on one core, with their ratios to cores × raw."""

    steps: int = 16384
    """Environment steps of training to time."""
    n_envs: int = 16
    """Parallel environments."""
    rounds: int = 2
    """Interleaved rounds; the median is reported."""
    json: bool = False
    """Print the result as one JSON object."""
    physics: PhysicsConfig = PhysicsConfig()
    """Solver options of the benchmark's scene (default: myodm's physics as it is)."""
    task: Literal["prior", "residual", "glove"] = "prior"
    """``prior`` (plain muscles, synthetic tomato can), ``residual`` (the method's task, same reference) or ``glove``
    (the committed tomato-can hand frozen, sarcopenia; run from the repository root)."""

    def run(self) -> None:
        from exoglove.training.speed import benchmark_training

        result = benchmark_training(self.steps, self.n_envs, self.rounds, physics=self.physics, task=self.task)
        print(json.dumps(result) if self.json else "\n".join(f"{k}: {v}" for k, v in result.items()))


@dataclasses.dataclass(frozen=True)
class BenchCommands:
    """Benchmarks."""

    command: Union[
        Annotated[BenchEnv, tyro.conf.subcommand("env")],
        Annotated[BenchTrain, tyro.conf.subcommand("train")],
    ]


@dataclasses.dataclass(frozen=True)
class ReferenceCommands:
    """Reference motions: import, synthesise, show."""

    command: Union[
        Annotated[ReferenceImport, tyro.conf.subcommand("import")],
        Annotated[ReferenceCheck, tyro.conf.subcommand("check")],
        Annotated[ReferenceSynth, tyro.conf.subcommand("synth")],
        Annotated[ReferenceShow, tyro.conf.subcommand("show")],
    ]


@dataclasses.dataclass(frozen=True)
class DataCommands:
    """Datasets: fetch by pinned URL, verify checksums."""

    command: Union[
        Annotated[DataFetch, tyro.conf.subcommand("fetch")],
        Annotated[DataVerify, tyro.conf.subcommand("verify")],
    ]


Command = Union[
    Annotated[Run, tyro.conf.subcommand("run")],
    Annotated[Sweep, tyro.conf.subcommand("sweep")],
    Annotated[ReferenceCommands, tyro.conf.subcommand("reference")],
    Annotated[DataCommands, tyro.conf.subcommand("data")],
    Annotated[TrainCommands, tyro.conf.subcommand("train")],
    Annotated[Evaluate, tyro.conf.subcommand("evaluate")],
    Annotated[BenchCommands, tyro.conf.subcommand("bench")],
    Annotated[GloveCommands, tyro.conf.subcommand("glove")],
    Annotated[FigureCommands, tyro.conf.subcommand("figures")],
]


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``exoglove``: a user error (:class:`exoglove.errors.UserError`) prints one line
    and exits with status 2; anything else is a bug and shows its traceback (status 1)."""
    group = tyro.cli(Command, args=argv, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes))
    command = group
    while hasattr(command, "command"):
        command = command.command
    logging.basicConfig(level=logging.WARNING, format="exoglove: warning: %(message)s")
    try:
        command.run()
    except UserError as error:
        print(f"exoglove: error: {error}", file=sys.stderr)
        sys.exit(2)
    except Exception:
        print("exoglove: internal error (a bug: please report it with the traceback below)", file=sys.stderr)
        raise


if __name__ == "__main__":
    main()
