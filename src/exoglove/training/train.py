"""Train (or resume) a PPO run: behaviour prior, per-object manipulation, or glove controller.

A run checkpoints every ``checkpoint_every`` steps with its observation statistics; started again with
``resume=True`` it loads the newest checkpoint and continues the same step count.
"""

from __future__ import annotations

import csv
import functools
import logging
import shutil
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import gymnasium as gym
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from exoglove.envs.tracking import TrackingEnv
from exoglove.evaluation.trials import evaluation_config, load_run_policy, policy_from, run_trial, summarize
from exoglove.references.motion import ReferenceMotion
from exoglove.training.envs import make_vec_env, normalized, tracking_env_fns
from exoglove.training.ppo import make_ppo
from exoglove.training.runs import RunConfig, RunFolder

log = logging.getLogger(__name__)

CURVE_FIELDS = ("env_steps", "wall_clock_s", "success_rate_mean", "success_rate_std", "demo_error",
                "episode_return")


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
        policy = policy_from(self.model, self.normalizer)
        results = [run_trial(self.eval_envs[i % len(self.eval_envs)], policy, seed=i) for i in range(self.trials)]
        summary = summarize(results)
        row = {"env_steps": self.model.num_timesteps,
               "wall_clock_s": round(self._clock_offset + time.perf_counter() - self._start, 2),
               "success_rate_mean": summary["success_rate"]["mean"],
               "success_rate_std": summary["success_rate"]["std"],
               "demo_error": summary["demo_error"], "episode_return": summary["episode_return"]}
        new_file = not self.path.is_file()
        with self.path.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=CURVE_FIELDS)
            if new_file:
                writer.writeheader()
            writer.writerow(row)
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


def _last_row(path: Path) -> dict | None:
    if not path.is_file():
        return None
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    return rows[-1] if rows else None


def _tracking_setup(config: RunConfig) -> tuple[list[Callable[[], gym.Env]], list[gym.Env]]:
    references = [ReferenceMotion.load(path) for path in config.references]
    env_fns = tracking_env_fns(references, config.tracking, config.n_envs)
    eval_config = evaluation_config(config.tracking)
    return env_fns, [TrackingEnv(reference, eval_config) for reference in references]


def glove_setup(config: RunConfig) -> tuple[list[Callable[[], gym.Env]], list[gym.Env]]:
    """Glove stage: GloveEnv on the hand run's references and task, hand policy frozen."""
    from exoglove.envs.glove import GloveEnv

    hand_policy, _ = load_run_policy(config.hand_run)
    references = [ReferenceMotion.load(path) for path in config.references]
    env_fns = [functools.partial(GloveEnv, references[i % len(references)], config.tracking, hand_policy,
                                 config.impairment, config.glove) for i in range(config.n_envs)]
    eval_config = evaluation_config(config.tracking)
    return env_fns, [GloveEnv(r, eval_config, hand_policy, config.impairment, config.glove) for r in references]


#: How each stage builds its training and evaluation environments.
SETUPS = {"prior": _tracking_setup, "manipulation": _tracking_setup, "glove": glove_setup}


def _restore(folder: RunFolder, vec: VecEnv, config: RunConfig) -> tuple[PPO, VecNormalize]:
    """Latest checkpoint of this run, else the policy of ``init_from``, else a new learner."""
    latest = folder.latest_checkpoint()
    if latest is not None:
        normalizer = normalized(vec, stats=latest[1])
        return PPO.load(latest[0], env=normalizer, device="cpu"), normalizer
    if config.init_from:
        model_file, stats = RunFolder(config.init_from).policy_files()
        normalizer = normalized(vec, stats=stats)
        model = make_ppo(normalizer, config.ppo, config.seed)
        try:
            model.set_parameters(str(model_file), device="cpu")
        except (RuntimeError, ValueError) as error:
            raise ValueError(f"--init-from {config.init_from}: its policy does not fit this task ({error})") from None
        return model, normalizer
    normalizer = normalized(vec)
    return make_ppo(normalizer, config.ppo, config.seed), normalizer


def _save_final(folder: RunFolder, model: PPO, normalizer: VecNormalize) -> None:
    model.save(folder.checkpoints / f"ckpt_{model.num_timesteps}_steps.zip")
    normalizer.save(str(folder.checkpoints / f"ckpt_vecnormalize_{model.num_timesteps}_steps.pkl"))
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
    if resume and folder.exists():
        config = folder.update_steps(config.steps) if config else folder.load_config()
    elif config is None:
        raise ValueError(f"{run_dir} holds no run to resume")
    else:
        folder.create(config)
    env_fns, eval_envs = SETUPS[config.stage](config)
    vec = make_vec_env(env_fns, config.seed)
    model, normalizer = _restore(folder, vec, config)
    model.set_logger(configure(str(folder.new_session_log_dir()), ["csv", "tensorboard"]))
    checkpoints = CheckpointCallback(save_freq=max(config.checkpoint_every // config.n_envs, 1),
                                     save_path=str(folder.checkpoints), name_prefix="ckpt",
                                     save_vecnormalize=True)
    curve = LearningCurveCallback(folder.learning_curve, eval_envs, normalizer, config.eval_every,
                                  config.eval_trials)
    remaining = config.steps - model.num_timesteps
    if remaining > 0:
        model.learn(remaining, callback=CallbackList([checkpoints, curve]), reset_num_timesteps=False,
                    progress_bar=progress)
        if curve.last_evaluated != model.num_timesteps:
            curve.evaluate()
    _save_final(folder, model, normalizer)
    vec.close()
    return folder
