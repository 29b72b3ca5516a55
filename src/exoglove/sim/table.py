"""The table top of the myodm scene and how far an object is above it."""

from __future__ import annotations

import copy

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


#: Damping of the object's six joints while it settles (N·s/m on the slides, N·m·s/rad on the hinges): a tilted
#: can comes to rest on its base, a lying one rolls to the side its centre of mass is lowest on, slowly, instead
#: of rolling away.
SETTLE_DAMPING = (2.0, 0.02)
#: Longest an object settles (seconds); it stops earlier once it is still (:data:`SETTLED_SPEED_M_S`).
SETTLE_SECONDS = 10.0
#: Speed (m/s; rad/s for the turn) below which a settling object counts as still, checked every 0.1 s.
SETTLED_SPEED_M_S = 5e-4


def settled_pose(model: mujoco.MjModel, name: str, pos_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
    """(position, wxyz quaternion) of the body origin of object ``name`` after it settles on the table from the
    given pose, alone (every other body's collisions off) and damped (:data:`SETTLE_DAMPING`), then moved across
    the table so that its centre of mass is above where it was: the nearest pose the simulator holds still, at the
    recorded place (a lying can rolls centimetres while it settles). A recorded first pose tilted by the pose
    estimate's error (DexYCB cans 7–25°) otherwise tips over or rolls centimetres before any hand reaches it."""
    alone = copy.copy(model)
    objects = set(int(g) for g in object_collision_geoms(model, name)) | {table_top_geom(model)}
    for g in range(model.ngeom):
        if g not in objects:
            alone.geom_contype[g] = alone.geom_conaffinity[g] = 0
    joints = [model.joint(j).id for j in OBJECT_JOINTS]
    for i, joint in enumerate(joints):
        alone.dof_damping[model.jnt_dofadr[joint]] = SETTLE_DAMPING[i // 3]
    data = mujoco.MjData(alone)
    qpos_adr = model.jnt_qposadr[joints[0]]
    data.qpos[qpos_adr:qpos_adr + 6] = object_qpos(np.asarray(pos_m), np.asarray(quat_wxyz))
    mujoco.mj_forward(alone, data)
    body = model.body(name).id
    start_com = data.xipos[body].copy()
    dofs = [model.jnt_dofadr[joint] for joint in joints]
    check = max(int(0.1 / alone.opt.timestep), 1)
    for step in range(1, int(SETTLE_SECONDS / alone.opt.timestep) + 1):
        mujoco.mj_step(alone, data)
        if step % check == 0 and np.abs(data.qvel[dofs]).max() < SETTLED_SPEED_M_S:
            break
    mujoco.mj_kinematics(alone, data)
    back = np.array([*(start_com[:2] - data.xipos[body][:2]), 0.0])  # the flat table: the same rest, where it was
    return data.xpos[body] + back, data.xquat[body].copy()
