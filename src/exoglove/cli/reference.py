"""Reference and dataset commands: ``exoglove reference import|check|synth|show``, ``exoglove data fetch|verify``."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Annotated, Literal, Union

import tyro

from exoglove.cli.typed import TYPED_FIELDS
from exoglove.errors import UserError
from exoglove.training.tasks import TASKS, TaskName, overlay
from exoglove.files import check_writable_folder
from exoglove.references.grasp_config import METHOD_GRASP, GraspConfig, GraspSearchConfig, load_grasp_settings

from exoglove.sim.scene import PhysicsConfig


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
    sarcopenic hand; see ``exoglove.envs.oracles``, ``exoglove.tasks.cmc``)."""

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
    task: TaskName = "residual"
    """The named task whose scene the oracles run on (its arm mount and reach, contacts, collision geometry, physics;
    replay and torque PD make the mount kinematic): the residual task's by default, what the policies train on."""
    physics: PhysicsConfig = PhysicsConfig()
    """Solver options over the task's (default: the task's own, myodm's physics as it is)."""

    def run(self) -> None:
        from exoglove.envs.check import check_reference, search_table
        from exoglove.evaluation.recovery import percent
        from exoglove.references.importing import reference_files
        from exoglove.references.motion import ReferenceMotion

        task = TASKS[self.task].tracking  # the solver flags a person typed laid over the task's physics
        task = task.with_fields(physics=overlay(task.scene.physics, self.physics, PhysicsConfig(), TYPED_FIELDS.get()))
        for path in reference_files(self.files):
            result = check_reference(ReferenceMotion.load(path), self.kp, self.kd, self.squeeze_rad, task)
            if self.json:
                print(json.dumps(result), flush=True)
                continue
            oracles = "; ".join(f"{name} {percent(o['success_rate'])} (lift-phase {percent(o['lift_success_rate'])})"
                                for name, o in result["oracles"].items())
            print(f"{result['name']}: penetration max {result['penetration_m']['max'] * 1000:.1f} mm, p95 "
                  f"{result['penetration_m']['p95'] * 1000:.1f} mm, {result['contacts_per_step']:.1f} contacts; {oracles}"
                  + ("" if result["thumb_torque_unmet_share"] is None
                     else f"; thumb holding torque unmet {result['thumb_torque_unmet_share']:.2f}")
                  + f"; static hold drift {' / '.join(f'{1000 * d:.0f}' for d in result['static_hold']['drift_m'])} mm "
                    f"({'held' if result['static_hold']['held'] else 'dropped'})", flush=True)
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
