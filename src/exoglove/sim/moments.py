"""Actuator moment arms as a dense matrix (MuJoCo keeps them sparse in ``MjData.actuator_moment``), and muscle
force as a linear function of activation."""

from __future__ import annotations

import mujoco
import numpy as np


def actuator_moments(model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
    """(nu, nv) moment arms dL/dq of every actuator's transmission at ``data``'s last ``mj_forward``
    (into ``out`` if given, to spare the allocation on a hot path)."""
    moment = np.zeros((model.nu, model.nv)) if out is None else out
    mujoco.mju_sparse2dense(moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind)
    return moment


def muscle_linear_forces(model: mujoco.MjModel, data: mujoco.MjData, muscles: np.ndarray,
                         act_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(G, b): the force of each of ``muscles`` (actuator ids; ``act_index`` their activation addresses) is
    ``G · activation + b`` at ``data``'s state (N; MuJoCo's sign: pulling is negative), from MuJoCo's own muscle
    model (``mj_fwdActuation`` at activation 0 and 1; ``data.act`` and the forces are restored)."""
    saved = data.act.copy()
    data.act[act_index] = 0.0
    mujoco.mj_fwdActuation(model, data)
    bias = data.actuator_force[muscles].copy()
    data.act[act_index] = 1.0
    mujoco.mj_fwdActuation(model, data)
    gain = data.actuator_force[muscles] - bias
    data.act[:] = saved
    mujoco.mj_fwdActuation(model, data)
    return gain, bias
