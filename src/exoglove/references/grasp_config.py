"""Settings of the executable-grasp stage (:mod:`exoglove.references.grasp`), in a module of their own
so that the command line offers them without importing the stage's solver (its retargeting imports
mink and JAX: over a second at every start)."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import Literal

from exoglove.config import ConfigError, from_dict
from exoglove.errors import UserError
from exoglove.sim.objects import catalogue
from exoglove.references.penetration import MAX_PENETRATION_M
from exoglove.sim.scene import MountReach

#: The shortfall (metres) the approach lift accepts: a frame within a millimetre of the clearance counts
#: as clear, so a clearance must exceed it.
APPROACH_LIFT_STEP_M = 0.001
#: How far (metres) table distances are measured: clearances are asked below it.
TABLE_DISTANCE_RANGE_M = 0.1


@dataclasses.dataclass(frozen=True)
class GraspConfig:
    """Settings of the executable-grasp stage (metres, radians)."""

    squeeze_m: float = 0.001
    """Depth of the grasp's contacts inside the object surface (hand geoms are soft; load needs depth;
    the solved contacts scatter about a millimetre around it)."""
    touch_m: float = 0.0005
    """Clearance of the contacts in the touch posture before the squeeze."""
    max_other_depth_m: float = 0.0015
    """Deepest any other hand part may sit inside the object at the grasp."""
    approach_clearance_m: float = 0.005
    """Clearance every hand part keeps from the object before the closing."""
    table_clearance_m: float = 0.001
    """Clearance every hand part keeps from the table."""
    approach_lift_clearance_m: float | None = None
    """If set, the clearance every hand part keeps from the table during the approach, at each frame
    and halfway to the next (the control steps interpolate the frames linearly in joint space): where
    the approach comes closer, the arm mount lifts the whole hand (a smooth lift profile, back to zero
    at the last approach frame, within the mount's height range: where that binds, less; frames before the
    first clear one hold its posture). A hand that brushes the table on its way in is turned at the forearm
    by the contact, and the MyoHand has no supinator to turn it back (the chef can's approach: pro_sup
    runs from 0.3 to 2.3 rad). ``None``: no lift (the references the committed models trained on)."""
    approach_lift_smoothing_frames: float = 2.0
    """Standard deviation (frames) of the Gaussian that smooths the approach lift profile."""
    pregrasp_blend_frames: int = 0
    """If > 0, the last this many approach frames are blended (a cosine ramp) from the recorded approach
    onto a pre-grasp posture, the clear posture nearest the touch posture, and each closing and squeeze
    posture is pulled toward its start, the blend of pre-grasp → touch or touch → grasp
    (:attr:`continuity_weight`), instead of toward the human keypoints: the closing then starts where the MyoHand's grasp is, not where
    the human's hand was. Without it the closing of chef can 141841 jumps the mount 9.7 cm between two
    frames (33 ms) and knocks the can away; sugar box 142553's, 37.5 cm. 0: the recorded approach and
    independently solved closing postures (the references the committed models trained on)."""
    reach: Literal["recorded", "synthesized"] = "recorded"
    """The approach before the closing: ``recorded``, the IK frames (corrected where they come too close;
    the references the committed models trained on); ``synthesized``, a reach to the pre-grasp posture with
    the fingers opened (:mod:`exoglove.references.reach`; the approach's last posture is where it arrives),
    a motion the MyoHand's muscles follow where the retargeted one jumps by half a radian between frames."""
    reach_distance_m: float = 0.06
    """With ``reach="synthesized"``: how far from its pre-grasp place the hand starts (metres)."""
    reach_aperture_rad: float = 0.15
    """With ``reach="synthesized"``: how much further open than the pre-grasp posture each closing joint is
    on the way (radians)."""
    reach_closing_frames: int = 6
    """With ``reach="synthesized"``: frames over which the opened hand closes to the pre-grasp posture."""
    continuity_weight: float = 1.0
    """With :attr:`pregrasp_blend_frames`: weight (per metre or radian) pulling each joint of a pre-grasp,
    closing or squeeze posture toward its interpolated start."""

    human_contact_m: float = 0.02
    """A phalanx gets a contact target when, in the keypoint-IK posture at the grasp frame, it is this
    close to the object or inside it (the phalanges the human used); the others only keep clear."""
    motion_onset_m: float = 0.003
    """The grasp frame is set by the first frame whose object has moved this far."""
    lead_frames: int = 2
    """Frames between the grasp frame and the object's first motion."""
    grasp_waits_for_hand: bool = False
    """If set, the grasp frame waits, after the object's first motion, for the recorded hand: it is the first
    frame at which the keypoint-IK hand has its thumb and :attr:`arrival_share` of its phalanges on the object
    (within a centimetre; the share of the most it has there before the lift), but no later than
    :attr:`lead_frames` before the object is :attr:`lift_onset_m` above its start. DexYCB's object poses drift and
    the human pushes the object before closing on it (7 of the 22 development sequences "move" 2–6 frames before
    the hand arrives: at the motion-onset frame the thumb of chef can 20200820_135323 is 3.3 cm from the can, of
    tomato 20200820_140158 2.7 cm), and a grasp solved there pulls the hand centimetres from where the human
    closed it. ``False``: the motion-onset frame (session 4–10 references)."""
    arrival_share: float = 0.8
    """With :attr:`grasp_waits_for_hand`: share of the most phalanges on the object that makes the hand arrived."""
    lift_onset_m: float = 0.01
    """With :attr:`grasp_waits_for_hand`: the object's rise (metres, above its first height) by which it is held."""
    object_rests_until_grasp: bool = False
    """If set, the reference object rests where the simulator holds it until the grasp frame — its first pose
    settled on the table (:func:`exoglove.sim.table.settled_pose`) — and moves from there as recorded since the
    grasp frame. DexYCB's first pose is an estimate: in 8 of the 22 development sequences it is tilted enough that
    the simulated object tips or rolls 7–56 mm within a second before any hand reaches it, and the recorded poses
    drift by millimetres while the object stands. The shift at the grasp frame is recorded
    (``object_rest_shift_m``). ``False``: the recorded poses."""
    touch_frames: int = 2
    """Frames from the touch posture to the grasp posture."""
    closing_frames: int = 3
    """Frames from the last approach posture to the touch posture."""
    contact_weight: float = 10.0
    """Weight of a contact residual (per metre)."""
    clearance_weight: float = 20.0
    """Weight of a clearance residual (per metre)."""
    enclosure: Literal["normals", "centroid"] = "normals"
    """What makes the contacts surround the object (a wrap or pinch with the thumb opposed, not a flat
    hand on one side): ``normals``, the mean of the unit vectors from the object's centre of mass to
    the contact points is pulled to zero (balanced contact directions); ``centroid``, the contacts'
    centroid is pulled onto the centre of mass (a power wrap)."""
    enclosure_weight: float = 0.3
    """Weight of the enclosure residual (per unit vector; per metre with ``centroid``)."""
    wrist_weight: float = 0.3
    """Weight (per metre) of the wrist keypoint (low: the MyoHand's palm is longer than a human's, so
    its wrist must sit further back than the recorded one)."""
    thumb_weight: float = 2.0
    """Weight of the thumb-tip keypoint."""
    fingertip_weight: float = 0.3
    """Weight of each of the other four fingertip keypoints (low: the recorded tips lie inside the
    object for the MyoHand; the contact and enclosure terms place the fingers)."""
    thumb_torque_weight: float = 0.0
    """Weight of the share of the thumb's holding torque its muscles cannot make, a residual of every posture with
    contact targets (grasp, touch, squeeze and closing; :mod:`exoglove.references.thumb_torque`: 0.4–0.86 on most
    development grasps computed muscle control drops, ~0 on the one it carries best); 0: not asked."""
    posture_weight: float = 0.01
    """Weight pulling each joint toward the IK posture (per radian)."""
    carry_rotation_scale_m: float = 0.1
    """Metres per radian of wrist orientation error in the carry's fit."""
    carry_object_follows_hand: bool = False
    """After the grasp frame, replace the recorded object pose by the pose the grasped object has in the
    carried hand (the grasp's hand–object transform applied to the wrist pose the arm mount reaches). Where
    the mount reaches the recorded wrist pose this changes the object by the fit's residual; where it binds
    (a human who lifts the object higher than the mount's 0.3 m, or turns it further), the recorded carry
    pressed the object 9–25 mm into the hand (six of the 22 development sequences), and this reference
    carries it where the hand can. The largest change is recorded (``carry_object_shift_m``). ``False``: the
    recorded object pose (the references the committed session 4–9 models trained on)."""
    max_evaluations: int = 80
    """Residual evaluations per least-squares solve (times the number of joints for the Jacobian)."""
    grasp_starts: tuple[float, ...] = (0.0, 0.35, 0.7)
    """The grasp posture is solved from the approach posture with the finger flexion joints this share
    of the way to their closing limit (a power-grasp prior against straight fingers); the best fit wins."""
    grasp_start_lifts_m: tuple[float, ...] = (0.0,)
    """Each grasp start is also tried with the arm mount raised by these heights (metres): a hand whose
    keypoint-IK posture has the fingers inside a lying object is pushed out where it went in (the fingertips
    end on the near face); started above it, the solve can find the straddle the human used (chef can
    141841: thumb and fingers on either side of the lying can, the wrist beyond its end)."""
    grasp_start_reach: tuple[float, ...] = (0.0,)
    """Each grasp start is also tried with the arm mount moved this share of the way from where the
    keypoint-IK fingertips' centroid is to the object's centre of mass (0: where the human's hand was). Where
    the retargeted hand sits beside the object (keypoints centimetres off, a palm longer than the subject's:
    tomato 20200813_150308's palm lies on the table beside the can), a start around the object lets the
    solve find a wrap the human's hand placement does not give it."""
    mount_reach: MountReach = "model"
    """The arm mount's reach the grasp is solved for: ``model`` (myodm's joint ranges: ARTz ±0.1 m, where
    a reference lifting the object 18–27 cm binds and its carry presses the object into the hand) or
    ``actuators`` (the ranges widened to the mount actuators' control ranges). A reference solved with
    ``actuators`` is trained and checked with ``--mount-reach actuators`` (the environment refuses it
    otherwise)."""

    @property
    def grasp_start_combinations(self) -> list[tuple[float, float, float]]:
        """Every (flexion share, mount lift, reach share) the grasp posture is solved from, in the order tried: the
        product of :data:`GRASP_START_FIELDS`."""
        return list(itertools.product(self.grasp_starts, self.grasp_start_lifts_m, self.grasp_start_reach))

    def check(self) -> None:
        """Refuse settings the stage cannot meet, one line naming the field (run when a grasp is built,
        not when a command line is parsed)."""
        clearance = self.approach_lift_clearance_m
        if clearance is not None and not APPROACH_LIFT_STEP_M < clearance < TABLE_DISTANCE_RANGE_M:
            raise UserError(f"--approach-lift-clearance-m (GraspConfig.approach_lift_clearance_m) must be in ({APPROACH_LIFT_STEP_M}, {TABLE_DISTANCE_RANGE_M}) m, "
                            f"got {clearance}")
        if self.pregrasp_blend_frames < 0:
            raise UserError(f"--pregrasp-blend-frames (GraspConfig.pregrasp_blend_frames) must be >= 0, got {self.pregrasp_blend_frames}")
        for name, values in (("grasp-starts", self.grasp_starts), ("grasp-start-lifts-m", self.grasp_start_lifts_m),
                             ("grasp-start-reach", self.grasp_start_reach)):
            if not values or not all(math.isfinite(v) for v in values):
                raise UserError(f"--{name} (GraspConfig.{name.replace('-', '_')}) needs at least one finite value, got {list(values)}")
        if not (0 <= self.reach_distance_m < TABLE_DISTANCE_RANGE_M and 0 <= self.reach_aperture_rad <= 1.0
                and self.reach_closing_frames >= 1):
            raise UserError("--reach-distance-m, --reach-aperture-rad, --reach-closing-frames (GraspConfig.reach_*) must be "
                            f"in [0, {TABLE_DISTANCE_RANGE_M}) m, [0, 1] rad and >= 1 frame, got {self.reach_distance_m}, "
                            f"{self.reach_aperture_rad}, {self.reach_closing_frames}")
        if not self.continuity_weight > 0:
            raise UserError(f"--continuity-weight (GraspConfig.continuity_weight) must be > 0, got {self.continuity_weight}")
        if not self.approach_lift_smoothing_frames > 0:
            raise UserError(f"--approach-lift-smoothing-frames (GraspConfig.approach_lift_smoothing_frames) must be > 0, got {self.approach_lift_smoothing_frames}")


#: The settings every candidate starts from: the arm mount's actuator reach (the references lift the object
#: 18–27 cm, beyond myodm's ±0.1 m), the approach lifted 2 cm clear of the table, the closing blended from a
#: pre-grasp posture (what made all six subject-01 paper-object sequences executable on the developers' machine),
#: the carried object where the hand can take it, and the synthesised reach (session 19: computed muscle control
#: alone lifts ≥ 50% of the lift phase from the first frame on 3 of the 22 development sequences with it, 0 with the
#: recorded approach; replay and torque PD unchanged or better; BENCHMARKS.md).
METHOD_GRASP = GraspConfig(mount_reach="actuators", approach_lift_clearance_m=0.02, pregrasp_blend_frames=12,
                           carry_object_follows_hand=True, reach="synthesized")


#: The fields whose product is the grasp solve's starts (:attr:`GraspConfig.grasp_start_combinations`).
GRASP_START_FIELDS = ("grasp_starts", "grasp_start_lifts_m", "grasp_start_reach")


def pinned_start(combination: tuple[float, float, float]) -> dict:
    """The :data:`GRASP_START_FIELDS` settings that leave ``combination`` the only start."""
    return {name: [value] for name, value in zip(GRASP_START_FIELDS, combination)}


#: Bump when what a searched grasp is changes (candidates, oracles, the solve): cached results and stage keys hold it.
GRASP_SEARCH_VERSION = 7


@dataclasses.dataclass(frozen=True)
class GraspSearchConfig:
    """Settings of the automatic grasp search (:mod:`exoglove.envs.grasp_search`)."""

    max_penetration_m: float = MAX_PENETRATION_M
    """Deepest hand–object penetration an accepted grasp may have, in every build."""
    min_replay_lift: float = 0.9
    """Kinematic replay's lift-phase success an accepted grasp reaches under every perturbation."""
    min_torque_pd_lift: float = 0.8
    """Torque-PD oracle's lift-phase success an accepted grasp reaches under every perturbation."""
    keypoint_jitter_m: float = 1e-5
    """Standard deviation of the jitter on keypoints (m) and IK postures (rad, m) for the re-solves."""
    jitter_replicas: int = 2
    """Re-solves from jittered inputs per passing candidate."""
    mass_change: float = 0.2
    """Relative change of the object's mass (both signs) it is replayed with."""
    friction_change: float = 0.2
    """Relative change of every contact's friction (both signs) it is replayed with."""
    max_checked: int = 3
    """Candidates that pass nominally re-checked under the perturbations at a time, the largest nominal margin
    first; the next ones only if none of them holds (an easy recording passes with ten candidates)."""
    thumb_torque_weights: tuple[float, ...] = (0.3, 1.0)
    """Each is tried as :attr:`GraspConfig.thumb_torque_weight` over the chosen candidate's settings, and kept where it
    is accepted with a larger score (the muscle-level oracle: a thumb the muscles hold); empty: not tried."""
    pin_grasp_starts: bool = True
    """Where no candidate is accepted: each one that passed nominally but not every perturbation, and tried several grasp
    starts, is built again from the one start its nominal solve's grasp came from and checked again. A re-solve from
    jittered inputs can end in another start's minimum — one of lower cost and a worse grasp (sugar 20200903_104228:
    start (0.7, 0, 1) stalls nominally at cost 0.087 and reaches 0.015 when jittered, a grasp that replays 0%; the
    nominal's start (0, 0, 1), cost 0.037 every time, replays 100%)."""
    workers: int = 2
    """Processes building and scoring candidates at once (1: in this process)."""
    cache: Path | None = None
    """Folder for cached candidate results (None: ``$XDG_CACHE_HOME/exoglove/grasp-search``)."""

    def check(self) -> None:
        """Refuse settings the search cannot use, one line naming the flag."""
        for name, value, low in (("workers", self.workers, 1), ("max-checked", self.max_checked, 1),
                                 ("jitter-replicas", self.jitter_replicas, 0)):
            if value < low:
                raise UserError(f"--{name} must be >= {low}, got {value}")
        if not all(math.isfinite(w) and w >= 0 for w in self.thumb_torque_weights):
            raise UserError(f"--thumb-torque-weights must be finite and >= 0, got {list(self.thumb_torque_weights)}")
        for name in ("mass_change", "friction_change"):
            if not 0 <= getattr(self, name) < 1:
                raise UserError(f"--{name.replace('_', '-')} must be in [0, 1), got {getattr(self, name)}")


#: ``--grasp-settings`` value naming the packaged table :data:`CHECKED_GRASPS_FILE`.
CHECKED = "checked"
#: The packaged per-sequence settings whose references pass ``exoglove reference check`` (in ``exoglove.data``).
CHECKED_GRASPS_FILE = "checked-grasps.json"


@dataclasses.dataclass(frozen=True)
class GraspSettings:
    """Executable-grasp settings per reference: :attr:`common` :class:`GraspConfig` fields laid over a
    base configuration for every reference, then the reference's own entry in :attr:`sequences`."""

    common: dict
    """Fields for every reference."""
    sequences: dict[str, dict]
    """Fields per reference name (``<object>-<sequence>``, e.g. ``004_sugar_box-20200709_142553``)."""
    source: str = ""
    """Where the settings were read from (for messages)."""

    def config(self, name: str, base: GraspConfig = GraspConfig()) -> GraspConfig:
        """The settings of reference ``name``: ``base``, then :attr:`common`, then its own entry."""
        where = f"sequences.{name}"
        common = from_dict(GraspConfig, self.common, "common", base=base, source=self.source)
        return from_dict(GraspConfig, self.sequences.get(name, {}), where, base=common, source=self.source)

    def configs(self) -> Iterator[tuple[str, GraspConfig]]:
        """Every configuration the table can give, each with its key path in the file: ``common`` (a
        reference without an entry), then ``sequences.<name>`` for each entry."""
        for name in ["", *self.sequences]:
            yield ("common" if not name else f"sequences.{name}"), self.config(name)


def load_grasp_settings(source: str) -> GraspSettings:
    """Read ``source`` (a JSON file of ``{"common": {...}, "sequences": {name: {...}}}``, or
    :data:`CHECKED` for the packaged table); every entry is checked here, before anything is imported."""
    if source == CHECKED:
        text, label = resources.files("exoglove.data").joinpath(CHECKED_GRASPS_FILE).read_text(), CHECKED_GRASPS_FILE
    elif Path(source).is_file():
        label = source
        try:
            text = Path(source).read_text()
        except (OSError, UnicodeDecodeError) as error:
            raise UserError(f"{label}: cannot be read ({error})") from None
    else:
        raise UserError(f"--grasp-settings: {source!r} is neither {CHECKED!r} nor a JSON file")
    try:
        values = json.loads(text)
    except json.JSONDecodeError as error:
        raise UserError(f"{label}: not JSON ({error})") from None
    if not isinstance(values, dict) or not isinstance(values.get("common", {}), dict) \
            or not isinstance(values.get("sequences", {}), dict):
        raise UserError(f"{label}: expected an object with 'common' (an object of GraspConfig fields) and "
                        f"'sequences' (reference name -> object of GraspConfig fields)")
    unknown = sorted(set(values) - {"description", "common", "sequences"})
    if unknown:
        raise UserError(f"{label}: {unknown[0]}: unknown key; valid keys: description, common, sequences")
    settings = GraspSettings(values.get("common", {}), values.get("sequences", {}), label)
    for name in settings.sequences:
        if name.split("-")[0] not in catalogue():
            raise UserError(f"{label}: sequences.{name}: not a reference name (<object>-<sequence>, object one of "
                            f"{', '.join(catalogue())})")
    where = "common"
    try:
        for where, config in settings.configs():
            config.check()
    except ConfigError:
        raise
    except UserError as error:
        raise UserError(f"{label}: {where}: {error}") from None
    return settings
