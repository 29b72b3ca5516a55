"""The ``exoglove`` command line: typed configs, one dataclass per command (tyro)."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Annotated, Literal, Union

import tyro

from exoglove.envs.tracking import TrackingConfig, prior_config
from exoglove.references.motion import ReferenceFormatError
from exoglove.sim.objects import UnknownObjectError
from exoglove.training.ppo import PPOConfig
from exoglove.training.runs import RunConfig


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
class _Train:
    references: tuple[Path, ...]
    """Reference npz files or folders of them."""
    steps: int
    """Total environment steps (with --resume: the new total)."""
    out: Path
    """Run folder."""
    resume: bool = False
    """Continue the run in --out from its newest checkpoint."""
    n_envs: int = 16
    """Parallel environments."""
    seed: int = 0
    """Seed of environments and learner."""
    checkpoint_every: int = 50_000
    """Checkpoint interval (environment steps)."""
    eval_every: int = 0
    """Learning-curve evaluation interval (environment steps; 0: start and end only)."""
    eval_trials: int = 5
    """Trials per learning-curve evaluation."""
    ppo: PPOConfig = PPOConfig()
    """PPO hyperparameters."""

    stage = "prior"
    init_from = None

    def run_config(self) -> RunConfig:
        from exoglove.references.importing import expand_sources

        references = tuple(str(path.resolve()) for path in expand_sources(list(self.references)))
        if not references:
            raise ValueError(f"no reference files in {', '.join(map(str, self.references))}")
        init_from = str(Path(self.init_from).resolve()) if self.init_from else None
        return RunConfig(stage=self.stage, references=references, steps=self.steps, tracking=self.tracking,
                         ppo=self.ppo, n_envs=self.n_envs, seed=self.seed, checkpoint_every=self.checkpoint_every,
                         eval_every=self.eval_every, eval_trials=self.eval_trials, init_from=init_from)

    def run(self) -> None:
        from exoglove.training.train import train

        folder = train(self.out, self.run_config(), resume=self.resume)
        print(f"{folder.path}: trained to {folder.load_config().steps} steps -> {folder.final_model}")


@dataclasses.dataclass(frozen=True)
class TrainPrior(_Train):
    """Train the behaviour prior on many references at once (R_demo, random phases, 3% obs noise)."""

    tracking: TrackingConfig = prior_config()
    """The task."""


@dataclasses.dataclass(frozen=True)
class TrainManipulation(_Train):
    """Fine-tune a policy for one object–trajectory pair (R_demo + R_obj), from the prior if given."""

    init_from: Path | None = None
    """Run folder of the behaviour prior to start from."""
    tracking: TrackingConfig = TrackingConfig()
    """The task."""
    stage = "manipulation"


@dataclasses.dataclass(frozen=True)
class TrainCommands:
    """Train PPO policies."""

    command: Union[
        Annotated[TrainPrior, tyro.conf.subcommand("prior")],
        Annotated[TrainManipulation, tyro.conf.subcommand("manipulation")],
    ]


@dataclasses.dataclass(frozen=True)
class Evaluate:
    """Success rate of a run's policy over deterministic trials (the paper's Table I)."""

    run_dir: tyro.conf.Positional[Path]
    """Run folder."""
    trials: int = 30
    """Trials per reference (seeds 0..trials-1)."""
    json: bool = False
    """Print the result as one JSON object."""

    def run(self) -> None:
        from exoglove.evaluation.evaluate import evaluate_run

        result = evaluate_run(self.run_dir, self.trials)
        if self.json:
            print(json.dumps(result))
        else:
            for entry in result.get("references", [result]):
                rate = entry["success_rate"]
                print(f"{entry['object']} ({entry['reference']}): success {rate['mean']:.1%} ± {rate['std']:.1%} "
                      f"over {entry['trials']} trials, {entry['physics_diverged']} diverged")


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
class BenchTrain:
    """Measure PPO training throughput (env steps/s including updates) beside the vec env's."""

    steps: int = 16384
    """Environment steps of training to time."""
    n_envs: int = 16
    """Parallel environments."""
    json: bool = False
    """Print the result as one JSON object."""

    def run(self) -> None:
        from exoglove.training.speed import benchmark_training

        result = benchmark_training(self.steps, self.n_envs)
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
    Annotated[TrainCommands, tyro.conf.subcommand("train")],
    Annotated[Evaluate, tyro.conf.subcommand("evaluate")],
    Annotated[BenchCommands, tyro.conf.subcommand("bench")],
]


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``exoglove``; user errors print one line and exit with status 2."""
    group = tyro.cli(Command, args=argv, config=(tyro.conf.OmitSubcommandPrefixes, tyro.conf.OmitArgPrefixes))
    command = group
    while hasattr(command, "command"):
        command = command.command
    try:
        command.run()
    except (ReferenceFormatError, UnknownObjectError, ValueError, RuntimeError) as error:
        print(f"exoglove: error: {error}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
