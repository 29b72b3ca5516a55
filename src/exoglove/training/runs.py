"""A training run as a folder: resolved config, provenance, logs, checkpoints with their normalisation.

Layout::

    RUN/config.json              the resolved RunConfig
    RUN/metadata.json            git SHA, package versions, machine, start time
    RUN/checkpoints/             ckpt_<steps>_steps.zip + ckpt_vecnormalize_<steps>_steps.pkl
    RUN/logs/session-<n>/        SB3 CSV (progress.csv) and TensorBoard logs of each (resumed) session
    RUN/learning_curve.csv       env steps, wall-clock, evaluation success rate, demo error
    RUN/final/model.zip, RUN/final/vecnormalize.pkl
"""

from __future__ import annotations

import dataclasses
import logging
import pickle
import platform
import re
import subprocess
import zipfile
from importlib import metadata
from pathlib import Path
from typing import Literal

from exoglove.config import from_dict
from exoglove.errors import UserError
from exoglove.files import read_json, write_json
from exoglove.sim.glove import GloveConfig
from exoglove.sim.impairment import Impairment
from exoglove.tasks.config import TrackingConfig
from exoglove.training.ppo import PPOConfig

log = logging.getLogger(__name__)

Stage = Literal["prior", "manipulation", "glove"]
PACKAGES = ("exoglove", "myosuite", "mujoco", "gymnasium", "stable-baselines3", "torch", "numpy", "mink")
_CHECKPOINT = re.compile(r"ckpt_(\d+)_steps\.zip$")


@dataclasses.dataclass(frozen=True)
class TrainingSettings:
    """How a run learns, whatever its stage: the learner, its environments and its intervals."""

    ppo: PPOConfig = PPOConfig()
    """The learner."""
    n_envs: int = 16
    """Parallel environments."""
    seed: int = 0
    """Seed of the environments and the learner."""
    checkpoint_every: int = 50_000
    """Checkpoint interval (environment steps)."""
    eval_every: int = 0
    """Learning-curve evaluation interval (environment steps; 0: start and end only)."""
    eval_trials: int = 5
    """Trials per learning-curve evaluation."""
    reference_variants: int = 0
    """Manipulation: re-solves of each reference (the grasp another machine's import makes,
    :func:`exoglove.envs.variants.reference_variants`) trained on beside it, made when the run starts and kept in its
    ``references/variants/``; the learning curve and evaluations stay on the references themselves."""

    def __post_init__(self):
        for label in ("n_envs", "checkpoint_every", "eval_trials"):
            if getattr(self, label) < 1:
                raise UserError(f"{label} must be >= 1, got {getattr(self, label)}")
        if self.reference_variants < 0:
            raise UserError(f"reference_variants must be >= 0, got {self.reference_variants}")
        if self.eval_every < 0:
            raise UserError(f"eval_every must be >= 0 (0: start and end only), got {self.eval_every}")
        self.ppo.n_steps(self.n_envs)  # steps_per_update must split evenly over the environments

    def settings_fields(self) -> dict:
        """These settings as a shallow mapping of field names to values."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(TrainingSettings)}

    def settings(self) -> TrainingSettings:
        """Just these settings (of a :class:`RunConfig`, its learner part)."""
        return TrainingSettings(**self.settings_fields())


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunConfig(TrainingSettings):
    """Everything a training run depends on: its stage, inputs, budget and task, and how it learns."""

    stage: Stage
    """Which policy this run trains."""
    references: tuple[str, ...]
    """Reference npz files (absolute paths)."""
    steps: int
    """Total environment steps."""
    tracking: TrackingConfig = TrackingConfig()
    """The task."""
    init_from: str | None = None
    """Run folder whose final policy and normalisation start this run (fine-tuning)."""
    hand_run: str | None = None
    """Glove stage: the manipulation run whose frozen policy drives the hand."""
    impairment: Impairment | None = None
    """Glove stage: the muscle weakness."""
    glove: GloveConfig | None = None
    """Glove stage: the glove design."""
    task: str | None = None
    """The named task (``exoglove.training.tasks``) this run's task and learner settings came from, if any."""
    variant_references: tuple[str, ...] = ()
    """The re-solved variants of ``references`` trained on beside them (``reference_variants``; written when the run
    starts)."""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def __post_init__(self):
        super().__post_init__()
        if self.steps < 1:
            raise UserError(f"steps must be >= 1, got {self.steps}")

    @property
    def trained_steps(self) -> int:
        """``steps`` rounded up to whole PPO updates: what training actually runs to."""
        update = self.ppo.steps_per_update
        return -(-self.steps // update) * update

    @classmethod
    def from_dict(cls, values: dict, where: str = "config.json") -> RunConfig:
        return from_dict(cls, values, source=where)


def _git_sha() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10,
                             cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def package_versions(names: tuple[str, ...]) -> dict[str, str | None]:
    """The installed version of each distribution in ``names`` (None where it is not installed)."""
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def provenance() -> dict:
    """Git SHA, package versions and machine of this process."""
    return {"git_sha": _git_sha(), "versions": package_versions(PACKAGES), "python": platform.python_version(),
            "machine": f"{platform.machine()} {platform.processor()}".strip(), "system": platform.platform()}


class RunFolder:
    """The files of one training run."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    config_file = property(lambda self: self.path / "config.json")
    checkpoints = property(lambda self: self.path / "checkpoints")
    final_model = property(lambda self: self.path / "final" / "model.zip")
    final_normalization = property(lambda self: self.path / "final" / "vecnormalize.pkl")
    learning_curve = property(lambda self: self.path / "learning_curve.csv")

    def exists(self) -> bool:
        return self.config_file.is_file()

    def create(self, config: RunConfig) -> None:
        """Write config and provenance into a new folder (refuses to overwrite a run)."""
        if self.exists():
            raise UserError(f"{self.path} already holds a run; pass --resume to continue it or choose another --out")
        self.path.mkdir(parents=True, exist_ok=True)
        write_json(self.config_file, config.to_dict())
        write_json(self.path / "metadata.json", provenance())

    def load_config(self) -> RunConfig:
        if not self.exists():
            raise UserError(f"{self.path} is not a run folder (no config.json)")
        return RunConfig.from_dict(read_json(self.config_file), where=str(self.config_file))

    def update_steps(self, steps: int) -> RunConfig:
        """Set the total step budget of an existing run."""
        config = dataclasses.replace(self.load_config(), steps=steps)
        write_json(self.config_file, config.to_dict())
        return config

    def latest_checkpoint(self) -> tuple[Path, Path, int] | None:
        """(model, normalisation, steps) of the newest intact checkpoint, if any; damaged newer ones
        (e.g. a kill during a save by an older version) are skipped with a warning."""
        found = [(int(m.group(1)), p) for p in self.checkpoints.glob("ckpt_*_steps.zip")
                 if (m := _CHECKPOINT.search(p.name))]
        for steps, model in sorted(found, reverse=True):
            stats = self.checkpoints / f"ckpt_vecnormalize_{steps}_steps.pkl"
            if stats.is_file() and _intact(model, stats):
                return model, stats, steps
            log.warning("%s: checkpoint at %d steps is damaged or incomplete; using an earlier one", self.path, steps)
        return None

    def policy_files(self, which: str = "final") -> tuple[Path, Path, str]:
        """(policy, its normalisation, a description) of ``which``: ``final``, ``latest`` (the newest
        intact checkpoint) or the path of a checkpoint zip (its normalisation beside it)."""
        if which == "final":
            if self.final_model.is_file() and self.final_normalization.is_file():
                return self.final_model, self.final_normalization, "final"
            latest = self.latest_checkpoint()
            hint = f"; --model latest evaluates its checkpoint at {latest[2]} steps" if latest else ""
            raise UserError(f"{self.path} has no final policy (final/model.zip; training unfinished?){hint}")
        if which == "latest":
            latest = self.latest_checkpoint()
            if latest is None:
                raise UserError(f"{self.path} has no intact checkpoint in {self.checkpoints}")
            return latest[0], latest[1], f"checkpoint {latest[2]}"
        model = Path(which)
        match = _CHECKPOINT.search(model.name)
        stats = model.with_name(f"ckpt_vecnormalize_{match.group(1)}_steps.pkl") if match else None
        if stats is None or not model.is_file() or not stats.is_file():
            raise UserError(f"--model {which}: give final, latest or a checkpoint ckpt_<steps>_steps.zip with its "
                            "ckpt_vecnormalize_<steps>_steps.pkl beside it")
        return model, stats, f"checkpoint {match.group(1)}"

    def new_session_log_dir(self) -> Path:
        sessions = sorted(self.path.glob("logs/session-*"))
        folder = self.path / "logs" / f"session-{len(sessions) + 1}"
        folder.mkdir(parents=True)
        return folder


def _intact(model: Path, stats: Path) -> bool:
    try:
        with zipfile.ZipFile(model) as archive:
            if archive.testzip() is not None:
                return False
        with stats.open("rb") as handle:
            pickle.load(handle)
    except (zipfile.BadZipFile, EOFError, pickle.UnpicklingError, OSError, ValueError):
        return False
    return True
