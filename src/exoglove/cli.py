"""The ``exoglove`` command line: typed configs, one dataclass per command (tyro)."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Annotated, Literal, Union

import tyro

from exoglove.references.motion import ReferenceFormatError
from exoglove.sim.objects import UnknownObjectError


@dataclasses.dataclass(frozen=True)
class ReferenceImport:
    """Import recordings (DexYCB trajectory npz, raw DexYCB sequence folders, MyoDex npz), retarget
    them onto the MyoHand and write one reference npz each."""

    src: tyro.conf.Positional[tuple[Path, ...]]
    """Files or folders to import; the format of each is detected."""
    out: Path
    """Folder for the reference files."""
    json: bool = False
    """Print one JSON object per reference instead of a table."""

    def run(self) -> None:
        from exoglove.references.importing import import_references

        if not self.src:
            raise ValueError("reference import needs at least one SRC file or folder")
        for result in import_references(list(self.src), self.out, progress=not self.json):
            summary = result.summary()
            if self.json:
                print(json.dumps(summary), flush=True)
            else:
                error = summary["retarget_error_m"]
                print(f"{summary['name']}: {summary['frames']} frames, retarget error median "
                      f"{error['median'] * 100:.2f} cm, p95 {error['p95'] * 100:.2f} cm -> {summary['path']}")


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
    """Plot a reference's trajectories and render its retargeted hand (set MUJOCO_GL, see README)."""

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
class BenchEnv:
    """Measure env steps/s side by side: raw mj_step, exoglove's env, MyoSuite's TrackEnv, the vec env."""

    steps: int = 600
    """Control steps per measurement."""
    rounds: int = 3
    """Interleaved rounds; the median is reported."""
    n_envs: int = 16
    """Environments in the vectorised measurement."""
    json: bool = False
    """Print the result as one JSON object."""

    def run(self) -> None:
        from exoglove.envs.speed import benchmark_env

        result = benchmark_env(self.steps, self.rounds, self.n_envs)
        if self.json:
            print(json.dumps(result))
        else:
            for key, value in result.items():
                print(f"{key}: {value:.3f}" if isinstance(value, float) else f"{key}: {value}")


@dataclasses.dataclass(frozen=True)
class BenchCommands:
    """Benchmarks."""

    command: Annotated[BenchEnv, tyro.conf.subcommand("env")]


@dataclasses.dataclass(frozen=True)
class ReferenceCommands:
    """Reference motions: import, synthesise, show."""

    command: Union[
        Annotated[ReferenceImport, tyro.conf.subcommand("import")],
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
    Annotated[ReferenceCommands, tyro.conf.subcommand("reference")],
    Annotated[DataCommands, tyro.conf.subcommand("data")],
    Annotated[BenchCommands, tyro.conf.subcommand("bench")],
]


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``exoglove``; user errors print one line and exit with status 2."""
    group = tyro.cli(Command, args=argv, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes))
    try:
        group.command.run()
    except (ReferenceFormatError, UnknownObjectError, ValueError, RuntimeError) as error:
        print(f"exoglove: error: {error}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
