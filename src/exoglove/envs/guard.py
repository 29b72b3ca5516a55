"""Detects a physics blow-up after a control step: MuJoCo's automatic reset or a non-finite state.

When MuJoCo meets a bad position, velocity or acceleration (NaN, Inf or beyond ``mjMAXVAL``) it
raises a warning and resets ``MjData`` by itself, time included, then carries on; a step loop that
does not look goes on from the model's default pose as if nothing happened. The guard looks at three
things: the warning counters of the stepped ``MjData``; the time, which after ``frame_skip`` steps
must have advanced by exactly that many timesteps (the only sign left when the stepping happened in
another ``MjData``, as in a batched rollout; it misses a reset in the very first substep of an
episode that starts at time 0); and whether the state is still finite.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

#: The warnings that mean MuJoCo found the state unusable and reset it.
DIVERGENCE_WARNINGS = np.array([mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                                mujoco.mjtWarning.mjWARN_BADQPOS], dtype=int)


class PhysicsGuard:
    """Checks one ``MjData`` after each control step."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        self._data = data
        self._timestep = model.opt.timestep
        self._warnings = self._warning_count()

    def _warning_count(self) -> int:
        return int(self._data.warning.number[DIVERGENCE_WARNINGS].sum())

    def diverged(self, time_before_s: float, physics_steps: int, stepped_here: bool = True) -> bool:
        """Whether the state reset itself or is no longer finite since ``time_before_s``.

        Args:
            time_before_s: ``data.time`` before the control step.
            physics_steps: Physics steps the control step took.
            stepped_here: Whether the stepping happened in this ``MjData`` (so its warnings count).
        """
        data = self._data
        warned = False
        if stepped_here:
            warnings = self._warning_count()
            warned, self._warnings = warnings != self._warnings, warnings
        reset = abs(data.time - time_before_s - physics_steps * self._timestep) > self._timestep / 2
        return warned or reset or not math.isfinite(data.qpos.sum() + data.qvel.sum() + data.act.sum())
