"""The table top of the myodm scene and how far an object is above it."""

from __future__ import annotations

import mujoco
import numpy as np

from exoglove.sim.objects import OBJECT_JOINTS, object_collision_geoms, object_qpos

TABLE_BODY = "simpleGraniteTable"
#: Height of the table top in the scene frame (metres): myodm puts it at z = 0.
TABLE_TOP_Z_M = 0.0


def table_top_geom(model: mujoco.MjModel) -> int:
    """Id of the table's top plate (the highest collision box of the table body, or its plane in the
    ``mjx`` collision geometry)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    body = model.body(TABLE_BODY).id
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g]]
    def top_z_m(g: int) -> float:
        half_height = 0.0 if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE else model.geom_size[g, 2]
        return data.geom_xpos[g, 2] + half_height
    return max(geoms, key=top_z_m)


def object_clearance_m(model: mujoco.MjModel, name: str, pos_m, quat_wxyz) -> float:
    """Signed distance from object ``name`` at the given pose to the table top (< 0: penetrating)."""
    data = mujoco.MjData(model)
    qpos_adr = model.jnt_qposadr[model.joint(OBJECT_JOINTS[0]).id]
    data.qpos[qpos_adr:qpos_adr + 6] = object_qpos(np.asarray(pos_m), np.asarray(quat_wxyz))
    mujoco.mj_kinematics(model, data)
    top = table_top_geom(model)
    return min(mujoco.mj_geomDistance(model, data, g, top, 1.0, None)
               for g in object_collision_geoms(model, name))
