"""Actuator moment arms as a dense matrix (MuJoCo keeps them sparse in ``MjData.actuator_moment``)."""

from __future__ import annotations

import mujoco
import numpy as np


def actuator_moments(model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
    """(nu, nv) moment arms dL/dq of every actuator's transmission at ``data``'s last ``mj_forward``
    (into ``out`` if given, to spare the allocation on a hot path)."""
    moment = np.zeros((model.nu, model.nv)) if out is None else out
    mujoco.mju_sparse2dense(moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind)
    return moment
