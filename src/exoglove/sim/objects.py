"""YCB objects from MyoSuite's ``simhive/YCB_sim``, mounted on the six object joints of myodm."""

from __future__ import annotations

import functools

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from exoglove.errors import UserError
from exoglove.sim.assets import ycb_objects_xml

#: The six object joints of myodm's ``myohand_object.xml``: three slides then three hinges.
OBJECT_JOINTS = ("OBJTx", "OBJTy", "OBJTz", "OBJRx", "OBJRy", "OBJRz")

#: Where an object rests at the start of an episode (table frame, metres): myodm's spawn point.
SPAWN_XY_M = (0.0, 0.0)

#: The paper's six DexYCB objects.
PAPER_OBJECTS = (
    "002_master_chef_can",
    "004_sugar_box",
    "005_tomato_soup_can",
    "006_mustard_bottle",
    "007_tuna_fish_can",
    "008_pudding_box",
)


class UnknownObjectError(UserError):
    """An object name that is not in the YCB_sim catalogue."""

    def __init__(self, name: str, where: str = ""):
        self.name = name
        super().__init__(f"{where}unknown object {name!r}; valid objects are: {', '.join(catalogue())}")


def _ycb_spec() -> mujoco.MjSpec:
    return mujoco.MjSpec.from_file(str(ycb_objects_xml()))


def _keep_only_assets_of(spec: mujoco.MjSpec, body: mujoco.MjsBody) -> None:
    """Delete the meshes, materials and textures of ``spec`` that ``body``'s geoms do not use: the
    YCB file holds every object's, and attaching copies them all (ten 4096² textures, 500 MB per
    compiled model, of which one object's is drawn)."""
    materials = {geom.material for geom in body.geoms if geom.material}
    meshes = {geom.meshname for geom in body.geoms if geom.meshname}
    textures = {texture for material in spec.materials if material.name in materials for texture in material.textures if texture}
    for element in [m for m in spec.meshes if m.name not in meshes] + [m for m in spec.materials if m.name not in materials] \
            + [t for t in spec.textures if t.name not in textures]:
        spec.delete(element)


def _object_name(body: mujoco.MjsBody) -> str | None:
    meshes = {geom.meshname for geom in body.geoms if geom.meshname}
    return meshes.pop() if len(meshes) == 1 else None


@functools.cache
def catalogue() -> tuple[str, ...]:
    """Names of every YCB object MyoSuite ships a model for, sorted (e.g. ``005_tomato_soup_can``)."""
    spec = _ycb_spec()  # bodies are views into the spec: keep it alive while reading them
    names = [_object_name(body) for body in spec.bodies]
    return tuple(sorted(name for name in names if name))


def check_object_name(name: str) -> str:
    """Return ``name`` if it is catalogued, else raise :class:`UnknownObjectError`."""
    if name not in catalogue():
        raise UnknownObjectError(name)
    return name


def add_object(spec: mujoco.MjSpec, name: str) -> mujoco.MjsBody:
    """Add YCB object ``name`` to ``spec`` on myodm's object joints, resting at the spawn point.

    The YCB_sim body (visual mesh, primitive collision geoms with their masses) is attached as it is
    in MyoSuite, with its free joint replaced by myodm's three slide and three hinge joints (class
    ``grab``: unlimited, margin 1 cm, armature 1e-3, friction loss 1e-3). The visual mesh is made
    massless so that the object's mass is the YCB mass given on the collision geoms (the YCB_sim file
    lets the visual mesh add density-based mass on top).
    """
    check_object_name(name)
    source_spec = _ycb_spec()
    source = next(b for b in source_spec.bodies if _object_name(b) == name)
    for joint in list(source.joints):
        source_spec.delete(joint)
    source.pos, source.quat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
    _keep_only_assets_of(source_spec, source)
    for geom in source.geoms:
        if geom.contype == 0 and geom.conaffinity == 0:
            geom.mass = 0.0

    body = spec.worldbody.add_body(name=name, pos=[*SPAWN_XY_M, 0.0])
    for axis, joint_name in zip(np.vstack([np.eye(3), np.eye(3)]), OBJECT_JOINTS):
        kind = mujoco.mjtJoint.mjJNT_SLIDE if joint_name.startswith("OBJT") else mujoco.mjtJoint.mjJNT_HINGE
        body.add_joint(
            name=joint_name, type=kind, axis=axis, limited=mujoco.mjtLimited.mjLIMITED_FALSE,
            margin=0.01, armature=0.001, damping=0.0, frictionloss=0.001,
        )
    body.add_frame().attach_body(source, f"{name}/", "")
    return body


def object_qpos(pos_m: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 6) values of the object joints that put the body at ``pos_m`` with ``quat_wxyz``.

    The three hinges OBJRx, OBJRy, OBJRz are chained, so their angles are intrinsic x-y-z Euler angles.
    """
    rotation = Rotation.from_quat(np.asarray(quat_wxyz)[..., [1, 2, 3, 0]])
    return np.concatenate([pos_m, rotation.as_euler("XYZ")], axis=-1)


def object_collision_geoms(model: mujoco.MjModel, name: str) -> np.ndarray:
    """Ids of the geoms of object ``name`` that take part in contacts."""
    root = model.body(name).id
    in_object = model.body_rootid[model.geom_bodyid] == model.body_rootid[root]
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    return np.flatnonzero(in_object & collides & (model.body_weldid[model.geom_bodyid] != 0))


def object_centre_offset_m(model: mujoco.MjModel, name: str) -> np.ndarray:
    """Centre of the object's collision bounding box in its body frame (metres).

    DexYCB poses refer to the centred YCB-Video models; YCB_sim bodies have their origin at the
    object's base. This offset converts one into the other.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    corners = np.vstack([_aabb_corners(model, data, g) for g in object_collision_geoms(model, name)])
    body = model.body(name).id
    local = (corners - data.xpos[body]) @ data.xmat[body].reshape(3, 3)
    return (local.min(axis=0) + local.max(axis=0)) / 2


def _aabb_corners(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    centre, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    local = centre + signs * half
    return data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T


class ObjectPhysics:
    """Scales the object's mass (and inertia) and every geom's friction of ``model`` (changed in place: give it a
    private copy) from their values when this was made, as another object or another day would: the grasp search
    checks a grasp under it, ``exoglove evaluate --robustness`` a policy, and training may draw it each episode
    (``TrackingConfig.episode.physics_perturbation``). A contact takes the larger friction of its two geoms, so scaling
    every geom's scales every contact's."""

    def __init__(self, model: mujoco.MjModel, name: str):
        self.model = model
        root = model.body(name).id
        self.bodies = np.array([b for b in range(root, model.nbody) if _descends(model, b, root)])
        self.mass, self.inertia = model.body_mass[self.bodies].copy(), model.body_inertia[self.bodies].copy()
        self.friction = model.geom_friction[:, 0].copy()

    def scale(self, mass_scale: float = 1.0, friction_scale: float = 1.0) -> None:
        """Set the object's mass and inertia to ``mass_scale`` × and every friction to ``friction_scale`` × the original."""
        self.model.body_mass[self.bodies] = mass_scale * self.mass
        self.model.body_inertia[self.bodies] = mass_scale * self.inertia
        self.model.geom_friction[:, 0] = friction_scale * self.friction


def _descends(model: mujoco.MjModel, body: int, root: int) -> bool:
    """Whether ``body`` is ``root`` or below it."""
    while body > root:
        body = int(model.body_parentid[body])
    return body == root
