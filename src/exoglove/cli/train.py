"""Training commands: ``exoglove train prior|manipulation|glove``."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated, Literal, Union

import tyro

from exoglove.cli.typed import TYPED_FIELDS
from exoglove.errors import UserError
from exoglove.tasks.config import TrackingConfig
from exoglove.files import check_writable_folder

from exoglove.sim.glove import GloveConfig
from exoglove.sim.impairment import load_impairment
from exoglove.training.mjx_ppo import BraxPPOConfig
from exoglove.training.runs import RunConfig, RunFolder, TrainingSettings
from exoglove.training.stages import STAGES
from exoglove.training.tasks import GloveTask, TaskName, glove_run_settings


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
    task: TaskName | None = None
    """A named task (``exoglove.training.tasks.TASKS``) whose task, made the prior's (R_demo, random phases, 3%
    observation noise), and learner settings this run takes — ``residual-perturbed``: the prior stage of
    ``exoglove run --config paper``; the other flags given change single fields of it."""

    def run_config(self) -> RunConfig:
        from exoglove.references.importing import reference_files

        tracking, training = self.tracking, self.training
        if self.task is not None:
            from exoglove.training.tasks import task_run_settings

            tracking, training = task_run_settings(self.task, tracking, training, stage="prior", typed=TYPED_FIELDS.get())
        references = reference_files(self.references, self.out / "references")
        return STAGES["prior"].run_config(references, self.steps, training, tracking)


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

            tracking, training = task_run_settings(self.task, tracking, training, typed=TYPED_FIELDS.get())
        from exoglove.references.importing import reference_files

        references = reference_files(self.references, self.out / "references")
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
    hand_cmc_strength: Literal["scene", "healthy"] = GloveTask().hand_cmc_strength
    """The muscle strength the frozen hand's CMC feed-forward plans with on the impaired hand: the weakened
    muscles' (scene) or the healthy ones' (healthy: all of the lost strength is the glove's to give back)."""

    def run_config(self) -> RunConfig:
        hand = RunFolder(self.hand).load_config()
        typed = TYPED_FIELDS.get()  # the glove task's effort_weight is the command's glove_effort_weight
        typed = typed | {"effort_weight"} if "glove_effort_weight" in typed else typed
        glove = glove_run_settings(hand.task, GloveTask(self.glove, self.glove_effort_weight, self.training,
                                                        self.hand_cmc_strength), typed)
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
