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
import json
import platform
import re
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Literal

from exoglove.envs.rewards import RewardConfig
from exoglove.envs.tracking import TrackingConfig
from exoglove.sim.glove import GloveConfig
from exoglove.sim.impairment import Impairment
from exoglove.training.ppo import PPOConfig

Stage = Literal["prior", "manipulation", "glove"]
PACKAGES = ("exoglove", "myosuite", "mujoco", "gymnasium", "stable-baselines3", "torch", "numpy", "mink")
_CHECKPOINT = re.compile(r"ckpt_(\d+)_steps\.zip$")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Everything a training run depends on."""

    stage: Stage
    """Which policy this run trains."""
    references: tuple[str, ...]
    """Reference npz files (absolute paths)."""
    steps: int
    """Total environment steps."""
    tracking: TrackingConfig = TrackingConfig()
    """The task."""
    ppo: PPOConfig = PPOConfig()
    """The learner."""
    n_envs: int = 16
    """Parallel environments."""
    seed: int = 0
    """Seed of the environments and the learner."""
    checkpoint_every: int = 50_000
    """Checkpoint interval (environment steps)."""
    eval_every: int = 0
    """Learning-curve evaluation interval (environment steps; 0: only at the end)."""
    eval_trials: int = 5
    """Trials per learning-curve evaluation."""
    init_from: str | None = None
    """Run folder whose final policy and normalisation start this run (fine-tuning)."""
    hand_run: str | None = None
    """Glove stage: the manipulation run whose frozen policy drives the hand."""
    impairment: Impairment | None = None
    """Glove stage: the muscle weakness."""
    glove: GloveConfig | None = None
    """Glove stage: the glove design."""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> RunConfig:
        tracking = dict(values["tracking"])
        tracking["rewards"] = RewardConfig(**tracking["rewards"])
        ppo = dict(values["ppo"])
        ppo["net_arch"] = tuple(ppo["net_arch"])
        impairment = values.get("impairment")
        if impairment is not None:
            impairment = Impairment(name=impairment["name"], everything=impairment["everything"],
                                    groups=tuple(map(tuple, impairment["groups"])),
                                    muscles=tuple(map(tuple, impairment["muscles"])))
        glove = GloveConfig(**values["glove"]) if values.get("glove") is not None else None
        return cls(**{**values, "references": tuple(values["references"]), "tracking": TrackingConfig(**tracking),
                      "ppo": PPOConfig(**ppo), "impairment": impairment, "glove": glove})


def _git_sha() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10,
                             cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def provenance() -> dict:
    """Git SHA, package versions and machine of this process."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {"git_sha": _git_sha(), "versions": versions, "python": platform.python_version(),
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
            raise ValueError(f"{self.path} already holds a run; pass --resume to continue it or choose another --out")
        self.path.mkdir(parents=True, exist_ok=True)
        _write_json(self.config_file, config.to_dict())
        _write_json(self.path / "metadata.json", provenance())

    def load_config(self) -> RunConfig:
        if not self.exists():
            raise ValueError(f"{self.path} is not a run folder (no config.json)")
        return RunConfig.from_dict(json.loads(self.config_file.read_text()))

    def update_steps(self, steps: int) -> RunConfig:
        """Raise or keep the total step budget of an existing run."""
        config = dataclasses.replace(self.load_config(), steps=steps)
        _write_json(self.config_file, config.to_dict())
        return config

    def latest_checkpoint(self) -> tuple[Path, Path, int] | None:
        """(model, normalisation, steps) of the newest checkpoint, if any."""
        found = [(int(m.group(1)), p) for p in self.checkpoints.glob("ckpt_*_steps.zip")
                 if (m := _CHECKPOINT.search(p.name))]
        for steps, model in sorted(found, reverse=True):
            stats = self.checkpoints / f"ckpt_vecnormalize_{steps}_steps.pkl"
            if stats.is_file():
                return model, stats, steps
        return None

    def policy_files(self) -> tuple[Path, Path]:
        """The final policy and its normalisation, else the latest checkpoint's."""
        if self.final_model.is_file() and self.final_normalization.is_file():
            return self.final_model, self.final_normalization
        latest = self.latest_checkpoint()
        if latest is None:
            raise ValueError(f"{self.path} has no trained policy yet (no final/ and no checkpoints/)")
        return latest[0], latest[1]

    def new_session_log_dir(self) -> Path:
        sessions = sorted(self.path.glob("logs/session-*"))
        folder = self.path / "logs" / f"session-{len(sessions) + 1}"
        folder.mkdir(parents=True)
        return folder


def _write_json(path: Path, values: dict) -> None:
    temporary = path.with_suffix(".json.part")
    temporary.write_text(json.dumps(values, indent=2))
    temporary.replace(path)
