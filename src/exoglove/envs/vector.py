"""Many tracking environments stepped together on several cores.

``BatchedTrackingVecEnv`` is Stable-Baselines3's ``DummyVecEnv`` (same seeding, auto-reset,
``terminal_observation`` and ``TimeLimit.truncated``) whose step runs as a pipeline over chunks of its
environments, two chunks per thread: the main thread hands a chunk's actions (:meth:`TrackingEnv.apply_action`,
with the CMC feed-forward's solve) and physics (:meth:`TrackingEnv.advance_physics`: MuJoCo releases the GIL) to a
worker thread (what the chunk's class prepares for them all comes first: :meth:`TrackingEnv.prepare_chunk_actions`,
a glove chunk's frozen-hand actions in one call), then, chunk by
chunk as the physics completes, computes the task half of the step (observations, rewards, metrics,
terminations) while the workers step the later chunks. The task half is batched over each chunk
(:func:`exoglove.envs.batched.finish_steps`) when the environments are unwrapped ``TrackingEnv`` of one
configuration (:func:`exoglove.envs.batched.batchable`; :attr:`BatchedTrackingVecEnv.batched`), else each
environment's own ``step`` runs once all the physics is done. Every environment steps in its own
``MjData``, so the results are those of a ``DummyVecEnv`` of the same environments, step for step.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

from exoglove.envs.batched import batchable, finish_steps
from exoglove.envs.tracking import TrackingEnv

#: Caps :func:`available_cores` (``exoglove sweep`` sets it to each task's CPUs, so tasks do not oversubscribe).
THREADS_VARIABLE = "EXOGLOVE_THREADS"
#: Chunks of environments per physics thread: the main thread finishes one chunk's steps while the
#: workers step the next ones.
CHUNKS_PER_THREAD = 2


def available_cores() -> int:
    """CPU cores this process may run on, at most ``$EXOGLOVE_THREADS`` when that is set."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    cap = os.environ.get(THREADS_VARIABLE, "")
    return max(min(cores, int(cap)), 1) if cap.isdigit() else cores


def _act_and_advance(envs: Sequence[TrackingEnv], arguments: Sequence[tuple]) -> None:
    """Each environment's actions (``arguments``: its :meth:`TrackingEnv.apply_action` arguments), then its physics."""
    for env, argument in zip(envs, arguments):
        env.apply_action(*argument)
        env.advance_physics()


def _action_arguments(envs: list[TrackingEnv], actions: np.ndarray) -> list[tuple]:
    """The chunk's :meth:`TrackingEnv.apply_action` arguments, prepared by its class
    (:meth:`TrackingEnv.prepare_chunk_actions`) when all its environments are of one class, else each
    environment's own action."""
    kind = type(envs[0]) if all(type(env) is type(envs[0]) for env in envs) else TrackingEnv
    return kind.prepare_chunk_actions(envs, actions)


def _wait(physics: Future | None) -> None:
    if physics is not None:
        physics.result()


class BatchedTrackingVecEnv(DummyVecEnv):
    """A ``DummyVecEnv`` of :class:`TrackingEnv` (possibly wrapped) whose physics runs on ``n_threads``
    threads beside its batched task logic (see the module docstring).

    Args:
        env_fns: Functions that build the environments.
        n_threads: Threads for the physics; default: the available cores (1: all in the calling thread).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], n_threads: int | None = None):
        super().__init__(list(env_fns))
        self.tracking_envs: list[TrackingEnv] = [env.unwrapped for env in self.envs]
        if not all(isinstance(env, TrackingEnv) for env in self.tracking_envs):
            raise TypeError("BatchedTrackingVecEnv steps TrackingEnv environments only")
        self.n_threads = n_threads or available_cores()
        self.batched = all(env is env.unwrapped for env in self.envs) and batchable(self.tracking_envs)
        """Whether the task half of the step is batched; else each environment's own ``step`` computes it."""
        self._pool = ThreadPoolExecutor(self.n_threads, "physics") if self.n_threads > 1 else None
        chunks = min(self.num_envs, CHUNKS_PER_THREAD * self.n_threads) if self._pool else 1
        bounds = np.linspace(0, self.num_envs, chunks + 1).round().astype(int)
        self.chunks = tuple(slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]))
        """The chunks of environments the step hands to the physics threads (one with a single thread)."""

    def _start_physics(self, chunk: slice) -> Future | None:
        """Start the chunk's step on a worker (or here with one thread): what its class prepares for the chunk
        here (a glove chunk's hand actions in one call), then, per environment there, its actions (with the CMC
        feed-forward's solve: MuJoCo and daqp work beside the other chunks) and its physics."""
        envs = self.tracking_envs[chunk]
        work = (envs, _action_arguments(envs, self.actions[chunk]))
        if self._pool is None:
            _act_and_advance(*work)
            return None
        return self._pool.submit(_act_and_advance, *work)

    def step_wait(self):
        running = [self._start_physics(chunk) for chunk in self.chunks]
        if not self.batched:
            for physics in running:
                _wait(physics)
            return super().step_wait()
        for chunk, physics in zip(self.chunks, running):
            _wait(physics)
            self._finish(chunk)
        # the infos are new dicts every step: DummyVecEnv's deep copy of them is not needed
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), list(self.buf_infos)

    def _finish(self, chunk: slice) -> None:
        """The batched task half of the chunk's step, then DummyVecEnv's bookkeeping and auto-reset."""
        observations, rewards, terminated, truncated, infos = finish_steps(self.tracking_envs[chunk])
        self.buf_rews[chunk], self.buf_dones[chunk] = rewards, terminated | truncated
        self.buf_obs[None][chunk] = observations
        for i, observation, info, term, trunc in zip(range(chunk.start, chunk.stop), observations, infos,
                                                     terminated.tolist(), truncated.tolist()):
            info["TimeLimit.truncated"] = trunc and not term
            if term or trunc:
                info["terminal_observation"] = observation
                self.buf_obs[None][i], self.reset_infos[i] = self.envs[i].reset()
            self.buf_infos[i] = info

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
        super().close()
