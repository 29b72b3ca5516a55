"""The tracking task in JAX on MJX: :class:`~exoglove.envs.tracking.TrackingEnv`, batched (``jax.vmap``).

The CPU env is the reference and the source of every constant: this task is built from one
(:meth:`MjxTrackingEnv.__init__` makes a ``TrackingEnv`` of the same reference and config) and takes its
scene, its per-step targets (:meth:`TrackingEnv.step_targets`), its scene index and its reward weights;
the reward terms are the functions of :mod:`exoglove.tasks.rewards`, applied to JAX arrays. What differs:
state is ``mjx.Data`` plus the episode counters (:class:`TaskState`), both in Brax's
``State.pipeline_state`` so that Brax's auto-reset restores them together; the physics guard is
"non-finite or beyond MuJoCo's ``mjMAXVAL``" (MJX has no warnings), after which the state is reset to
the model's default pose, the step earns nothing and the episode ends, as on the CPU.

It needs the ``mjx`` collision geometry (``TrackingConfig.scene.collision``) and supports the plain
muscle-action task; :data:`UNSUPPORTED` lists what it refuses (:func:`check_mjx_config`).
"""

from __future__ import annotations

from typing import Any

import contextlib
import os
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

with contextlib.redirect_stdout(sys.stderr):  # MJX prints "Failed to import warp" on stdout (no GPU warp here)
    from brax.envs.base import Env, State
    from mujoco import mjx
from flax import struct

from exoglove.envs.tracking import TrackingEnv
from exoglove.errors import UserError
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.scene import HAND_QPOS_DIM, MIDDLE_PIP_JOINT
from exoglove.tasks import rewards
from exoglove.tasks.config import TrackingConfig

#: Where compiled XLA programs are kept between runs (JAX's persistent compilation cache) unless
#: ``JAX_COMPILATION_CACHE_DIR`` says elsewhere. Brax's PPO compiles its training epoch twice with the same
#: signature (once per input placement); from the cache the second costs seconds instead of minutes on a CPU
#: (108 s of a 344 s smoke run), and a rerun skips every compile.
COMPILATION_CACHE_DIR = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "exoglove" / "jax"


def enable_compilation_cache() -> None:
    """Turn on JAX's persistent compilation cache in :data:`COMPILATION_CACHE_DIR` (before the first compile),
    unless a cache directory is already configured."""
    if jax.config.jax_compilation_cache_dir is None:
        jax.config.update("jax_compilation_cache_dir", str(COMPILATION_CACHE_DIR))


enable_compilation_cache()

#: MuJoCo's bound on a sane state value (``mjMAXVAL``): beyond it, or non-finite, the physics diverged.
MAX_STATE_VALUE = 1e10

#: TrackingConfig settings the MJX task does not run: field → (test of the value, what is valid).
UNSUPPORTED = {
    "scene.collision": (lambda c: c.scene.collision != "mjx", "'mjx' (MJX has no ellipsoid–box or cylinder–box collision)"),
    "action.feedforward": (lambda c: c.action.feedforward != "none", "'none' (no CMC feed-forward on MJX)"),
    "action.muscle_action": (lambda c: c.action.muscle_action != "raw", "'raw' (no synergies on MJX)"),
    "curriculum": (lambda c: c.curriculum.active, "the default CurriculumConfig() (no curriculum on MJX)"),
    "episode.physics_perturbation": (lambda c: c.episode.physics_perturbation != 0, "0 (one model for every MJX world)"),
    "rewards.rotation_error": (lambda c: c.rewards.rotation_error != "geodesic", "'geodesic'"),
    "rewards.object_reward_needs_contact": (lambda c: c.rewards.object_reward_needs_contact, "False (no contact terms on MJX)"),
    "rewards.contact_bonus_weight": (lambda c: c.rewards.contact_bonus_weight != 0, "0 (no contact terms on MJX)"),
    "rewards.lift_bonus_needs_lift_off": (lambda c: c.rewards.lift_bonus_needs_lift_off, "False (no contact terms on MJX)"),
}


def check_mjx_config(config: TrackingConfig) -> None:
    """Raise a one-line :class:`UserError` (a ``ValueError``) naming the first field the MJX task
    does not support and what is valid."""
    for field, (unsupported, valid) in UNSUPPORTED.items():
        if unsupported(config):
            value = config
            for part in field.split("."):
                value = getattr(value, part)
            raise UserError(f"TrackingConfig.{field}={value!r} is not supported by the MJX backend; valid: {valid}")


@struct.dataclass
class TaskState:
    """One environment's physics and episode counters (Brax's ``pipeline_state``)."""

    data: mjx.Data
    step: jax.Array
    """Reference step (int)."""
    episode_step: jax.Array
    successes: jax.Array
    lift_successes: jax.Array
    accumulated_error_m: jax.Array
    planned_steps: jax.Array
    """Steps the episode would have without a termination (the success rates' denominator)."""
    planned_lift_steps: jax.Array
    rng: jax.Array


def _indices(selection) -> np.ndarray:
    """A slice or index array of the scene index as an index array."""
    if isinstance(selection, slice):
        return np.arange(selection.start, selection.stop)
    return np.asarray(selection)


def _like(new: Any, old: Any) -> Any:
    """``new`` with the dtypes of ``old`` (with 64-bit JAX, MJX returns some int32 indices as int64)."""
    return jax.tree.map(lambda a, b: a.astype(b.dtype), new, old)


def _where(condition: jax.Array, new: Any, old: Any) -> Any:
    return jax.tree.map(lambda a, b: jnp.where(condition, a, b), new, old)


class MjxTrackingEnv(Env):
    """The tracking task of ``reference`` under ``config`` on MJX, one environment (``jax.vmap`` it, or
    hand it to Brax's training wrappers). ``state.metrics`` holds the CPU env's per-step ``info``
    (success, object_error_m, …, reward_<term>, success_rate, lift_phase, lift_success_rate,
    reference_step, physics_diverged) as floats; ``state.info["time_out"]`` marks episodes that ended
    with the reference (or ``episode_steps``), not by termination (Brax bootstraps those).

    Args:
        reference: The motion to follow.
        config: Task settings (see :func:`check_mjx_config`).
        model: Compiled scene (default: the task's shared scene, as for the CPU env).
    """

    def __init__(self, reference: ReferenceMotion, config: TrackingConfig = TrackingConfig().with_fields(collision="mjx"),
                 model: mujoco.MjModel | None = None):
        check_mjx_config(config)
        self.config = config
        self.cpu_env = TrackingEnv(reference, config, model)
        """The CPU env this task is built from (its scene, targets and constants)."""
        self.mj_model = self.cpu_env.model
        self.model = mjx.put_model(self.mj_model)
        self._reset_data = mjx.make_data(self.model)
        self._targets = {name: jnp.asarray(values) for name, values in self.cpu_env.step_targets().items()}
        self._target_quat = jnp.asarray(self.cpu_env.schedule.object_quat_wxyz)
        lift = self.cpu_env.lift_phase.astype(np.int32)
        self._lift_cumulative = jnp.asarray(np.cumsum(lift))
        self._steps = self.cpu_env.schedule.steps
        self._weights = self.cpu_env.reward_weights
        index = self.cpu_env.scene_index
        self._index = index
        self._muscles, self._arm = _indices(index.muscles), _indices(index.position_actuators)
        self._object_rotation, self._object_translation = _indices(index.object_rotation_qpos), _indices(index.object_translation_dof)
        self._pip_joint = self.mj_model.joint(MIDDLE_PIP_JOINT).id

    # -- Brax's Env interface ---------------------------------------------------------------------

    @property
    def observation_size(self) -> int:
        return int(self.cpu_env.observation_space.shape[0])

    @property
    def action_size(self) -> int:
        return int(self.cpu_env.action_space.shape[0])

    @property
    def backend(self) -> str:
        return "mjx"

    @property
    def dt(self) -> float:
        """Control step (s)."""
        return self.cpu_env.dt

    @property
    def max_episode_steps(self) -> int:
        """The longest episode the task can have (Brax's ``episode_length``)."""
        return self.config.episode.episode_steps or max(self._steps - 1, 1)

    def reset(self, rng: jax.Array) -> State:
        """Start an episode at the config's start step (reference state initialisation)."""
        rng, start_rng, noise_rng = jax.random.split(rng, 3)
        step = self._start_step(start_rng)
        data = self.reference_state(step)
        if self.config.episode.reset_noise_std > 0:
            hand = slice(self._index.position_count, HAND_QPOS_DIM)
            noise = self.config.episode.reset_noise_std * jax.random.normal(noise_rng, (HAND_QPOS_DIM - self._index.position_count,))
            data = mjx.kinematics(self.model, data.replace(qpos=data.qpos.at[hand].add(noise)))
        planned = self._planned_steps(step)
        zero = jnp.zeros((), dtype=data.qpos.dtype)
        task = TaskState(data=data, step=step, episode_step=jnp.int32(0), successes=jnp.int32(0),
                         lift_successes=jnp.int32(0), accumulated_error_m=zero, planned_steps=planned,
                         planned_lift_steps=self._planned_lift_steps(step, planned), rng=rng)
        obs, task = self._observation(task)
        metrics = {name: zero for name in self.metric_names()}
        return State(pipeline_state=task, obs=obs, reward=zero, done=zero, metrics=metrics,
                     info={"time_out": zero})

    def step(self, state: State, action: jax.Array) -> State:
        """One control step: controls from ``action``, ``frame_skip`` physics steps, then the
        guard, termination, reward terms and metrics of the CPU env."""
        task = state.pipeline_state
        data = self.apply_action(task, action)
        data = jax.lax.fori_loop(0, self.config.action.frame_skip, lambda _, d: _like(mjx.step(self.model, d), d), data)
        diverged = self.diverged(data)
        data = mjx.kinematics(self.model, _where(diverged, self._reset_data, data))
        task = task.replace(data=data, step=task.step + 1, episode_step=task.episode_step + 1)
        measurement = self.measure(task)
        terminated = ~diverged & self.terminated(task, measurement)
        terms = self.reward_terms(task, measurement, terminated)
        metrics, task = self._metrics(task, measurement, terms)
        metrics["physics_diverged"] = diverged.astype(metrics["success"].dtype)
        out_of_time = self._out_of_time(task)
        reward = jnp.where(diverged, 0.0, sum(terms.values()))
        obs, task = self._observation(task)
        one = jnp.ones_like(state.reward)
        done = jnp.where(terminated | diverged | out_of_time, one, 0.0 * one)
        time_out = jnp.where(out_of_time & ~terminated & ~diverged, one, 0.0 * one)
        return state.replace(pipeline_state=task, obs=obs, reward=reward.astype(one.dtype), done=done, metrics=metrics,
                             info={**state.info, "time_out": time_out})

    # -- the task ---------------------------------------------------------------------------------

    def _start_step(self, rng: jax.Array) -> jax.Array:
        if self.config.episode.start == "pregrasp":
            return jnp.int32(self.cpu_env.schedule.pregrasp_step)
        if self.config.episode.start == "random_phase":
            latest = max(self._steps - self.config.episode.min_episode_steps, 0)
            return jax.random.randint(rng, (), 0, latest + 1, dtype=jnp.int32)
        return jnp.int32(0)

    def reference_state(self, step: jax.Array) -> mjx.Data:
        """Hand and object at reference step ``step``, at rest, muscles inactive (as the CPU env's
        ``set_reference_state``), with their kinematics: what the observation reads. (The CPU env
        runs the whole ``mj_forward``; a step recomputes everything else from qpos, qvel, act and ctrl,
        and kinematics alone compiles in a fraction of the time.)"""
        targets, index = self._targets, self._index
        hand_qpos = targets["hand_qpos"][step]
        qpos = self._reset_data.qpos.at[:HAND_QPOS_DIM].set(hand_qpos)
        qpos = qpos.at[index.object_qpos].set(targets["object_qpos"][step])
        ctrl = self._reset_data.ctrl.at[self._arm].set(hand_qpos[:index.position_count])
        return mjx.kinematics(self.model, self._reset_data.replace(qpos=qpos, ctrl=ctrl))

    def _planned_steps(self, start: jax.Array) -> jax.Array:
        if self.config.episode.episode_steps:
            return jnp.int32(self.config.episode.episode_steps)
        return jnp.maximum(self._steps - 1 - start, 1).astype(jnp.int32)

    def _planned_lift_steps(self, start: jax.Array, planned: jax.Array) -> jax.Array:
        """Lift-phase steps among reference steps min(start + i, N − 1), i = 1..planned."""
        last = self._steps - 1
        cumulative, end = self._lift_cumulative, jnp.minimum(start + planned, last)
        held = jnp.maximum(start + planned - last, 0) * self._targets["lift_phase"][last]
        return (cumulative[end] - cumulative[jnp.minimum(start, last)] + held).astype(jnp.int32)

    def _reference_step(self, task: TaskState) -> jax.Array:
        return jnp.minimum(task.step, self._steps - 1)

    def apply_action(self, task: TaskState, action: jax.Array) -> mjx.Data:
        """The controls of a normalised action (the CPU env's ``apply_action``, plain muscles)."""
        index, data = self._index, task.data
        a = jnp.clip(action, -1.0, 1.0).astype(data.ctrl.dtype)
        arm = a[self._arm]
        if self.config.action.arm_action == "reference_offset":
            next_step = jnp.minimum(task.step + 1, self._steps - 1)
            arm = self.config.action.arm_offset_scale * arm + self._targets["hand_qpos"][next_step, :index.position_count]
        ctrl = data.ctrl.at[self._arm].set(jnp.clip(arm, index.position_low, index.position_high))
        ctrl = ctrl.at[self._muscles].set(1.0 / (1.0 + jnp.exp(-5.0 * (a[self._muscles] - 0.5))))
        return data.replace(ctrl=ctrl)

    @staticmethod
    def diverged(data: mjx.Data) -> jax.Array:
        """Whether the state is non-finite or beyond :data:`MAX_STATE_VALUE` (the physics guard)."""
        state = jnp.concatenate([data.qpos, data.qvel, data.act, data.qacc])
        return ~jnp.all(jnp.isfinite(state) & (jnp.abs(state) <= MAX_STATE_VALUE))

    def measure(self, task: TaskState) -> dict[str, jax.Array]:
        """What the rewards and metrics read from the state (the CPU env's ``measure``)."""
        data, index, k = task.data, self._index, self._reference_step(task)
        keypoints = jnp.concatenate([data.xpos[index.wrist][None], data.site_xpos[index.tips]])
        keypoints = keypoints - self._targets["tracked_m"][k]
        object_com, wrist = data.xipos[index.object_com], data.xipos[index.wrist]
        target_com = self._targets["target_com_m"][k]
        target_quat = self._target_quat[k]
        cosine = jnp.minimum(1.0, jnp.abs(data.xquat[index.object_root] @ target_quat))
        return {"object_com_m": object_com, "target_com_m": target_com,
                "keypoint_errors_m": jnp.linalg.norm(keypoints, axis=1),
                "object_error_m": jnp.linalg.norm(object_com - target_com),
                "wrist_object_m": jnp.linalg.norm(object_com - wrist),
                "rotation_error_rad": 2.0 * jnp.arccos(cosine)}

    def terminated(self, task: TaskState, m: dict[str, jax.Array]) -> jax.Array:
        """MyoDex's failure conditions (manipulation mode), as the CPU env's ``terminated``."""
        if self.config.mode == "prior":
            return jnp.bool_(False)
        far_object, far_wrist = self.config.termination.terminate_object_error_m, self.config.termination.terminate_wrist_object_m
        lost = m["object_error_m"] >= far_object if far_object is not None else jnp.bool_(False)
        reference_near = self._targets["reference_wrist_object_m"][self._reference_step(task)] < (far_wrist or 0.0)
        away = (m["wrist_object_m"] >= far_wrist) & reference_near if far_wrist is not None else jnp.bool_(False)
        return lost | away

    def reward_terms(self, task: TaskState, m: dict[str, jax.Array], terminated: jax.Array) -> dict[str, jax.Array]:
        """Each weighted reward term (the CPU env's ``reward_terms``; no contact terms)."""
        weights = self._weights
        demo = rewards.demo_reward(m["keypoint_errors_m"], weights)
        remaining = jnp.maximum(task.planned_steps - task.episode_step, 0)
        return {
            "demo": demo,
            "object": rewards.object_reward(m["object_error_m"], m["rotation_error_rad"], weights, exp=jnp.exp),
            "wrist_object": rewards.wrist_object_reward(m["wrist_object_m"], weights, exp=jnp.exp),
            "contact": jnp.zeros_like(demo),
            "lift_bonus": rewards.lift_bonus(m["object_com_m"][2], m["target_com_m"][2], self.cpu_env.lift_z_m, weights),
            "termination": jnp.where(terminated, rewards.termination_charge(demo, remaining, weights), 0.0),
        }

    def _metrics(self, task: TaskState, m: dict[str, jax.Array], terms: dict[str, jax.Array]) -> tuple[dict, TaskState]:
        config, k = self.config, self._reference_step(task)
        error = m["object_error_m"]
        success = error <= config.score.success_threshold_m
        lift_phase = self._targets["lift_phase"][k]
        accumulated = task.accumulated_error_m + error + jnp.where(
            error > config.score.accumulated_error_threshold_m, config.score.accumulated_error_penalty_m, 0.0)
        task = task.replace(successes=task.successes + success, lift_successes=task.lift_successes + (success & lift_phase),
                            accumulated_error_m=accumulated)
        data = task.data
        float_type = data.qpos.dtype
        lift_rate = jnp.where(task.planned_lift_steps > 0, task.lift_successes / jnp.maximum(task.planned_lift_steps, 1), jnp.nan)
        metrics = {
            "success": success, "object_error_m": error, "rotation_error_rad": m["rotation_error_rad"],
            "accumulated_error_m": accumulated,
            "pip_wrist_m": jnp.linalg.norm(data.xanchor[self._pip_joint] - data.xpos[self._index.wrist]),
            "mean_activation": data.act.sum() / self.mj_model.na,
            **{f"reward_{name}": value for name, value in terms.items()},
            "success_rate": task.successes / task.planned_steps, "lift_phase": lift_phase,
            "lift_success_rate": lift_rate, "reference_step": k,
        }
        return {name: jnp.asarray(value).astype(float_type) for name, value in metrics.items()}, task

    @staticmethod
    def metric_names() -> tuple[str, ...]:
        """The keys of ``state.metrics`` (the CPU env's per-step ``info``)."""
        terms = ("demo", "object", "wrist_object", "contact", "lift_bonus", "termination")
        return ("success", "object_error_m", "rotation_error_rad", "accumulated_error_m", "pip_wrist_m",
                "mean_activation", *(f"reward_{t}" for t in terms), "success_rate", "lift_phase",
                "lift_success_rate", "reference_step", "physics_diverged")

    def _out_of_time(self, task: TaskState) -> jax.Array:
        reference_over = task.step >= self._steps - 1
        limit = self.config.episode.episode_steps
        if limit is None:
            return reference_over
        return (task.episode_step >= limit) | (reference_over & (not self.config.episode.hold_last_frame))

    def _observation(self, task: TaskState) -> tuple[jax.Array, TaskState]:
        data, k = task.data, self._reference_step(task)
        kinematics = jnp.concatenate([
            data.qpos[:HAND_QPOS_DIM], data.qvel[:HAND_QPOS_DIM], data.xipos[self._index.object_com],
            data.qpos[self._object_rotation], data.qvel[self._object_translation],
        ])
        if self.config.observation.obs_noise_std > 0:
            rng, noise_rng = jax.random.split(task.rng)
            kinematics = kinematics * (1.0 + self.config.observation.obs_noise_std * jax.random.normal(noise_rng, kinematics.shape))
            task = task.replace(rng=rng)
        observation = jnp.concatenate([kinematics, self._targets["time_encoding"][k],
                                       self._targets["keypoints_m"][k].ravel()])
        return observation.astype(jnp.float32), task


def rollout(env: MjxTrackingEnv, actions: np.ndarray, seed: int = 0, step_fn=None, reset_fn=None) -> dict[str, np.ndarray]:
    """Play ``actions`` (steps × batch × action) on ``env`` batched from reference-state starts
    (``seed``); returns per step ``obs``, ``reward``, ``done``, ``qpos`` and each metric, as arrays of
    shape steps × batch (× size). ``step_fn`` / ``reset_fn``: already jitted batched functions to reuse."""
    reset_fn = reset_fn or jax.jit(jax.vmap(env.reset))
    step_fn = step_fn or jax.jit(jax.vmap(env.step))
    state = reset_fn(jax.random.split(jax.random.PRNGKey(seed), actions.shape[1]))
    records: dict[str, list] = {}
    for action in actions:
        state = step_fn(state, jnp.asarray(action))
        values = {"obs": state.obs, "reward": state.reward, "done": state.done, "qpos": state.pipeline_state.data.qpos,
                  **state.metrics}
        for name, value in values.items():
            records.setdefault(name, []).append(np.asarray(value))
    return {name: np.stack(values) for name, values in records.items()}


def cpu_rollout(env: TrackingEnv, actions: np.ndarray, seed: int = 0) -> dict[str, np.ndarray]:
    """The same record as :func:`rollout` from the CPU env, one episode per column of ``actions``
    (steps × batch × action), each from ``env.reset(seed=seed)``; a step after the episode ended
    repeats its last record (as a done MJX environment is no longer compared)."""
    columns = []
    for b in range(actions.shape[1]):
        env.reset(seed=seed)
        records: dict[str, list] = {}
        done = False
        for action in actions[:, b]:
            if not done:
                obs, reward, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                values = {"obs": obs, "reward": reward, "done": float(done), "qpos": env.data.qpos.copy(),
                          **{name: float(info[name]) for name in MjxTrackingEnv.metric_names()}}
            for name, value in values.items():
                records.setdefault(name, []).append(np.asarray(value))
        columns.append({name: np.stack(values) for name, values in records.items()})
    return {name: np.stack([c[name] for c in columns], axis=1) for name in columns[0]}


def max_differences(mjx_record: dict[str, np.ndarray], cpu_record: dict[str, np.ndarray]) -> dict[str, float]:
    """Largest absolute difference of each recorded quantity (NaN where both are NaN counts as equal)."""
    return {name: float(np.nanmax(np.where(np.isnan(cpu_record[name]) & np.isnan(value), 0.0,
                                            np.abs(value - cpu_record[name]))))
            for name, value in mjx_record.items()}
