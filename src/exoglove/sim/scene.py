"""The myodm tabletop scene built with ``mujoco.MjSpec``: MyoHand, arm mount, table, one object.

Nothing is written to disk: the tabletop model is read from the installed myosuite package and
extended in memory.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Literal

import mujoco
import numpy as np

from exoglove.errors import UserError
from exoglove.sim.assets import tabletop_xml
from exoglove.sim.glove import GloveConfig, add_glove
from exoglove.sim.impairment import Impairment, apply_impairment
from exoglove.sim.objects import add_object
from exoglove.sim.table import TABLE_BODY

#: The arm mount's joints (position actuators kp 175 / 150), first in qpos.
ARM_JOINTS = ("ARTx", "ARTy", "ARTz", "ARRx", "ARRy", "ARRz")
#: Arm mount + hand degrees of freedom: 6 + 23.
HAND_QPOS_DIM = 29
#: The MyoHand body whose origin is the wrist keypoint.
WRIST_BODY = "lunate"
#: Fingertip sites, thumb to little finger.
FINGERTIP_SITES = ("THtip", "IFtip", "MFtip", "RFtip", "LFtip")
#: The middle finger's proximal interphalangeal joint (the paper's Fig. 6 measures it to the wrist).
MIDDLE_PIP_JOINT = "pm3_flexion"
#: Camera close to the object spawn point, added for renders (myodm's cameras are far away).
OBJECT_CAMERA = "object_cam"


#: MyoSuite's whole-body skeleton mesh on the arm mount (visual only: no contacts).
FULL_BODY_MESH_GEOM = "body"


def make_full_body_massless(spec: mujoco.MjSpec) -> None:
    """Take the mass out of the whole-body skeleton mesh the arm mount carries.

    It is a visual mesh (no contacts) with density 1000, i.e. 77 kg on the mount: with it, the mount's
    position actuators (kp 175 N/m, damping 20) move the hand with a period of about 4 s, far slower
    than a human reach (DexYCB wrists approach at up to 0.8 m/s). Without it the mount carries the
    arm bones and the hand (≈5 kg). Visual meshes are massless here, as for the YCB objects.
    """
    spec.geom(FULL_BODY_MESH_GEOM).mass = 0.0


#: The arm mount's position gains are raised this much above myodm's (175 N/m, 150 N·m/rad).
MOUNT_GAIN_SCALE = 10.0
#: Damping of the mount's slides (N·s/m) and hinges (N·m·s/rad), myodm: 20 for all six.
MOUNT_DAMPING = (120.0, 15.0)


def stiffen_arm_mount(spec: mujoco.MjSpec) -> None:
    """Make the arm mount a stiff positioner: position gains × :data:`MOUNT_GAIN_SCALE`, damping
    :data:`MOUNT_DAMPING` (near critical for the ≈5 kg it carries).

    The mount stands for the human arm, which is not what the study is about; with myodm's gains
    the wrist trails a DexYCB reach by 5 cm (median) to 14 cm even without the skeleton mesh's mass,
    with these by 2 cm (median) and 5.5 cm at most (tomato can, zero action, reference-offset targets).
    """
    for joint_name in ARM_JOINTS:
        joint = spec.joint(joint_name)
        joint.damping = MOUNT_DAMPING[0] if joint_name.startswith("ART") else MOUNT_DAMPING[1]
        actuator = spec.actuator(f"A_{joint_name}")
        gain, bias = list(actuator.gainprm), list(actuator.biasprm)
        gain[0] *= MOUNT_GAIN_SCALE
        bias[1] *= MOUNT_GAIN_SCALE
        actuator.gainprm, actuator.biasprm = gain, bias


#: How the arm mount moves the hand: ``actuated``, the stiffened myodm position actuators (they lag a
#: fast reference by centimetres); ``positioner``, a heavy, very stiff positioner that follows its
#: targets within millimetres and that contacts cannot push (it stands in for a human arm that
#: carries the hand where the recording says; the study is about the hand).
Mount = Literal["actuated", "positioner"]
#: How far the arm mount reaches: ``model``, the myodm joint ranges (ARTz ±0.1 m, ARRy ±0.5 rad: the
#: references that lift the object 18–27 cm run into them, and their carry presses the object into the
#: hand where they bind); ``actuators``, each mount joint's range widened to its position actuator's
#: control range (ARTz −0.5…0.3 m, ARRy ±1.75 rad; :func:`widen_mount_to_actuators`).
MountReach = Literal["model", "actuators"]
#: Armature of each mount joint as a positioner (kg; kg·m² for the hinges).
POSITIONER_ARMATURE = 100.0
#: Position gain of each mount joint as a positioner (N/m; N·m/rad): ω = √(kp / armature) = 100 rad/s.
POSITIONER_KP = 1.0e6


def make_mount_a_positioner(spec: mujoco.MjSpec) -> None:
    """Turn the arm mount into a heavy, critically damped positioner (see :data:`Mount`)."""
    damping = 2.0 * np.sqrt(POSITIONER_KP * POSITIONER_ARMATURE)
    for joint_name in ARM_JOINTS:
        joint = spec.joint(joint_name)
        joint.armature, joint.damping = POSITIONER_ARMATURE, damping
        actuator = spec.actuator(f"A_{joint_name}")
        gain, bias = list(actuator.gainprm), list(actuator.biasprm)
        gain[0], bias[1] = POSITIONER_KP, -POSITIONER_KP
        actuator.gainprm, actuator.biasprm = gain, bias
        actuator.forcelimited = False


def widen_mount_to_actuators(spec: mujoco.MjSpec) -> None:
    """Widen each arm-mount joint's range to its position actuator's control range (never narrower)."""
    for joint_name in ARM_JOINTS:
        joint, actuator = spec.joint(joint_name), spec.actuator(f"A_{joint_name}")
        joint.range = [min(joint.range[0], actuator.ctrlrange[0]), max(joint.range[1], actuator.ctrlrange[1])]


#: How contacts resolve friction: ``myodm``, MyoSuite's settings (pyramidal cone, impratio 1: soft
#: friction, a held object creeps out of a grip); ``grip``, an elliptic cone with impratio 10, what
#: MuJoCo's documentation advises for grasping (friction constraints harder than normal ones, so
#: contacts do not slip under load). 1.01–1.09× an oracle run's cost (``benchmarks/speed/bench_oracles.py``).
Contact = Literal["myodm", "grip"]
#: Friction-to-normal impedance ratio of the ``grip`` contact setting.
GRIP_IMPRATIO = 10.0


def make_contacts_grip(spec: mujoco.MjSpec) -> None:
    """Elliptic friction cones and impratio :data:`GRIP_IMPRATIO` (see :data:`Contact`)."""
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = GRIP_IMPRATIO


#: Which collision geometry the scene has: ``mujoco``, myodm's; ``mjx``, what MJX's collision functions
#: cover (it has no ellipsoid–box, ellipsoid–cylinder nor cylinder–box pair): the five fingertip
#: ellipsoids become spheres of the ellipsoid's smallest semi-axis and the table's top box a plane at its
#: top surface, its other boxes without collision (:func:`make_collision_mjx`). Both backends can run
#: either; CPU and GPU results compare on ``mjx``.
Collision = Literal["mujoco", "mjx"]


#: Grid spacing of the ``mjx`` table plane (rendering only).
PLANE_GRID_M = 0.05


def make_collision_mjx(spec: mujoco.MjSpec) -> None:
    """The ``mjx`` collision geometry (see :data:`Collision`): fingertip ellipsoids → spheres, the
    table's top box → a plane at its top surface, the table's other boxes → no collision."""
    for geom in _colliding_geoms(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            geom.type, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, [min(geom.size), 0.0, 0.0]
    table = _colliding_geoms(spec.body(TABLE_BODY).geoms)
    top = max(table, key=lambda g: g.pos[2] + g.size[2])
    for geom in table:
        if geom is not top:
            geom.contype = geom.conaffinity = 0
    top.type = mujoco.mjtGeom.mjGEOM_PLANE
    top.pos = [top.pos[0], top.pos[1], top.pos[2] + top.size[2]]
    top.size = [top.size[0], top.size[1], PLANE_GRID_M]


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    """Solver options that make the physics cheaper; the defaults keep myodm's model as it is. Each
    option is validated on the executable tomato-can reference and the committed tomato-can policy
    (BENCHMARKS.md, "Issue 14 ... session 6"): use one only where that tolerance is good enough."""

    solver_tolerance: float | None = None
    """Tolerance of MuJoCo's Newton solver (``opt.tolerance``: the relative cost improvement at which it
    stops iterating); ``None``: myodm's 1e-8. 1e-6 made the grasp's physics steps 4–9% cheaper with the
    committed tomato-can policy's 30 trials and the reference's oracles unchanged in success."""


def apply_physics(spec: mujoco.MjSpec, physics: PhysicsConfig) -> None:
    """Set ``physics``'s options on the scene (nothing for the defaults); refuses a tolerance outside
    (0, 1) with one line naming ``--solver-tolerance`` (checked here, when a command builds its scene,
    not at parsing: the command line's parser would wrap the message in its own box)."""
    if physics.solver_tolerance is not None:
        if not 0.0 < physics.solver_tolerance < 1.0:
            raise UserError(f"--solver-tolerance (physics.solver_tolerance) must be in (0, 1), got {physics.solver_tolerance}")
        spec.option.tolerance = physics.solver_tolerance


def _colliding_geoms(geoms) -> list:
    """Those of ``geoms`` (a spec's or a body's) that take part in collisions."""
    return [g for g in geoms if g.contype or g.conaffinity]


def compensate_arm_gravity(spec: mujoco.MjSpec) -> int:
    """Give every body carried by the arm mount full gravity compensation; returns how many.

    The myodm mount carries MyoSuite's 77 kg ``full_body`` skeleton mesh as well as the arm and hand,
    and its position actuators (kp 175 N/m) cannot hold that against gravity: in MyoSuite's own
    TrackEnv the mount falls to ARTz's lower limit and the hand cannot be lifted by it. Here the mount
    is a gravity-compensated positioner, as a human arm holds the hand up; the object is not
    compensated, so the hand still has to grip against the object's weight.
    """
    stack = [spec.joint(ARM_JOINTS[0]).parent]
    count = 0
    while stack:
        body = stack.pop()
        body.gravcomp = 1.0
        count += 1
        stack.extend(body.bodies)
    return count


def build_scene_spec(object_name: str | None, impairment: Impairment | None = None,
                     glove: GloveConfig | None = None, mount: Mount = "actuated",
                     contact: Contact = "myodm", collision: Collision = "mujoco",
                     physics: PhysicsConfig = PhysicsConfig(), mount_reach: MountReach = "model") -> mujoco.MjSpec:
    """Return the editable scene: myodm's tabletop with ``object_name`` (or no object if ``None``),
    the arm mount gravity-compensated, freed of the skeleton mesh's mass and stiffened
    (:func:`compensate_arm_gravity`, :func:`make_full_body_massless`, :func:`stiffen_arm_mount`), the
    muscles weakened by
    ``impairment``, the exoglove added if ``glove`` is given, and the mount made a positioner with
    ``mount="positioner"`` (:func:`make_mount_a_positioner`), and contacts that grip with
    ``contact="grip"`` (:func:`make_contacts_grip`), and MJX's collision geometry with
    ``collision="mjx"`` (:func:`make_collision_mjx`), and ``physics``'s options (:func:`apply_physics`),
    and the mount's ranges widened with ``mount_reach="actuators"`` (:func:`widen_mount_to_actuators`)."""
    spec = mujoco.MjSpec.from_file(str(tabletop_xml()))
    spec.modelname = f"exoglove {object_name or 'hand only'}"
    make_full_body_massless(spec)
    compensate_arm_gravity(spec)
    stiffen_arm_mount(spec)
    if mount == "positioner":
        make_mount_a_positioner(spec)
    if mount_reach == "actuators":
        widen_mount_to_actuators(spec)
    if contact == "grip":
        make_contacts_grip(spec)
    if collision == "mjx":
        make_collision_mjx(spec)
    apply_physics(spec, physics)
    if impairment is not None:
        apply_impairment(spec, impairment)
    if glove is not None:
        add_glove(spec, glove)
    if object_name is not None:
        add_object(spec, object_name)
    spec.worldbody.add_camera(
        name=OBJECT_CAMERA, pos=[0.32, -0.32, 0.22], xyaxes=[0.632, 0.775, 0.0, -0.31, 0.253, 0.916]
    )
    return spec


def build_scene(object_name: str | None, impairment: Impairment | None = None,
                glove: GloveConfig | None = None, mount: Mount = "actuated", contact: Contact = "myodm",
                collision: Collision = "mujoco", physics: PhysicsConfig = PhysicsConfig(),
                mount_reach: MountReach = "model") -> mujoco.MjModel:
    """Compile the scene for ``object_name``: 35 qpos (29 without object), 45 actuators (+3 with the
    glove), 39 muscles."""
    return build_scene_spec(object_name, impairment, glove, mount, contact, collision, physics, mount_reach).compile()


@functools.cache
def shared_scene(object_name: str | None, impairment: Impairment | None = None,
                 glove: GloveConfig | None = None, mount: Mount = "actuated", contact: Contact = "myodm",
                 collision: Collision = "mujoco", physics: PhysicsConfig = PhysicsConfig(),
                 mount_reach: MountReach = "model") -> mujoco.MjModel:
    """A compiled scene shared by read-only users (geometry queries, kinematics, environments):
    never modify it."""
    return build_scene(object_name, impairment, glove, mount, contact, collision, physics, mount_reach)


def pip_wrist_distance_m(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Distance from the middle finger's PIP joint to the wrist (the paper's Fig. 6), from kinematics."""
    pip = data.xanchor[model.joint(MIDDLE_PIP_JOINT).id]
    return float(np.linalg.norm(pip - data.xpos[model.body(WRIST_BODY).id]))


def subtree_geoms(model: mujoco.MjModel, body: str | int, colliding: bool | None = None) -> np.ndarray:
    """Ids of the geoms of ``body`` and its descendants; ``colliding`` True / False keeps only those
    that can / cannot collide (contype or conaffinity set)."""
    root = model.body(body).id
    inside = np.zeros(model.nbody, dtype=bool)
    inside[root] = True
    for child in range(root + 1, model.nbody):  # MuJoCo numbers bodies depth-first: parents come first
        inside[child] = inside[model.body_parentid[child]]
    geoms = np.flatnonzero(inside[model.geom_bodyid])
    if colliding is None:
        return geoms
    can_collide = (model.geom_contype[geoms] != 0) | (model.geom_conaffinity[geoms] != 0)
    return geoms[can_collide == colliding]


def hand_geoms(model: mujoco.MjModel, colliding: bool | None = True) -> np.ndarray:
    """The geoms of the arm mount and the MyoHand (the body the first mount joint moves, and below)."""
    return subtree_geoms(model, int(model.jnt_bodyid[model.joint(ARM_JOINTS[0]).id]), colliding)

#: The bodies of each digit whose surfaces make a grasp's contacts: proximal and distal thumb; the
#: proximal, middle and distal phalanges of each finger.
DIGIT_BODIES = {"thumb": ("proximal_thumb", "distal_thumb"),
                **{name: tuple(f"{part}ph{finger}" for part in ("prox", "mid", "dist"))
                   for finger, name in zip(range(2, 6), ("index", "middle", "ring", "little"))}}

#: The hand's joints by part, in qpos order after the arm mount (forearm rotation; the wrist's
#: deviation and flexion; the thumb; each finger's MCP flexion and abduction, PIP, DIP).
HAND_JOINT_GROUPS = {"pro_sup": ("pro_sup",), "wrist": ("deviation", "flexion"),
                     "thumb": ("cmc_abduction", "cmc_flexion", "mp_flexion", "ip_flexion"),
                     **{name: (f"mcp{finger}_flexion", f"mcp{finger}_abduction", f"pm{finger}_flexion", f"md{finger}_flexion")
                        for finger, name in zip(range(2, 6), ("index", "middle", "ring", "little"))}}

#: Flexion joints of the index to little finger (MCP, PIP, DIP); positive angles close the hand.
FINGER_FLEXION_JOINTS = tuple(f"{joint}{finger}_flexion" for finger in range(2, 6) for joint in ("mcp", "pm", "md"))
#: Flexion joints a squeeze closes further (+ closes the fingers; the thumb's ``cmc_flexion`` closes with −).
SQUEEZE_JOINTS = {**dict.fromkeys(FINGER_FLEXION_JOINTS, 1), "cmc_flexion": -1}


def squeeze_offsets(model: mujoco.MjModel, squeeze_rad: float) -> np.ndarray:
    """(29,) joint offsets: ``squeeze_rad`` on each of :data:`SQUEEZE_JOINTS` in its closing direction
    (a grip needs its targets slightly inside the object)."""
    offsets = np.zeros(HAND_QPOS_DIM)
    for name, sign in SQUEEZE_JOINTS.items():
        offsets[model.jnt_qposadr[model.joint(name).id]] = sign * squeeze_rad
    return offsets
