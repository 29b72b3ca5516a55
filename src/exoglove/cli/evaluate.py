"""Evaluation and the main job: ``exoglove evaluate``, ``exoglove run``, ``exoglove sweep``, ``exoglove figures``."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Annotated, Union

import tyro

from exoglove.errors import UserError
from exoglove.files import check_writable_folder

from exoglove.sim.scene import PhysicsConfig
from exoglove.training.runs import RunFolder


def _physics_over_run(run_dir: Path, options: PhysicsConfig) -> PhysicsConfig | None:
    """The run's physics with the options set in ``options`` (those not at their default) laid over;
    ``None`` when none is set."""
    default = PhysicsConfig()
    changed = {f.name: getattr(options, f.name) for f in dataclasses.fields(PhysicsConfig)
               if getattr(options, f.name) != getattr(default, f.name)}
    if not changed:
        return None
    return dataclasses.replace(RunFolder(run_dir).load_config().tracking.scene.physics, **changed)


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
        from exoglove.evaluation.recovery import describe_recovery
        from exoglove.pipeline import describe_plan, load_run_config, run_job

        config = load_run_config(self.config, self.budget_scale, self.objects, self.references)
        result = run_job(config, self.out, plan=self.plan, from_models=self.from_models)
        if self.plan:
            print(json.dumps(result) if self.json else describe_plan(result))
        else:
            print(f"{self.out / 'report.html'}: {describe_recovery(result['recovery'])}")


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
