"""The training stages, one registry entry each (mjlab's task registry is the model).

A :class:`StageSpec` holds everything that defines a stage: its task preset (the prior's is R_demo
only, random phases and 3% observation noise), its default learner settings, how it builds its training
and evaluation environments, which run it starts from, and its key — the digest of the *whole*
resolved :class:`RunConfig`, the references' contents and the upstream stage's key, complete by
construction. ``exoglove train <stage>`` (cli), ``exoglove run`` (pipeline) and :func:`train` all read
the stage from here, so they cannot disagree.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import evaluation_config
from exoglove.files import digest, file_digest
from exoglove.references.motion import ReferenceMotion
from exoglove.tasks.config import PRIOR_TASK, TrackingConfig
from exoglove.training.runs import RunConfig, Stage, TrainingSettings

#: A stage's environments: builders of the training environments, and one evaluation env per reference.
Setup = tuple[list[Callable[[], gym.Env]], list[gym.Env]]


def _tracking_setup(config: RunConfig) -> Setup:
    """Prior and manipulation: TrackingEnv on each reference and variant (evaluated on the references, without noise
    or help)."""
    from exoglove.training.envs import tracking_env_fns  # (Stable-Baselines3 and torch: only when training)

    references = [ReferenceMotion.load(path) for path in config.references]
    variants = [ReferenceMotion.load(path) for path in config.variant_references]
    env_fns = tracking_env_fns(references + variants, config.tracking, config.n_envs)
    eval_config = evaluation_config(config.tracking)
    return env_fns, [TrackingEnv(reference, eval_config) for reference in references]


def _glove_setup(config: RunConfig) -> Setup:
    """Glove: GloveEnv on the hand run's references and task, the hand policy frozen."""
    from exoglove.envs.glove import GloveEnv
    from exoglove.training.policies import load_run_policy

    hand_policy, _, _ = load_run_policy(config.hand_run)
    references = [ReferenceMotion.load(path) for path in config.references]
    env_fns = [functools.partial(GloveEnv, references[i % len(references)], config.tracking, hand_policy,
                                 config.impairment, config.glove) for i in range(config.n_envs)]
    eval_config = evaluation_config(config.tracking)
    return env_fns, [GloveEnv(r, eval_config, hand_policy, config.impairment, config.glove) for r in references]


@dataclasses.dataclass(frozen=True)
class StageSpec:
    """One training stage."""

    name: Stage
    """The stage (``RunConfig.stage``)."""
    setup: Callable[[RunConfig], Setup]
    """Builds the stage's training and evaluation environments from its run config."""
    task: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    """What this stage's task changes in the run's task (``TrackingConfig`` fields)."""
    settings: TrainingSettings = TrainingSettings()
    """The stage's default learner settings."""
    starts_from: str | None = None
    """The ``RunConfig`` field naming the run this stage starts from (its key enters this stage's key)."""

    def tracking(self, base: TrackingConfig = TrackingConfig()) -> TrackingConfig:
        """This stage's task, made from ``base``."""
        return base.with_fields(**self.task)

    def run_config(self, references: Sequence[str | Path], steps: int, settings: TrainingSettings | None = None,
                   tracking: TrackingConfig | None = None, **inputs: Any) -> RunConfig:
        """The stage's resolved run config: ``settings`` (default: the stage's), the task ``tracking``
        (default: the stage's, :meth:`tracking`; given, it is taken as it is), and the stage's
        ``inputs`` (``init_from``, ``hand_run``, ``impairment``, ``glove``)."""
        return RunConfig(stage=self.name, references=tuple(map(str, references)), steps=steps,
                         tracking=tracking or self.tracking(), **(settings or self.settings).settings_fields(), **inputs)

    def key_fields(self, run_config: RunConfig) -> dict:
        """What the key covers: the whole resolved config, reference paths replaced by the files'
        digests, run folders and the variants (made from the references and ``reference_variants``) by nothing (the
        run it starts from enters through its own key)."""
        fields = dataclasses.asdict(run_config)
        fields.update(references=file_digest(run_config.references), init_from=None, hand_run=None, variant_references=None)
        return fields

    def key(self, run_config: RunConfig, upstream: str | None = None) -> str:
        """The stage's key: :meth:`key_fields` and ``upstream``, the key of the stage it starts from."""
        return digest(self.key_fields(run_config), upstream)


#: Every training stage by name.
STAGES: dict[str, StageSpec] = {
    "prior": StageSpec("prior", _tracking_setup, task=PRIOR_TASK),
    "manipulation": StageSpec("manipulation", _tracking_setup, starts_from="init_from"),
    "glove": StageSpec("glove", _glove_setup, starts_from="hand_run"),
}
