"""The virtual soft exoglove: tendons on the index and middle fingers (or the fingers
``GloveConfig.fingers`` names) and a thumb-opposition cable.

Modelled on tendon-driven soft gloves (Exo-Glove Poly; Rho et al., RA-L 2021): a cable runs from an
actuator on the forearm through sheaths sewn on the glove and ends at the fingertip; the sheath is
anchored at the wrist strap, so the cable puts no moment on the wrist (its sites start on the carpal
``lunate`` body, distal to the wrist joints). On the palmar side
it flexes the finger (contraction), on the dorsal side it extends it (extension). In MuJoCo each cable
is a spatial tendon through sites on the metacarpal and the proximal, middle and distal phalanges
(one over each knuckle, one mid-segment, like the glove's sheaths); one
actuator pulls the contraction cables of both fingers and one the extension cables, each cable
branching at the wrist over a pulley (divisor 2, a whiffletree: each finger gets half the tension; with
more fingers, an equal share each).
A third actuator pulls a cable from the thumb metacarpal across the palm, so it can only rotate the
thumb inward (opposition at the CMC joint), never out. A design may add cables
(``GloveConfig.extra_cables``; not in the paper's glove), each with its own actuator after the three:
``thumb_flexion`` on the palmar side of the thumb to its tip (the line of FPL) and ``thumb_extension``
on the dorsal side (the line of EPL), routed like the finger cables from the wrist strap; ``thumb_cmc_extension``
from the wrist strap to the head of the thumb metacarpal on the side that extends the CMC joint (EPL's
moment there); and ``forearm_pronation``, a sleeve cable from a strap below the elbow (on the ulna) to
one around the radius a few centimetres further down, a quarter turn round the forearm, so that its
pull pronates the forearm as pronator teres does (the one extra cable with a moment on the forearm); and
``wrist_ulnar_flexion``, from a strap on the distal forearm over the pisiform to the base of the fifth
metacarpal along the line of flexor carpi ulnaris (the MyoHand's own FCU path sites, distal of the elbow),
so that its pull flexes the wrist and deviates it toward the ulna (the one extra cable with a moment on the
wrist); and ``finger_ulnar_deviation``, from the wrist strap along the ulnar side of each glove finger's metacarpal to
the middle of its proximal phalanx (a whiffletree as the contraction cable's), so that its pull turns the MCP joints
toward the ulna as the ulnar interossei do (UI_UB2, UI_UB3: negative ``mcp*_abduction``).

Assumptions: the glove is massless and adds no contact geometry (fabric is thin next to the
fingers' collision capsules); sheath friction is a constant tendon friction loss (default 0.5 N) and
there are no other sheath losses; cables are inextensible and can only pull (commands in [0, 1]);
routing sites sit ``sheath_offset_m`` from the bone axis. Actuator forces are limited to
``*_force_limit_n`` (the whole cable; each finger branch carries its share).
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import mujoco
import numpy as np

from exoglove.errors import UserError
from exoglove.sim.moments import actuator_moments

#: The paper's glove's actuators in action order.
GLOVE_ACTUATORS = ("glove_contraction", "glove_extension", "glove_thumb")
#: The paper's glove's tendons.
GLOVE_TENDONS = ("glove_contraction_cable", "glove_extension_cable", "glove_thumb_cable")
#: Cables a design may add, each with its own actuator ``glove_<cable>`` after the paper's three.
ExtraCable = Literal["thumb_flexion", "thumb_extension", "thumb_cmc_extension", "forearm_pronation", "wrist_ulnar_flexion",
                     "finger_ulnar_deviation"]
EXTRA_CABLES: tuple[ExtraCable, ...] = ("thumb_flexion", "thumb_extension", "thumb_cmc_extension", "forearm_pronation",
                                        "wrist_ulnar_flexion", "finger_ulnar_deviation")
#: Every actuator a glove design can have, in action order.
ALL_GLOVE_ACTUATORS = GLOVE_ACTUATORS + tuple(f"glove_{cable}" for cable in EXTRA_CABLES)
#: Per finger: metacarpal, phalanges, fingertip site, MCP flexion joint.
_FINGERS = {
    "index": ("secondmc", "proxph2", "midph2", "distph2", "IFtip", "mcp2_flexion"),
    "middle": ("thirdmc", "proxph3", "midph3", "distph3", "MFtip", "mcp3_flexion"),
    "ring": ("fourthmc", "proxph4", "midph4", "distph4", "RFtip", "mcp4_flexion"),
    "little": ("fifthmc", "proxph5", "midph5", "distph5", "LFtip", "mcp5_flexion"),
}
#: The thumb's route for the extra cables: metacarpal, phalanges, tip site, MP flexion joint.
_THUMB = ("firstmc", "proximal_thumb", "distal_thumb", "THtip", "mp_flexion")
#: The side of the thumb each extra cable runs on.
_EXTRA_CABLE_SIDES: dict[str, str] = {"thumb_flexion": "palmar", "thumb_extension": "dorsal"}
#: The forearm-pronation sleeve: its straps' distances down the forearm from the pronation axis's
#: anchor at the elbow (m), and their distance from that axis (the forearm's radius, m).
_SLEEVE_STRAPS_M = (0.04, 0.08)
_SLEEVE_RADIUS_M = 0.03
#: The fingers a glove's contraction and extension cables can run along.
Finger = Literal["index", "middle", "ring", "little"]
_GLOVE_RGBA = {"palmar": [0.1, 0.4, 0.9, 1.0], "dorsal": [0.95, 0.55, 0.1, 1.0], "thumb": [0.2, 0.8, 0.3, 1.0]}


class GloveError(UserError):
    """Glove settings outside their valid range."""


@dataclasses.dataclass(frozen=True)
class GloveConfig:
    """Design parameters of the exoglove."""

    contraction_force_limit_n: float = 40.0
    """Largest pull of the contraction actuator (N)."""
    extension_force_limit_n: float = 40.0
    """Largest pull of the extension actuator (N)."""
    thumb_force_limit_n: float = 10.0
    """Largest pull of the thumb-opposition cable (N)."""
    sheath_offset_m: float = 0.009
    """Distance of the cable from the bone axis (m)."""
    sheath_friction_n: float = 0.5
    """Friction loss of each cable in its sheaths (N)."""
    fingers: tuple[Finger, ...] = ("index", "middle")
    """The fingers the contraction and extension cables run along (the paper's glove: index and middle);
    each cable branches over a whiffletree, every finger getting an equal share of its pull."""
    extra_cables: tuple[ExtraCable, ...] = ()
    """Cables added to the paper's three (``thumb_flexion``, ``thumb_extension``, ``thumb_cmc_extension``,
    ``forearm_pronation``), each with its own actuator; the paper's glove has none."""
    extra_cable_force_limit_n: float = 20.0
    """Largest pull of each extra cable's actuator (N)."""

    def __post_init__(self):
        if not self.fingers or len(set(self.fingers)) != len(self.fingers) or not set(self.fingers) <= set(_FINGERS):
            raise GloveError(f"glove fingers = {list(self.fingers)}: give each of {', '.join(_FINGERS)} at most once, at least one")
        if len(set(self.extra_cables)) != len(self.extra_cables) or not set(self.extra_cables) <= set(EXTRA_CABLES):
            raise GloveError(f"glove extra_cables = {list(self.extra_cables)}: give each of {', '.join(EXTRA_CABLES)} at most once")
        for field in ("contraction_force_limit_n", "extension_force_limit_n", "thumb_force_limit_n", "extra_cable_force_limit_n"):
            value = getattr(self, field)
            if not 0.0 < value <= 500.0:
                raise GloveError(f"glove {field} = {value} N is outside (0, 500]")
        if not 0.002 <= self.sheath_offset_m <= 0.03:
            raise GloveError(f"glove sheath_offset_m = {self.sheath_offset_m} is outside [0.002, 0.03] m")
        if not 0.0 <= self.sheath_friction_n <= 20.0:
            raise GloveError(f"glove sheath_friction_n = {self.sheath_friction_n} is outside [0, 20] N")


def glove_actuators(config: GloveConfig) -> tuple[str, ...]:
    """The actuators of a glove design, in action order: the paper's three, then its extra cables'."""
    return tuple(name for name in ALL_GLOVE_ACTUATORS
                 if name in GLOVE_ACTUATORS or name.removeprefix("glove_") in config.extra_cables)


def glove_design(config: GloveConfig) -> str:
    """One line for a report: which cables the design has, and whether it is the paper's."""
    fingers = " + ".join(config.fingers)
    extra = "".join(f" + {cable.replace('_', ' ')} ({config.extra_cable_force_limit_n:g} N)" for cable in config.extra_cables)
    paper = " (the paper's design)" if config.fingers == GloveConfig().fingers and not extra else ""
    return (f"contraction and extension on {fingers} ({config.contraction_force_limit_n:g} / "
            f"{config.extension_force_limit_n:g} N), thumb opposition ({config.thumb_force_limit_n:g} N){extra}{paper}")


@dataclasses.dataclass(frozen=True)
class _Frame:
    pos: np.ndarray
    rotation: np.ndarray

    def local(self, world_point: np.ndarray) -> list[float]:
        return list(self.rotation.T @ (world_point - self.pos))


class _Hand:
    """The rest-pose kinematics of the hand in a spec, read from a compiled copy of it."""

    def __init__(self, spec: mujoco.MjSpec):
        self.model = spec.copy().compile()
        self.data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, self.data)

    def frame(self, body: str) -> _Frame:
        i = self.model.body(body).id
        return _Frame(self.data.xpos[i].copy(), self.data.xmat[i].reshape(3, 3).copy())


def _palmar_direction(hand: _Hand, tip_site: str, joint: str, flexion_rad: float = 0.3) -> np.ndarray:
    """World direction the fingertip moves when the finger flexes (``joint`` turned by ``flexion_rad``; for an
    abduction joint: the side it turns to), across the finger's axis."""
    model, data = hand.model, hand.data
    probe = mujoco.MjData(model)
    probe.qpos[:] = data.qpos
    probe.qpos[model.jnt_qposadr[model.joint(joint).id]] += flexion_rad
    mujoco.mj_kinematics(model, probe)
    tip = model.site(tip_site).id
    motion = probe.site_xpos[tip] - data.site_xpos[tip]
    axis = data.site_xpos[tip] - data.xpos[model.body("lunate").id]
    axis /= np.linalg.norm(axis)
    palmar = motion - (motion @ axis) * axis
    return palmar / np.linalg.norm(palmar)


def _add_site(spec: mujoco.MjSpec, hand: _Hand, body: str, name: str, world_point: np.ndarray,
              rgba: list[float]) -> str:
    spec.body(body).add_site(name=name, pos=hand.frame(body).local(world_point), size=[0.003, 0, 0], rgba=rgba)
    return name


def _finger_sites(spec: mujoco.MjSpec, hand: _Hand, finger: str, side: str, config: GloveConfig) -> list[str]:
    """Sheath sites along a finger (or ``thumb``), over each knuckle and mid-segment, on one side."""
    model, data = hand.model, hand.data
    *bodies, tip, joint = _THUMB if finger == "thumb" else _FINGERS[finger]
    sign = 1.0 if side == "palmar" else -1.0
    flexion_rad = -0.3 if finger == "thumb" else 0.3  # the MyoHand's thumb MP and IP flex toward negative angles
    offset = sign * config.sheath_offset_m * _palmar_direction(hand, tip, joint, flexion_rad)
    ends = [hand.frame(b).pos for b in bodies[1:]] + [data.site_xpos[model.site(tip).id]]
    sites = []
    for body, end in zip(bodies, ends):
        if body != bodies[0]:  # over the joint (knuckle), so the cable keeps its moment arm when flexed
            sites.append(_add_site(spec, hand, body, f"glove_{side}_{finger}_{body}_joint", hand.frame(body).pos + offset,
                                   _GLOVE_RGBA[side]))
        sites.append(_add_site(spec, hand, body, f"glove_{side}_{finger}_{body}",
                               (hand.frame(body).pos + end) / 2 + offset, _GLOVE_RGBA[side]))
    return sites


def _add_cable(spec: mujoco.MjSpec, name: str, branches: list[list[str]], root: list[str], config: GloveConfig,
               rgba: list[float]) -> None:
    tendon = spec.add_tendon(name=name, width=0.0015, rgba=rgba, frictionloss=config.sheath_friction_n)
    for site in root:
        tendon.wrap_site(site)
    for branch in branches:
        if len(branches) > 1:
            tendon.wrap_pulley(len(branches))
            tendon.wrap_site(root[-1])
        for site in branch:
            tendon.wrap_site(site)


def _add_pull_actuator(spec: mujoco.MjSpec, name: str, tendon: str, force_limit_n: float) -> None:
    """Command in [0, 1] -> tendon force in [−limit, 0] (a pull shortens the cable)."""
    spec.add_actuator(name=name, target=tendon, trntype=mujoco.mjtTrn.mjTRN_TENDON,
                      gaintype=mujoco.mjtGain.mjGAIN_FIXED, gainprm=[-force_limit_n] + [0.0] * 9,
                      biastype=mujoco.mjtBias.mjBIAS_NONE, ctrllimited=True, ctrlrange=[0.0, 1.0],
                      forcelimited=True, forcerange=[-force_limit_n, 0.0])


def add_glove(spec: mujoco.MjSpec, config: GloveConfig = GloveConfig()) -> None:
    """Add the exoglove's sites, cables and three actuators to a MyoHand scene ``spec`` (its routing is
    placed on the hand's rest pose, read from a compiled copy of ``spec``)."""
    hand = _Hand(spec)
    wrist, forearm = hand.frame("lunate").pos, hand.frame("radius").pos
    palmar = _palmar_direction(hand, "MFtip", "mcp3_flexion")
    roots = {}
    for side, sign in (("palmar", 1.0), ("dorsal", -1.0)):
        offset = sign * (config.sheath_offset_m + 0.006) * palmar
        toward_forearm = (forearm - wrist) / np.linalg.norm(forearm - wrist)
        exit_site = _add_site(spec, hand, "lunate", f"glove_{side}_exit", wrist + 0.015 * toward_forearm + offset,
                              _GLOVE_RGBA[side])
        split_site = _add_site(spec, hand, "lunate", f"glove_{side}_split", wrist + offset, _GLOVE_RGBA[side])
        branches = [_finger_sites(spec, hand, finger, side, config) for finger in config.fingers]
        kind = "contraction" if side == "palmar" else "extension"
        roots[side] = [exit_site, split_site]
        _add_cable(spec, f"glove_{kind}_cable", branches, roots[side], config, _GLOVE_RGBA[side])
    thumb_offset = config.sheath_offset_m * palmar
    thumb_site = _add_site(spec, hand, "firstmc", "glove_thumb_metacarpal",
                           (hand.frame("firstmc").pos + hand.frame("proximal_thumb").pos) / 2 + thumb_offset,
                           _GLOVE_RGBA["thumb"])
    palm_site = _add_site(spec, hand, "fifthmc", "glove_thumb_palm",
                          (hand.frame("fifthmc").pos + hand.frame("proxph5").pos) / 2 + thumb_offset, _GLOVE_RGBA["thumb"])
    _add_cable(spec, "glove_thumb_cable", [[palm_site]], [thumb_site], config, _GLOVE_RGBA["thumb"])
    _add_pull_actuator(spec, "glove_contraction", "glove_contraction_cable", config.contraction_force_limit_n)
    _add_pull_actuator(spec, "glove_extension", "glove_extension_cable", config.extension_force_limit_n)
    _add_pull_actuator(spec, "glove_thumb", "glove_thumb_cable", config.thumb_force_limit_n)
    for name in glove_actuators(config)[len(GLOVE_ACTUATORS):]:
        root, branches, rgba = _extra_cable_route(spec, hand, name.removeprefix("glove_"), roots, config)
        _add_cable(spec, f"{name}_cable", branches, root, config, rgba)
        _add_pull_actuator(spec, name, f"{name}_cable", config.extra_cable_force_limit_n)


def _extra_cable_route(spec: mujoco.MjSpec, hand: _Hand, cable: str, roots: dict[str, list[str]],
                       config: GloveConfig) -> tuple[list[str], list[list[str]], list[float]]:
    """An extra cable's sites (added to ``spec``): its root, its branches (one, or one per glove finger for the
    finger cable's whiffletree) and its colour."""
    if cable == "finger_ulnar_deviation":
        return roots["palmar"], [_ulnar_sites(spec, hand, finger, config) for finger in config.fingers], _GLOVE_RGBA["thumb"]
    if cable == "forearm_pronation":
        route, rgba = _pronation_sites(spec, hand), _GLOVE_RGBA["thumb"]
    elif cable == "wrist_ulnar_flexion":
        route, rgba = _wrist_flexion_sites(spec, hand), _GLOVE_RGBA["palmar"]
    elif cable == "thumb_cmc_extension":
        route, rgba = roots["dorsal"][:1] + _thumb_cmc_sites(spec, hand, config), _GLOVE_RGBA["dorsal"]
    else:
        side = _EXTRA_CABLE_SIDES[cable]
        route, rgba = roots[side] + _finger_sites(spec, hand, "thumb", side, config), _GLOVE_RGBA[side]
    return route[:1], [route[1:]], rgba


def _thumb_cmc_sites(spec: mujoco.MjSpec, hand: _Hand, config: GloveConfig) -> list[str]:
    """The thumb-CMC-extension cable's end: over the CMC joint and on the metacarpal's head, on the side
    the metacarpal head moves to when the CMC joint extends (toward negative ``cmc_flexion``)."""
    model, data = hand.model, hand.data
    base, head = hand.frame("firstmc").pos, hand.frame("proximal_thumb").pos
    probe = mujoco.MjData(model)
    probe.qpos[:] = data.qpos
    probe.qpos[model.jnt_qposadr[model.joint("cmc_flexion").id]] -= 0.3
    mujoco.mj_kinematics(model, probe)
    motion = probe.xpos[model.body("proximal_thumb").id] - head
    axis = (head - base) / np.linalg.norm(head - base)
    side = motion - (motion @ axis) * axis
    offset = config.sheath_offset_m * side / np.linalg.norm(side)
    return [_add_site(spec, hand, "firstmc", "glove_thumb_cmc_joint", base + offset, _GLOVE_RGBA["dorsal"]),
            _add_site(spec, hand, "firstmc", "glove_thumb_cmc_head", head + offset, _GLOVE_RGBA["dorsal"])]


def _ulnar_sites(spec: mujoco.MjSpec, hand: _Hand, finger: str, config: GloveConfig) -> list[str]:
    """The finger-ulnar-deviation cable's sheaths on one finger: mid-metacarpal, over the MCP joint and mid-proximal
    phalanx, on the side the fingertip moves to when the MCP joint turns toward the ulna (negative abduction)."""
    metacarpal, proximal, middle, _, tip, flexion_joint = _FINGERS[finger]
    offset = config.sheath_offset_m * _palmar_direction(hand, tip, flexion_joint.replace("flexion", "abduction"), -0.3)
    base, knuckle, end = (hand.frame(body).pos for body in (metacarpal, proximal, middle))
    rgba = _GLOVE_RGBA["thumb"]
    return [_add_site(spec, hand, metacarpal, f"glove_ulnar_{finger}_{metacarpal}", (base + knuckle) / 2 + offset, rgba),
            _add_site(spec, hand, proximal, f"glove_ulnar_{finger}_{proximal}_joint", knuckle + offset, rgba),
            _add_site(spec, hand, proximal, f"glove_ulnar_{finger}_{proximal}", (knuckle + end) / 2 + offset, rgba)]


#: The wrist cable's route: FCU's path sites from the distal forearm down (its origin on the humerus is
#: above the elbow, where a glove ends).
_WRIST_FLEXION_SITES = ("FCU-P3", "FCU-P4", "FCU-P5")


def _wrist_flexion_sites(spec: mujoco.MjSpec, hand: _Hand) -> list[str]:
    """The wrist cable's strap on the distal forearm, its sheath over the pisiform and its end on the fifth
    metacarpal's base: where flexor carpi ulnaris runs (its moment: wrist flexion with ulnar deviation)."""
    model, data = hand.model, hand.data
    sites = []
    for name in _WRIST_FLEXION_SITES:
        i = model.site(name).id
        body = model.body(model.site_bodyid[i]).name
        sites.append(_add_site(spec, hand, body, f"glove_wrist_{body}", data.site_xpos[i].copy(), _GLOVE_RGBA["palmar"]))
    return sites


def _pronation_sites(spec: mujoco.MjSpec, hand: _Hand) -> list[str]:
    """The pronation sleeve's two straps: on the ulna below the elbow, and a quarter turn round the
    forearm on the radius further down, turned the way whose pull pronates (pronator teres' sign)."""
    model, data = hand.model, hand.data
    joint = model.joint("pro_sup").id
    anchor, axis = data.xanchor[joint].copy(), data.xaxis[joint].copy()
    down = hand.frame("lunate").pos - anchor
    down = (down @ axis) * axis / abs(down @ axis)
    across = np.cross(axis, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across)
    upper = anchor + _SLEEVE_STRAPS_M[0] * down + _SLEEVE_RADIUS_M * across
    lower_centre = anchor + _SLEEVE_STRAPS_M[1] * down
    pronator_sign = np.sign(_pronator_moment(model, data, joint))
    for turn in (1.0, -1.0):
        lower = lower_centre + _SLEEVE_RADIUS_M * turn * np.cross(axis, across)
        # torque of a pull on the radius strap toward the ulna strap, about the joint axis; a muscle's
        # moment arm is dL/dq, the opposite sign of the torque its pull gives
        torque = np.cross(lower - anchor, upper - lower) @ axis
        if np.sign(torque) == -pronator_sign:
            break
    return [_add_site(spec, hand, "ulna", "glove_sleeve_ulna", upper, _GLOVE_RGBA["thumb"]),
            _add_site(spec, hand, "radius", "glove_sleeve_radius", lower, _GLOVE_RGBA["thumb"])]


def _pronator_moment(model: mujoco.MjModel, data: mujoco.MjData, joint: int) -> float:
    """Pronator teres' moment arm (dL/dq, m) on the forearm's pronation joint at the rest pose."""
    probe = mujoco.MjData(model)
    probe.qpos[:] = data.qpos
    mujoco.mj_forward(model, probe)
    return float(actuator_moments(model, probe)[model.actuator("PT").id, model.jnt_dofadr[joint]])
