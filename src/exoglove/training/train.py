"""Train (or resume) a PPO run: behaviour prior, per-object manipulation, or glove controller.

A run checkpoints every ``checkpoint_every`` steps (at the next whole PPO update) with its observation
statistics, each file written atomically; started again with ``resume=True`` it loads the newest
intact checkpoint and continues the same step count. Budgets are rounded up to whole PPO updates
before training starts, and the rounded number is the one recorded. Everything the run needs (its
references, the policy it starts from) is checked before its folder is created.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
import shutil
import time
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from exoglove.errors import UserError
from exoglove.files import atomic_path
from exoglove.references.motion import ReferenceMotion
from exoglove.envs.trials import run_trial, summarize
from exoglove.training.policies import policy_from
from exoglove.training.envs import make_vec_env, normalized
from exoglove.training.ppo import make_ppo
from exoglove.training.runs import RunConfig, RunFolder
from exoglove.training.stages import STAGES

log = logging.getLogger(__name__)

CURVE_FIELDS = ("env_steps", "wall_clock_s", "success_rate_mean", "success_rate_std", "lift_success_rate_mean",
                "demo_error", "episode_return")


def append_curve_row(path: Path, model: PPO, normalizer: VecNormalize, eval_envs: Sequence[gym.Env], trials: int,
                     wall_clock_s: float) -> None:
    """Evaluate ``model`` on ``trials`` deterministic trials (cycling through ``eval_envs``) and append
    the row to the learning curve at ``path``."""
    policy = policy_from(model, normalizer)
    results = [run_trial(eval_envs[i % len(eval_envs)], policy, seed=i) for i in range(trials)]
    summary = summarize(results)
    row = {"env_steps": model.num_timesteps, "wall_clock_s": round(wall_clock_s, 2),
           "success_rate_mean": summary["success_rate"]["mean"],
           "success_rate_std": summary["success_rate"]["std"],
           "lift_success_rate_mean": summary["lift_success_rate"]["mean"],
           "demo_error": summary["demo_error"], "episode_return": summary["episode_return"]}
    new_file = not path.is_file()
    fields = CURVE_FIELDS if new_file else _header(path)  # a curve begun by an older version keeps its columns
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore")
        if new_file:
            writer.writeheader()
        writer.writerow(row)


class LearningCurveCallback(BaseCallback):
    """Evaluates the current policy every ``every`` steps and appends a row to ``learning_curve.csv``.

    Wall-clock time continues across resumed sessions (it starts from the file's last row).
    """

    def __init__(self, path: Path, eval_envs: Sequence[gym.Env], normalizer: VecNormalize, every: int,
                 trials: int):
        super().__init__()
        self.path, self.eval_envs, self.normalizer = path, list(eval_envs), normalizer
        self.every, self.trials = every, trials
        last_row = _last_row(path)
        self._clock_offset = float(last_row["wall_clock_s"]) if last_row else 0.0
        self._last = int(last_row["env_steps"]) if last_row else None
        self._start = time.perf_counter()

    def evaluate(self) -> None:
        append_curve_row(self.path, self.model, self.normalizer, self.eval_envs, self.trials,
                         self._clock_offset + time.perf_counter() - self._start)
        self._last = self.model.num_timesteps

    @property
    def last_evaluated(self) -> int | None:
        """Environment steps at the newest row."""
        return self._last

    def _on_training_start(self) -> None:
        if self._last is None:
            self.evaluate()

    def _on_step(self) -> bool:
        if self.every and self.model.num_timesteps - (self._last or 0) >= self.every:
            self.evaluate()
        return True


def save_checkpoint(folder: RunFolder, model: PPO, normalizer: VecNormalize) -> Path:
    """Write ``ckpt_<steps>_steps.zip`` and its normalisation atomically (statistics first: a model
    file is only ever beside complete statistics)."""
    steps = model.num_timesteps
    folder.checkpoints.mkdir(parents=True, exist_ok=True)
    with atomic_path(folder.checkpoints / f"ckpt_vecnormalize_{steps}_steps.pkl") as temporary:
        normalizer.save(str(temporary))
    path = folder.checkpoints / f"ckpt_{steps}_steps.zip"
    with atomic_path(path) as temporary, temporary.open("wb") as handle:
        model.save(handle)
    return path


class CheckpointEveryCallback(BaseCallback):
    """Checkpoints at the start of a rollout once ``every`` steps have passed since the last one: the
    previous update is then complete and the step count a whole number of updates."""

    def __init__(self, folder: RunFolder, normalizer: VecNormalize, every: int):
        super().__init__()
        self.folder, self.normalizer, self.every = folder, normalizer, every
        self._last: int | None = None

    def _on_rollout_start(self) -> None:
        if self._last is None:
            self._last = self.model.num_timesteps
        elif self.model.num_timesteps - self._last >= self.every:
            save_checkpoint(self.folder, self.model, self.normalizer)
            self._last = self.model.num_timesteps

    def _on_step(self) -> bool:
        return True


class CurriculumCallback(BaseCallback):
    """Tells every training environment, before each rollout, how many steps training has taken, so
    that the task's curriculum (:mod:`exoglove.tasks.curriculum`) withdraws its help on schedule."""

    def _on_rollout_start(self) -> None:
        self.training_env.env_method("set_training_steps", self.num_timesteps)

    def _on_step(self) -> bool:
        return True


def _header(path: Path) -> list[str]:
    with path.open() as handle:
        return next(csv.reader(handle))


def _last_row(path: Path) -> dict | None:
    if not path.is_file():
        return None
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    return rows[-1] if rows else None


def _restore(folder: RunFolder, vec: VecEnv, config: RunConfig) -> tuple[PPO, VecNormalize]:
    """Latest checkpoint of this run, else its final policy (a run folder committed without its
    checkpoints, e.g. under ``models/``), else the policy of ``init_from``, else a new learner."""
    latest = folder.latest_checkpoint()
    if latest is None and folder.final_model.is_file() and folder.final_normalization.is_file():
        latest = (folder.final_model, folder.final_normalization)
    if latest is not None:
        normalizer = normalized(vec, stats=latest[1])
        return PPO.load(latest[0], env=normalizer, device="cpu"), normalizer
    if config.init_from:
        model_file, stats, _ = RunFolder(config.init_from).policy_files()
        normalizer = normalized(vec, stats=stats)
        model = make_ppo(normalizer, config.ppo, config.seed)
        try:
            model.set_parameters(str(model_file), device="cpu")
        except (RuntimeError, ValueError) as error:
            raise UserError(f"--init-from {config.init_from}: its policy does not fit this task ({error})") from None
        return model, normalizer
    normalizer = normalized(vec)
    return make_ppo(normalizer, config.ppo, config.seed), normalizer


VARIANTS_FOLDER = Path("references") / "variants"
"""Where a run keeps the re-solved variants of its references (``RunConfig.variant_references``)."""


def _variants(config: RunConfig) -> dict[Path, ReferenceMotion]:
    """A new manipulation run's re-solved variants of each reference (``config.reference_variants`` of them, the
    executable ones; :func:`exoglove.envs.variants.reference_variants`), by their path in the run folder."""
    if config.stage != "manipulation" or not config.reference_variants or config.variant_references:
        return {}
    from exoglove.envs.variants import reference_variants

    made = {}
    for path in config.references:
        reference = ReferenceMotion.load(path)
        kept, refused = reference_variants(reference, config.reference_variants, config.tracking)
        log.info("%s: %d re-solved variants kept (seeds %s), %d refused (replay lift %s)", Path(path).name, len(kept),
                 [v.seed for v in kept], len(refused), [round(v.replay_lift, 2) for v in refused])
        made |= {VARIANTS_FOLDER / f"{Path(path).stem}-variant{v.seed}.npz": v.reference for v in kept}
    return made


def _save_final(folder: RunFolder, model: PPO, normalizer: VecNormalize) -> None:
    save_checkpoint(folder, model, normalizer)
    save_final_policy(folder, model, normalizer)


def save_final_policy(folder: RunFolder, model: PPO, normalizer: VecNormalize) -> None:
    """Write ``final/model.zip`` and ``final/vecnormalize.pkl`` together (staged, then moved in place)."""
    staging = folder.path / "final.part"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    model.save(staging / "model.zip")
    normalizer.save(str(staging / "vecnormalize.pkl"))
    shutil.rmtree(folder.final_model.parent, ignore_errors=True)
    staging.replace(folder.final_model.parent)


def train(run_dir: str | Path, config: RunConfig | None = None, resume: bool = False,
          progress: bool = True) -> RunFolder:
    """Train the run in ``run_dir`` to ``config.steps`` environment steps.

    Args:
        run_dir: The run folder (created if new).
        config: The run's settings; with ``resume`` only its ``steps`` is taken (the budget may grow).
        resume: Continue the run already in ``run_dir`` from its newest checkpoint.
        progress: Show a progress bar (steps/s, ETA).
    """
    folder = RunFolder(run_dir)
    resuming = resume and folder.exists()
    if resuming:
        config = folder.load_config() if config is None else \
            dataclasses.replace(folder.load_config(), steps=config.steps)
    elif config is None:
        raise UserError(f"{run_dir} holds no run to resume")
    config = dataclasses.replace(config, steps=config.trained_steps)
    env_fns, eval_envs = STAGES[config.stage].setup(config)  # references and policies are read before anything is written
    if config.init_from and not resuming:
        RunFolder(config.init_from).policy_files()
    if resuming:
        folder.update_steps(config.steps)
    else:
        variants = _variants(config)
        config = dataclasses.replace(config, variant_references=tuple(str(folder.path / path) for path in variants))
        folder.create(config)
        for path, reference in variants.items():
            reference.save(folder.path / path)
        if variants:
            env_fns, eval_envs = STAGES[config.stage].setup(config)
    vec = make_vec_env(env_fns, config.seed)
    model, normalizer = _restore(folder, vec, config)
    model.set_logger(configure(str(folder.new_session_log_dir()), ["csv", "tensorboard"]))
    checkpoints = CheckpointEveryCallback(folder, normalizer, config.checkpoint_every)
    callbacks = [checkpoints] + ([CurriculumCallback()] if config.tracking.curriculum.active else [])
    curve = LearningCurveCallback(folder.learning_curve, eval_envs, normalizer, config.eval_every,
                                  config.eval_trials)
    remaining = config.steps - model.num_timesteps
    if remaining > 0:
        model.learn(remaining, callback=CallbackList(callbacks + [curve]), reset_num_timesteps=False,
                    progress_bar=progress)
        if curve.last_evaluated != model.num_timesteps:
            curve.evaluate()
    if model.num_timesteps != config.steps:  # resumed from a checkpoint between updates (older runs)
        folder.update_steps(model.num_timesteps)
    _save_final(folder, model, normalizer)
    vec.close()
    return folder
