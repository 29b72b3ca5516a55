"""The task half of ``TrackingEnv.step`` for many environments at once.

Once each environment's physics has advanced (:meth:`TrackingEnv.advance_physics`, on worker threads),
:func:`finish_steps` reads their ``MjData`` into (n_envs, …) arrays and computes observations, reward
terms, metrics, terminations and truncations with numpy in one pass. The task's formulas are the
per-environment ones, shared: :func:`~exoglove.tasks.terms.weighted_reward_terms`,
:func:`~exoglove.tasks.terms.myodex_failure` and :func:`~exoglove.tasks.terms.out_of_time` take
arrays, as do the terms of :mod:`exoglove.tasks.rewards`. ``TrackingEnv.step`` stays the reference;
``tests/test_vector.py`` asserts that both give the same rewards, observations and metrics.

Batched are unwrapped environments of one class whose step is the task's plus its
:meth:`TrackingEnv.finish_step` (``TrackingEnv``, ``GloveEnv``: :attr:`TrackingEnv.batchable_step`) that share one
:class:`TrackingConfig`; references, objects and scenes may differ. :func:`batchable` says whether a set of
environments qualifies.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from exoglove.envs.tracking import TrackingEnv
from exoglove.sim.scene import HAND_QPOS_DIM
from exoglove.tasks import rewards
from exoglove.tasks.terms import (REWARD_INFO_KEYS, Measurement, inertia_quat_wxyz, myodex_failure, out_of_time,
                                  weighted_reward_terms)

#: Rows of the gathered kinematics: hand qpos, hand qvel, object centre of mass, object hinge angles,
#: object linear velocity (the observation's first part, as ``TrackingEnv._observation``).
_KINEMATICS = 2 * HAND_QPOS_DIM + 9


def batchable(envs: Sequence[Any]) -> bool:
    """Whether :func:`finish_steps` computes the steps of ``envs``: all unwrapped, of one class whose step
    is batchable (:attr:`TrackingEnv.batchable_step`), with one task configuration."""
    return (all(isinstance(env, TrackingEnv) and type(env) is type(envs[0]) for env in envs) and envs[0].batchable_step
            and all(env.config == envs[0].config for env in envs))


class _Gathered:
    """One step's state of a batch of environments, read from their ``MjData`` (metres, radians), with
    their counters advanced as ``TrackingEnv.step`` advances them."""

    def __init__(self, envs: Sequence[TrackingEnv]):
        n, keypoints, obs_dim = len(envs), envs[0].keypoint_count, envs[0].observation_space.shape[0]
        self.keypoint_delta_m = np.empty((n, keypoints, 3))
        self.object_com_m, self.wrist_com_m, self.target_com_m = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        self.object_quat, self.target_quat = np.empty((n, 4)), np.empty((n, 4))
        self.pip_wrist_m, self.inertia_frame = np.empty((n, 3)), np.empty((n, 9))
        self.observation = np.empty((n, obs_dim))
        """The observations before noise and float32: kinematics, then time encoding and keypoints."""
        scalars = [self._read(i, env) for i, env in enumerate(envs)]
        (self.diverged, self.step, self.episode_step, self.reference_steps, self.planned_steps, self.lift_z_m,
         self.reference_wrist_object_m, self.terminate_object_error_m, self.lift_phase) = np.array(scalars).T
        self.diverged, self.lift_phase = self.diverged.astype(bool), self.lift_phase.astype(bool)
        self.reference_step = np.minimum(self.step, self.reference_steps - 1).astype(int)

    def _read(self, i: int, env: TrackingEnv) -> tuple:
        diverged = env.take_physics_result()
        k = env.count_step()
        data, index, schedule, targets = env.data, env.scene_index, env.schedule, env.step_targets()
        env.read_keypoints_m(data, self.keypoint_delta_m[i])
        self.keypoint_delta_m[i] -= schedule.tracked_m[k]
        self.object_com_m[i], self.wrist_com_m[i] = data.xipos[index.object_com], data.xipos[index.wrist]
        self.target_com_m[i], self.target_quat[i] = targets["target_com_m"][k], schedule.object_quat_wxyz[k]
        self.object_quat[i], self.inertia_frame[i] = data.xquat[index.object_root], data.ximat[index.object_com]
        self.pip_wrist_m[i] = data.xanchor[index.middle_pip] - data.xpos[index.wrist]
        row, encoding = self.observation[i], targets["time_encoding"][k]
        row[:HAND_QPOS_DIM], row[HAND_QPOS_DIM:2 * HAND_QPOS_DIM] = data.qpos[:HAND_QPOS_DIM], data.qvel[:HAND_QPOS_DIM]
        row[2 * HAND_QPOS_DIM:_KINEMATICS - 6] = self.object_com_m[i]
        row[_KINEMATICS - 6:_KINEMATICS - 3] = data.qpos[index.object_rotation_qpos]
        row[_KINEMATICS - 3:_KINEMATICS] = data.qvel[index.object_translation_dof]
        row[_KINEMATICS:_KINEMATICS + len(encoding)] = encoding
        row[_KINEMATICS + len(encoding):] = schedule.keypoints_m[k].ravel()
        far_object = env.terminate_object_error_m
        return (diverged, env.step_count, env.episode_step, schedule.steps, env.planned_steps, env.lift_z_m,
                targets["reference_wrist_object_m"][k], np.nan if far_object is None else far_object, env.lift_phase[k])

    def measurement(self, envs: Sequence[TrackingEnv]) -> Measurement:
        """The batch's :class:`Measurement` (arrays over the environments)."""
        touching, on_table = np.zeros(len(envs), dtype=int), np.zeros(len(envs), dtype=bool)
        if envs[0].needs_contacts:
            for i, env in enumerate(envs):
                touching[i], on_table[i] = env.contacts()
        return Measurement(
            object_com_m=self.object_com_m, object_quat_wxyz=self.object_quat, object_inertia_frame=self.inertia_frame,
            target_com_m=self.target_com_m, target_quat_wxyz=self.target_quat, wrist_com_m=self.wrist_com_m,
            keypoint_errors_m=np.sqrt(np.einsum("nij,nij->ni", self.keypoint_delta_m, self.keypoint_delta_m)),
            object_error_m=_norm(self.object_com_m - self.target_com_m),
            wrist_object_m=_norm(self.object_com_m - self.wrist_com_m),
            rotation_error_rad=rewards.rotation_error_rad(self.object_quat, self.target_quat),
            touching_digits=touching, object_on_table=on_table)


def _norm(vectors: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ni,ni->n", vectors, vectors))


def finish_steps(envs: Sequence[TrackingEnv]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[dict]]:
    """What ``TrackingEnv.step`` returns, for environments whose physics has advanced
    (:meth:`TrackingEnv.advance_physics`): observations (n, obs) float32, rewards, terminated and
    truncated (n,), and the infos. Needs :func:`batchable` ``envs``."""
    config, weights = envs[0].config, envs[0].reward_weights
    batch = _Gathered(envs)
    m = batch.measurement(envs)
    terminated = np.zeros(len(envs), dtype=bool)
    if config.mode != "prior":
        far_object = None if config.termination.terminate_object_error_m is None else batch.terminate_object_error_m
        failed = myodex_failure(m, batch.reference_wrist_object_m, far_object, config.termination.terminate_wrist_object_m)
        terminated |= failed & ~batch.diverged
    remaining = np.maximum(batch.planned_steps - batch.episode_step, 0)
    terms = weighted_reward_terms(weights, m, _reward_rotation(m, weights), batch.lift_z_m, terminated, remaining)
    reward = np.where(batch.diverged, 0.0, sum(terms.values()))
    truncated = batch.diverged | out_of_time(config, batch.step, batch.episode_step, batch.reference_steps)
    infos = _infos(envs, batch, m, terms)
    observations = _observations(envs, batch)
    reward = np.array([env.finish_step(o, r, info) for env, o, r, info in zip(envs, observations, reward.tolist(), infos)])
    return observations, reward, terminated, truncated, infos


def _reward_rotation(m: Measurement, weights: rewards.RewardConfig) -> np.ndarray:
    if weights.rotation_error == "geodesic":
        return m.rotation_error_rad
    inertia = np.array([inertia_quat_wxyz(frame) for frame in m.object_inertia_frame])
    return rewards.rotation_error_rad(inertia, m.target_quat_wxyz, weights.rotation_error)


def _infos(envs: Sequence[TrackingEnv], batch: _Gathered, m: Measurement,
           terms: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The per-environment ``info`` dicts (and the success counters), as ``TrackingEnv._metrics``."""
    errors = m.object_error_m.tolist()
    rotations, pip = m.rotation_error_rad.tolist(), _norm(batch.pip_wrist_m).tolist()
    term_lists = {REWARD_INFO_KEYS[name]: value.tolist() for name, value in terms.items()}
    infos = []
    for i, (env, k, lift_phase, diverged) in enumerate(zip(envs, batch.reference_step.tolist(),
                                                            batch.lift_phase.tolist(), batch.diverged.tolist())):
        counted = env.record_success(errors[i], lift_phase)
        infos.append({
            "success": counted["success"], "object_error_m": errors[i], "rotation_error_rad": rotations[i],
            "accumulated_error_m": counted["accumulated_error_m"], "pip_wrist_m": pip[i],
            "mean_activation": float(env.data.act.sum()) / env.model.na,
            **{key: values[i] for key, values in term_lists.items()},
            "success_rate": counted["success_rate"], "lift_phase": lift_phase,
            "lift_success_rate": counted["lift_success_rate"], "reference_step": k, "physics_diverged": diverged,
        })
    return infos


def _observations(envs: Sequence[TrackingEnv], batch: _Gathered) -> np.ndarray:
    """The observations, as ``TrackingEnv._observation`` (each environment's own noise stream)."""
    observation, noise_std = batch.observation, envs[0].config.observation.obs_noise_std
    if noise_std > 0:
        noise = np.array([env.np_random.standard_normal(_KINEMATICS) for env in envs])
        observation[:, :_KINEMATICS] *= 1.0 + noise_std * noise
    return observation.astype(np.float32)
