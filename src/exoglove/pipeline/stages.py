"""How ``exoglove run`` runs a stage: skip markers keyed by the stage's inputs and settings, the compute
record, plans, the shared stage cache of sweeps, and the training stages' run configs."""

from __future__ import annotations

import json
import logging
import shutil
import time
from pathlib import Path

from tqdm import tqdm

from exoglove.files import DamagedFileError, read_json, write_json, write_text
from exoglove.pipeline.config import PipelineConfig
from exoglove.training.runs import RunConfig, RunFolder, TrainingSettings
from exoglove.training.stages import STAGES
from exoglove.training.tasks import TASKS, GloveTask

log = logging.getLogger(__name__)


def _flatten(values, prefix: str = "") -> dict:
    """Nested mappings as one mapping of dotted key paths (``ppo.learning_rate``)."""
    if not isinstance(values, dict):
        return {prefix: values}
    out = {}
    for key, value in values.items():
        out.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


class Stages:
    """Runs stages with their skip markers and keeps the compute record; with ``plan``, runs nothing
    and writes nothing, but records for each stage whether it would run and why.

    With a shared stage ``cache`` (``exoglove sweep``'s), a stage that must run is first looked up
    there: ``cache.hold(name, key)`` is a context that holds it exclusively (no two processes compute
    the same key at once), ``cache.restore(name, key, out)`` copies a published stage folder to
    ``out/name`` (its record then says ``"reused": true``), and after a stage runs,
    ``cache.publish(name, key, out)`` offers its folder to the others."""

    UNCACHED = ("evaluation/", "report")
    """Stages whose outputs are not all in their own folder (the evaluation writes into the glove's)."""

    def __init__(self, out: Path, total: int, plan: bool = False, cache=None):
        self.out, self.record = out, {}
        self.plan: list[dict] | None = [] if plan else None
        self.cache = None if plan else cache
        self.bar = tqdm(total=total, desc="exoglove run", unit="stage", disable=plan)

    def runs(self, name: str) -> bool:
        """Whether the plan has stage ``name`` run."""
        return any(entry["name"] == name and entry["action"] == "run" for entry in self.plan or ())

    def run(self, name: str, key: str, work, after: tuple[str, ...] = (), fields: dict | None = None) -> dict:
        """Run stage ``name`` unless its record holds ``key``; ``after``: the stages it reads from;
        ``fields``: what ``key`` digests (kept in the record, so a plan can say what changed)."""
        marker = self.out / name / "stage.json"
        done = _stage_record(marker)
        fields = None if fields is None else json.loads(json.dumps(fields, default=str))  # as a record holds it
        if self.plan is not None:
            return self._plan(name, key, done, after, fields)
        self.bar.set_postfix_str(name)
        if done is not None and done.get("key") == key:
            self.record[name] = {**done, "skipped": True}
        elif self.cache is None or name.startswith(self.UNCACHED):
            self.record[name] = self._work(marker, key, work, fields)
        else:
            with self.cache.hold(name, key):
                self.record[name] = self._reuse(name, key, marker) or self._work(marker, key, work, fields)
                if not self.record[name].get("reused"):
                    self.cache.publish(name, key, self.out)
        self.bar.update()
        return self.record[name]

    def _work(self, marker: Path, key: str, work, fields: dict | None) -> dict:
        start = time.perf_counter()
        info = work() or {}
        entry = {"key": key, "wall_clock_s": time.perf_counter() - start, **info,
                 **({"fields": fields} if fields is not None else {})}
        write_json(marker, entry)
        return {**entry, "skipped": False}

    def _reuse(self, name: str, key: str, marker: Path) -> dict | None:
        """The record of stage ``name`` restored from the cache, or None when it holds no ``key``."""
        start = time.perf_counter()
        if not self.cache.restore(name, key, self.out):
            return None
        computed = read_json(marker)
        entry = {**computed, "reused": True, "wall_clock_s": time.perf_counter() - start,
                 "computed_wall_clock_s": computed["wall_clock_s"]}
        write_json(marker, entry)
        return {**entry, "skipped": False}

    def _plan(self, name: str, key: str, done: dict | None, after: tuple[str, ...], fields: dict | None) -> dict:
        upstream = [stage for stage in after if self.runs(stage)]
        if upstream:
            reason = f"upstream {', '.join(upstream)} runs"
        elif done is None:
            reason = "no record of a finished run (new, interrupted or damaged)"
        elif done.get("key") == key:
            reason = "unchanged"
        else:
            reason = _changes(done.get("fields"), fields)
        action = "skip" if reason == "unchanged" else "run"
        self.plan.append({"name": name, "action": action, "reason": reason})
        self.record[name] = {**(done or {}), "skipped": action == "skip"}
        return self.record[name]

    def plan_run(self, name: str, reason: str) -> None:
        """Add stage ``name`` to the plan as running, for ``reason``."""
        self.plan.append({"name": name, "action": "run", "reason": reason})


def _changes(before: dict | None, after: dict | None) -> str:
    """Which key fields differ between a stage's record and its new settings."""
    if before is None or after is None:
        return "settings or inputs changed"
    old, new = _flatten(before), _flatten(after)
    changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    shown = ", ".join(changed[:6]) + (f" (+{len(changed) - 6} more)" if len(changed) > 6 else "")
    return f"changed: {shown}" if changed else "settings or inputs changed"


def _stage_record(marker: Path) -> dict | None:
    """A finished stage's record; a damaged one is named, and the stage runs again."""
    if not marker.is_file():
        return None
    try:
        return read_json(marker)
    except DamagedFileError as error:
        log.warning("%s; the stage runs again", error)
        return None


def train_stage(run_dir: Path, run_config: RunConfig, key: str) -> dict:
    from exoglove.training.train import train as train_run

    marker_key = run_dir / "stage-key"
    if run_dir.exists() and (not marker_key.is_file() or marker_key.read_text() != key):
        shutil.rmtree(run_dir)  # settings changed: the old checkpoints do not belong to this stage
    run_dir.mkdir(parents=True, exist_ok=True)
    write_text(marker_key, key)
    train_run(run_dir, run_config, resume=True)
    from stable_baselines3 import PPO

    return {"env_steps": int(PPO.load(RunFolder(run_dir).final_model, device="cpu").num_timesteps)}


def learner_settings(config: PipelineConfig, stage: str) -> TrainingSettings:
    """The learner settings of a training stage of ``config`` (the glove's learner is its own)."""
    return TrainingSettings(ppo=config.glove_ppo if stage == "glove" else config.ppo, n_envs=config.n_envs, seed=config.seed,
                            checkpoint_every=config.checkpoint_every, eval_every=config.eval_every,
                            reference_variants=config.reference_variants if stage == "manipulation" else 0)


def stage_run_config(config: PipelineConfig, stage: str, references: list[Path], steps: int, **inputs) -> RunConfig:
    """A training stage's run config: the registry's stage with the pipeline's task and learner (the glove's:
    its effort term); the manipulation runs name the task when they run it as registered."""
    spec = STAGES[stage]
    tracking = spec.tracking(config.tracking)
    if stage == "glove":
        tracking = GloveTask(config.glove, config.glove_effort_weight,
                             hand_cmc_strength=config.glove_hand_cmc_strength).tracking(tracking)
    task = TASKS[config.task]
    as_registered = (stage == "manipulation" and tracking == task.tracking and config.ppo == task.settings.ppo
                     and config.reference_variants == task.settings.reference_variants)
    return spec.run_config(references, steps, learner_settings(config, stage), tracking,
                           **({"task": config.task} if as_registered else {}), **inputs)


def train(stages: Stages, name: str, run_dir: Path, run_config: RunConfig, upstream: str | None = None,
           after: tuple[str, ...] = ("references",)) -> str:
    """Run (or skip, or resume) one training stage; returns its key."""
    spec = STAGES[run_config.stage]
    key = spec.key(run_config, upstream)
    stages.run(name, key, lambda: train_stage(run_dir, run_config, key), after, spec.key_fields(run_config))
    return key
