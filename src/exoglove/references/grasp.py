"""Executable grasps: turn a retargeted reference into one a simulated hand can carry the object along.

Keypoint IK alone gives a straight hand whose fingers pass through the object (the MyoHand's palm is
longer than the subject's and six points leave the finger posture open). This stage, after the IK:

1. **Grasp frame** ``g``: :attr:`GraspConfig.lead_frames` frames before the reference object first
   moves more than :attr:`GraspConfig.motion_onset_m`.
2. **Grasp posture** at ``g``: least squares (scipy) over the 29 arm-mount and hand joints, within
   their ranges, with signed-distance residuals from ``mujoco.mj_geomDistance``: the phalanges of the
   thumb and the four fingers the human used (those the keypoint-IK hand has on or in the object)
   onto the object surface at a squeeze depth (:attr:`GraspConfig.squeeze_m`), every other hand part no deeper
   than :attr:`GraspConfig.max_other_depth_m`, the hand off the table, the wrist and fingertips near the human
   keypoints, a weak pull toward the IK posture, optionally the thumb's holding torque within what its muscles make;
   from several starts (:attr:`GraspConfig.grasp_starts` …; the best one's kept in the provenance, ``grasp_start``).
   A touch posture (contacts :attr:`GraspConfig.touch_m` outside the surface) is solved the same way.
3. **Approach** (frames before the closing): the IK frames, corrected where a hand part comes closer to the object
   than :attr:`GraspConfig.approach_clearance_m` or to the table than :attr:`GraspConfig.table_clearance_m`;
   optionally lifted by the arm mount clear of the table (:attr:`GraspConfig.approach_lift_clearance_m`).
4. **Closing**: postures solved like the grasp with the contact target on a cosine ramp from the approach
   clearance to the touch posture's, then linearly to the grasp's squeeze at ``g``. With
   :attr:`GraspConfig.pregrasp_blend_frames`, the approach's last frames are blended onto the pre-grasp posture
   (the clear posture nearest the touch posture) and each closing posture is pulled toward its start instead of
   the human keypoints; with :attr:`GraspConfig.reach` ``synthesized`` the approach is then replaced by a reach to
   its last posture (:mod:`exoglove.references.reach`).
5. **Carry** (after ``g``): the hand moves rigidly with the object, i.e. the wrist (``lunate``) pose
   is ``T_obj(t) · T_obj(g)⁻¹ · T_wrist(g)``, solved for the 6 arm-mount joints with the hand joints
   frozen in the grasp posture.

Where executability and keypoint accuracy conflict, executability wins; the new keypoint error is
recorded per frame and keypoint (``retarget_error_m``).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from exoglove.errors import UserError
from exoglove.references.align import motion_onset_frame
from exoglove.references.grasp_config import APPROACH_LIFT_STEP_M, TABLE_DISTANCE_RANGE_M, GraspConfig, pinned_start
from exoglove.references.motion import ReferenceMotion
from exoglove.references.reach import reach_direction, synthesized_reach
from exoglove.references.retarget import forward_keypoints_m, tracked_points_m
from exoglove.references.thumb_torque import ThumbTorque
from exoglove.sim.objects import OBJECT_JOINTS, object_collision_geoms, object_qpos
from exoglove.sim.scene import (ARM_JOINTS, DIGIT_BODIES, FINGER_FLEXION_JOINTS, HAND_QPOS_DIM, WRIST_BODY, MountReach,
                                 hand_geoms, shared_scene, squeeze_offsets)
from exoglove.sim.table import settled_pose, table_top_geom

#: The arm-mount joint that moves the hand vertically (a slide along the world's z axis, metres), and
#: its index in ``hand_qpos``.
MOUNT_HEIGHT_JOINT = "ARTz"
MOUNT_HEIGHT = ARM_JOINTS.index(MOUNT_HEIGHT_JOINT)
#: How far below the top of its range the mount's height stays when the approach is lifted (metres).
MOUNT_RANGE_MARGIN_M = 0.001
#: Most lifts tried per approach frame by :meth:`ExecutableGrasp.clearing_lift_m`.
APPROACH_LIFT_ITERATIONS = 20
#: A finger farther than this (metres) from the object at the grasp frame: the recording has no contact to build on.
NO_CONTACT_M = 0.1
#: A phalanx of the keypoint-IK hand this close to the object (metres) is on it (:meth:`ExecutableGrasp.hand_arrival_frame`).
ARRIVED_M = 0.01
#: Bodies whose surfaces make a grasp's contacts (every digit's, :data:`exoglove.sim.scene.DIGIT_BODIES`).
CONTACT_BODIES = tuple(body for bodies in DIGIT_BODIES.values() for body in bodies)


class GraspRefused(UserError):
    """A recording whose grasp cannot be built, with the reason (no contact, object never moved, too few frames)."""


def grasp_frame(reference: ReferenceMotion, config: GraspConfig = GraspConfig()) -> int:
    """The frame the hand holds the object in its grasp posture (see the module docstring); a recording
    whose object never moves, or moves before the approach and closing have frames, is refused."""
    onset = motion_onset_frame(reference.object_pos_m, config.motion_onset_m)
    if onset is None:
        raise GraspRefused(f"{reference.name}: object never lifted: it moves less than {config.motion_onset_m * 1000:.0f} mm "
                           f"in {reference.frames} frames")
    first_possible = config.closing_frames + config.touch_frames
    if onset - config.lead_frames < first_possible:
        raise GraspRefused(f"{reference.name}: frames out of range: the object moves at frame {onset}, before the "
                           f"{first_possible + config.lead_frames} frames the closing and grasp need")
    return onset - config.lead_frames


class _Scene:
    """Hand, object and table of one reference, with the geom groups the residuals measure."""

    def __init__(self, reference: ReferenceMotion, mount_reach: MountReach = "model"):
        self.model = shared_scene(reference.object_name, mount_reach=mount_reach)
        self.data = mujoco.MjData(self.model)
        self.object_geoms = object_collision_geoms(self.model, reference.object_name)
        self.table = table_top_geom(self.model)
        self.hand = hand_geoms(self.model)
        bodies = {self.model.body(name).id for name in CONTACT_BODIES}
        self.contact_groups = [[g for g in self.hand if self.model.geom_bodyid[g] == b] for b in sorted(bodies)]
        contact = {g for group in self.contact_groups for g in group}
        self.other = [g for g in self.hand if g not in contact]
        self.object_adr = int(self.model.jnt_qposadr[self.model.joint(OBJECT_JOINTS[0]).id])
        self.wrist = self.model.body(WRIST_BODY).id
        self.object_body = self.model.body(reference.object_name).id
        self.low, self.high = self._ranges()
        self.thumb = {self.model.body(name).id for name in DIGIT_BODIES["thumb"]}
        self.flexion = np.array([self.model.jnt_qposadr[self.model.joint(j).id] for j in FINGER_FLEXION_JOINTS])

    def _ranges(self) -> tuple[np.ndarray, np.ndarray]:
        low, high = np.full(HAND_QPOS_DIM, -np.inf), np.full(HAND_QPOS_DIM, np.inf)
        for joint in range(self.model.njnt):
            adr = self.model.jnt_qposadr[joint]
            if adr < HAND_QPOS_DIM and self.model.jnt_limited[joint]:
                low[adr], high[adr] = self.model.jnt_range[joint]
        return low, high

    def place(self, hand_qpos: np.ndarray, object_pose: np.ndarray) -> None:
        self.data.qpos[:HAND_QPOS_DIM] = hand_qpos
        self.data.qpos[self.object_adr:self.object_adr + 6] = object_pose
        mujoco.mj_kinematics(self.model, self.data)

    def distance(self, geom: int, others: np.ndarray | list[int], distmax: float = 0.05) -> float:
        return min(mujoco.mj_geomDistance(self.model, self.data, int(geom), int(o), distmax, None) for o in others)

    def nearest(self, geoms: list[int], others: np.ndarray) -> tuple[float, np.ndarray]:
        """The smallest signed distance between ``geoms`` and ``others`` and the point of ``others`` it is at."""
        best, point, fromto = np.inf, np.zeros(3), np.zeros(6)
        for geom in geoms:
            for other in others:
                distance = mujoco.mj_geomDistance(self.model, self.data, int(geom), int(other), 0.05, fromto)
                if distance < best:
                    best, point = distance, fromto[3:].copy()
        return best, point


def _cosine_ramp(steps, total: int):
    """0 → 1 as ``steps`` goes 0 → ``total``, with zero slope at both ends."""
    return 0.5 - 0.5 * np.cos(np.pi * steps / total)


def _solve(residuals, start: np.ndarray, low: np.ndarray, high: np.ndarray, evaluations: int):
    start = np.clip(start, low + 1e-9, high - 1e-9)
    from scipy.optimize import least_squares  # deferred: only the solve needs it

    return least_squares(residuals, start, bounds=(low, high), max_nfev=evaluations, x_scale=1.0, diff_step=1e-4)


class ExecutableGrasp:
    """Builds the executable version of one retargeted reference (see the module docstring)."""

    def __init__(self, reference: ReferenceMotion, config: GraspConfig = GraspConfig()):
        config.check()
        self.reference, self.config = reference, config
        self.scene = _Scene(reference, config.mount_reach)
        self.poses = object_qpos(reference.object_pos_m, reference.object_quat_wxyz)
        self.targets = reference.tracked_keypoints_m()
        self.weights = np.array([config.wrist_weight, config.thumb_weight, *[config.fingertip_weight] * 4])[:, None]
        self.contact_groups, self.other_geoms = self.scene.contact_groups, self.scene.other

    def hand_arrival_frame(self, earliest: int) -> int:
        """The grasp frame that waits for the recorded hand (:attr:`GraspConfig.grasp_waits_for_hand`): the first
        frame from ``earliest`` on at which the keypoint-IK hand has its thumb and
        :attr:`GraspConfig.arrival_share` of the most phalanges it has on the object before the lift (within
        :data:`ARRIVED_M`) on it, at the latest :attr:`GraspConfig.lead_frames` before the object is lifted."""
        config, scene, reference = self.config, self.scene, self.reference
        rise = reference.object_pos_m[:, 2] - reference.object_pos_m[0, 2]
        lifted = np.flatnonzero(rise > config.lift_onset_m)
        latest = max(earliest, (int(lifted[0]) if lifted.size else reference.frames - 1) - config.lead_frames)
        thumb = np.array([self._body(group) in scene.thumb for group in scene.contact_groups])
        on = []
        for frame in range(earliest, latest + 1):
            scene.place(reference.hand_qpos[frame], self.poses[frame])
            on.append([min(scene.distance(g, scene.object_geoms) for g in group) <= ARRIVED_M for group in scene.contact_groups])
        on = np.array(on)
        count = on.sum(axis=1)
        arrived = np.flatnonzero((count >= config.arrival_share * count.max()) & on[:, thumb].any(axis=1) & (count > 0))
        return earliest + int(arrived[0]) if arrived.size else latest

    def rested(self, g: int) -> ReferenceMotion:
        """The reference with its object at rest where the simulator holds it until the grasp frame ``g`` (the
        recorded first pose settled on the table: :func:`~exoglove.sim.table.settled_pose`) and, after it, the
        recorded motion since ``g`` started from there (:attr:`GraspConfig.object_rests_until_grasp`); the stage's
        later solves use it."""
        reference = self.reference
        rest_pos, rest_quat = settled_pose(self.scene.model, reference.object_name, reference.object_pos_m[0],
                                           reference.object_quat_wxyz[0])
        rest = Rotation.from_quat(rest_quat[[1, 2, 3, 0]])
        rotation = Rotation.from_quat(reference.object_quat_wxyz[:, [1, 2, 3, 0]])
        since = rotation * rotation[g].inv()
        position = reference.object_pos_m + (rest_pos - reference.object_pos_m[g])
        xyzw = (since * rest).as_quat()
        position[:g + 1], xyzw[:g + 1] = rest_pos, rest.as_quat()
        quaternion = xyzw[:, [3, 0, 1, 2]] * np.where(xyzw[:, 3:] >= 0, 1.0, -1.0)
        self.reference = dataclasses.replace(reference, object_pos_m=position, object_quat_wxyz=quaternion)
        self.poses = object_qpos(position, quaternion)
        return self.reference

    def choose_contacts(self, frame: int) -> None:
        """Contact targets for the phalanges the human used at ``frame`` (see :attr:`GraspConfig.human_contact_m`);
        every other hand part only keeps clear of the object."""
        scene = self.scene
        scene.place(self.reference.hand_qpos[frame], self.poses[frame])
        distances = [min(scene.distance(g, scene.object_geoms, distmax=NO_CONTACT_M) for g in group)
                     for group in scene.contact_groups]
        nearest = min(distances)
        if nearest > NO_CONTACT_M - 1e-9:
            raise GraspRefused(f"{self.reference.name}: no contact with the object: at the grasp frame {frame} no "
                               f"finger of the retargeted hand is within {NO_CONTACT_M * 100:.0f} cm of it")
        # The phalanges the human used; where the recorded hand stops short of the object (keypoints a few
        # centimetres off), those as close as the nearest one plus the same margin.
        reach = max(self.config.human_contact_m, nearest + self.config.human_contact_m)
        used = [distance <= reach for distance in distances]
        self.contact_groups = [group for group, use in zip(scene.contact_groups, used) if use]
        thumb = [group for group in self.contact_groups if self._body(group) in scene.thumb]
        self.thumb_torque = ThumbTorque(scene.model, scene.data, thumb, scene.object_geoms)
        self.other_geoms = scene.other + [g for group, use in zip(scene.contact_groups, used) if not use for g in group]

    def _body(self, group: list[int]) -> int:
        return int(self.scene.model.geom_bodyid[group[0]])

    def _keypoint_residuals(self, frame: int) -> np.ndarray:
        points = tracked_points_m(self.scene.model, self.scene.data)
        return (self.weights * (points - self.targets[frame])).ravel()

    def _enclosure(self, points: list[np.ndarray]) -> np.ndarray:
        config, centre = self.config, self.scene.data.xipos[self.scene.object_body]
        if config.enclosure == "centroid":
            return config.enclosure_weight * (np.mean(points, axis=0) - centre)
        outward = [(p - centre) / max(np.linalg.norm(p - centre), 1e-9) for p in points]
        return config.enclosure_weight * np.mean(outward, axis=0)

    def _clearance(self, geoms, others, clearance: float) -> list[float]:
        weight = self.config.clearance_weight
        return [weight * max(0.0, clearance - self.scene.distance(g, others)) for g in geoms]

    def posture(self, frame: int, start: np.ndarray, contact_m: float | None, anchored: bool = False):
        """Hand qpos at ``frame``: with ``contact_m``, the phalanges at that signed distance from the
        object (a grasp); without, every part at the approach clearance (an approach). The posture is
        pulled toward the human keypoints and the IK posture, or, ``anchored``, toward ``start`` alone
        (:attr:`GraspConfig.continuity_weight`: a local correction of an interpolated posture). Returns
        scipy's least-squares result (``x``: the posture, ``cost``: its residual)."""
        scene, config, ik = self.scene, self.config, self.reference.hand_qpos[frame]
        anchor = np.clip(start, scene.low, scene.high)

        def pull(x):
            if anchored:
                return [config.continuity_weight * (x - anchor)]
            return [self._keypoint_residuals(frame), config.posture_weight * (x - ik)[len(ARM_JOINTS):]]

        def residuals(x):
            scene.place(x, self.poses[frame])
            parts = pull(x)
            if contact_m is None:
                parts.append(self._clearance(scene.hand, scene.object_geoms, config.approach_clearance_m))
            else:
                nearest = [scene.nearest(group, scene.object_geoms) for group in self.contact_groups]
                parts.append([config.contact_weight * (distance - contact_m) for distance, _ in nearest])
                parts.append(self._enclosure([point for _, point in nearest]))
                parts.append(self._clearance(self.other_geoms, scene.object_geoms, -config.max_other_depth_m))
                if config.thumb_torque_weight > 0:
                    parts.append([config.thumb_torque_weight * self.thumb_torque.unmet_share()])
            parts.append(self._clearance(scene.hand, [scene.table], config.table_clearance_m))
            return np.concatenate([np.ravel(p) for p in parts])

        return _solve(residuals, start, scene.low, scene.high, config.max_evaluations)

    def flexed(self, hand_qpos: np.ndarray, share: float) -> np.ndarray:
        """``hand_qpos`` with the finger flexion joints ``share`` of the way to their closing limit."""
        out = hand_qpos.copy()
        out[self.scene.flexion] += share * (self.scene.high[self.scene.flexion] - out[self.scene.flexion])
        return out

    def grasp(self, frame: int, start: np.ndarray, contact_m: float) -> np.ndarray:
        """The best grasp posture from :attr:`GraspConfig.grasp_starts` × :attr:`GraspConfig.grasp_start_lifts_m` ×
        :attr:`GraspConfig.grasp_start_reach`; the start it came from is kept (:attr:`grasp_start`, those fields)."""
        starts = self.config.grasp_start_combinations
        fits = [self.posture(frame, self.reached(self.raised(self.flexed(start, share), lift), frame, reach), contact_m)
                for share, lift, reach in starts]
        best = int(np.argmin([fit.cost for fit in fits]))
        self.grasp_start = pinned_start(starts[best])
        return fits[best].x

    def reached(self, hand_qpos: np.ndarray, frame: int, share: float) -> np.ndarray:
        """``hand_qpos`` with the arm mount moved ``share`` of the way that puts the fingertips' centroid on
        the object's centre of mass at ``frame`` (:attr:`GraspConfig.grasp_start_reach`; the mount's first three
        joints slide along the world axes)."""
        if share == 0.0:
            return hand_qpos
        self.scene.place(hand_qpos, self.poses[frame])
        tips = tracked_points_m(self.scene.model, self.scene.data)[1:].mean(axis=0)
        out = hand_qpos.copy()
        out[:3] += share * (self.scene.data.xipos[self.scene.object_body] - tips)
        return out

    @staticmethod
    def raised(hand_qpos: np.ndarray, lift_m: float) -> np.ndarray:
        """``hand_qpos`` with the arm mount ``lift_m`` higher."""
        out = hand_qpos.copy()
        out[MOUNT_HEIGHT] += lift_m
        return out

    def _approach_is_clear(self, frame: int, hand_qpos: np.ndarray) -> bool:
        scene = self.scene
        scene.place(hand_qpos, self.poses[frame])
        return all(scene.distance(g, scene.object_geoms) >= self.config.approach_clearance_m and
                   scene.distance(g, [scene.table]) >= self.config.table_clearance_m for g in scene.hand)

    def approach(self, last_frame: int) -> np.ndarray:
        """Hand qpos of frames 0..``last_frame``: the IK frames, corrected where they come too close."""
        out = self.reference.hand_qpos[:last_frame + 1].copy()
        previous = out[0]
        for frame in range(last_frame + 1):
            if not self._approach_is_clear(frame, out[frame]):
                out[frame] = self.posture(frame, 0.5 * (previous + out[frame]), contact_m=None).x
            previous = out[frame]
        if self.config.approach_lift_clearance_m is not None:
            out[:, MOUNT_HEIGHT] += self.approach_lift_m(out)
            start = self.first_clear_frame(out)
            if start is not None:
                out[:start] = out[start]
        return out

    def pregrasp(self, frame: int, touch: np.ndarray) -> np.ndarray:
        """The posture nearest ``touch`` (the touch posture) that keeps the approach clearance from the
        object and the table clearance."""
        return self.posture(frame, touch, contact_m=None, anchored=True).x

    def onto_pregrasp(self, approach: np.ndarray, touch: np.ndarray) -> np.ndarray:
        """``approach`` with its last :attr:`GraspConfig.pregrasp_blend_frames` frames blended (cosine ramp) onto
        the pre-grasp posture of ``touch``; a blended frame that comes too close to the object or the table
        is corrected locally (anchored to the blend)."""
        last = len(approach) - 1
        frames = min(self.config.pregrasp_blend_frames, last)
        offset = self.pregrasp(last, touch) - approach[-1]
        out = approach.copy()
        for i, frame in enumerate(range(last - frames + 1, last + 1)):
            out[frame] += _cosine_ramp(i + 1, frames) * offset
            if frame < last and not self._approach_is_clear(frame, out[frame]):
                out[frame] = self.posture(frame, out[frame], contact_m=None, anchored=True).x
        return out

    def reach(self, approach: np.ndarray) -> np.ndarray:
        """The synthesised reach to ``approach``'s last posture (:mod:`exoglove.references.reach`); a frame that
        comes too close to the object or the table is corrected locally (anchored to the reach)."""
        config, last = self.config, len(approach) - 1
        wrist, _ = self._wrist_pose(approach[-1], last)
        away = reach_direction(wrist, self.reference.object_pos_m[last])
        opening = -squeeze_offsets(self.scene.model, config.reach_aperture_rad)
        out = synthesized_reach(approach[-1], len(approach), away, opening, config.reach_distance_m,
                                config.reach_closing_frames)
        for frame in range(last):
            if not self._approach_is_clear(frame, out[frame]):
                out[frame] = self.posture(frame, out[frame], contact_m=None, anchored=True).x
        return out

    def first_clear_frame(self, approach: np.ndarray) -> int | None:
        """The first approach frame that keeps :attr:`GraspConfig.approach_lift_clearance_m` from the table,
        itself and halfway to the next (``None`` if none does): a recorded hand that starts beside the
        table's edge, below its top, where the mount cannot lift it, waits there instead."""
        for frame in range(len(approach) - 1):
            if self._table_shortfall_m(frame, approach[frame], approach[frame + 1]) <= APPROACH_LIFT_STEP_M:
                return frame
        return None

    def table_distance_m(self, frame: int, hand_qpos: np.ndarray) -> float:
        """The hand's nearest distance to the table top (metres, within the search range) posed at ``hand_qpos`` with
        the object at its pose of ``frame``."""
        scene = self.scene
        scene.place(hand_qpos, self.poses[frame])
        return min(scene.distance(g, [scene.table], distmax=TABLE_DISTANCE_RANGE_M) for g in scene.hand)

    def clearing_lift_m(self, frame: int, hand_qpos: np.ndarray, next_qpos: np.ndarray) -> float:
        """The smallest vertical lift (metres, to a millimetre) that puts the hand at ``frame`` and halfway to
        ``next_qpos`` the clearance away from the table. Iterated: beside the table's edge a lift does not
        add clearance until the hand is above the top (each step adds the shortfall, so a hand just short
        of the clearance beside the edge climbs by millimetres and may stop below the top after
        :data:`APPROACH_LIFT_ITERATIONS`; :meth:`first_clear_frame` then holds the approach before it)."""
        lift = 0.0
        for _ in range(APPROACH_LIFT_ITERATIONS):
            short = self._table_shortfall_m(frame, hand_qpos, next_qpos, lift)
            if short <= APPROACH_LIFT_STEP_M:
                break
            lift += short
        return lift

    def _table_shortfall_m(self, frame: int, hand_qpos: np.ndarray, next_qpos: np.ndarray, lift_m: float = 0.0) -> float:
        """How much closer than the approach-lift clearance the hand comes to the table at ``frame`` and
        halfway to ``next_qpos``, both raised by ``lift_m``."""
        raised = hand_qpos.copy(), 0.5 * (hand_qpos + next_qpos)
        for posture in raised:
            posture[MOUNT_HEIGHT] += lift_m
        return self.config.approach_lift_clearance_m - min(self.table_distance_m(frame, posture) for posture in raised)

    def approach_lift_m(self, approach: np.ndarray) -> np.ndarray:
        """Per approach frame, how far the arm mount lifts the hand so that it keeps
        :attr:`GraspConfig.approach_lift_clearance_m` from the table (see there); 0 at the last frame."""
        from scipy.ndimage import gaussian_filter1d, maximum_filter1d  # deferred, as least_squares

        config, last = self.config, len(approach) - 1
        need = np.array([self.clearing_lift_m(frame, approach[frame], approach[min(frame + 1, last)])
                         for frame in range(last + 1)])
        sigma = config.approach_lift_smoothing_frames
        window = 2 * int(np.ceil(2 * sigma)) + 1
        lift = np.maximum(gaussian_filter1d(maximum_filter1d(need, window, mode="nearest"), sigma, mode="nearest"), need)
        taper = np.clip((last - np.arange(last + 1)) / max(2 * sigma, 1.0), 0.0, 1.0)
        headroom = np.maximum(self.scene.high[MOUNT_HEIGHT] - MOUNT_RANGE_MARGIN_M - approach[:, MOUNT_HEIGHT], 0.0)
        return np.minimum(lift * taper, headroom)

    def _wrist_pose(self, hand_qpos: np.ndarray, frame: int) -> tuple[np.ndarray, Rotation]:
        self.scene.place(hand_qpos, self.poses[frame])
        data = self.scene.data
        return data.xpos[self.scene.wrist].copy(), Rotation.from_matrix(data.xmat[self.scene.wrist].reshape(3, 3))

    def carry(self, grasp: np.ndarray, g: int) -> np.ndarray:
        """Hand qpos of frames g+1..end: the grasp carried rigidly with the reference object (see
        :meth:`carried_object` for the object's pose in the hand the mount reaches)."""
        reference, scene, arm = self.reference, self.scene, len(ARM_JOINTS)
        wrist_g, wrist_rotation_g = self._wrist_pose(grasp, g)
        object_rotation = Rotation.from_quat(reference.object_quat_wxyz[:, [1, 2, 3, 0]])
        relative = object_rotation[g].inv()
        out, current = [], grasp.copy()
        for frame in range(g + 1, reference.frames):
            change = object_rotation[frame] * relative
            target_position = reference.object_pos_m[frame] + change.apply(wrist_g - reference.object_pos_m[g])
            target_rotation = change * wrist_rotation_g

            def residuals(mount, frame=frame, target_position=target_position, target_rotation=target_rotation):
                position, rotation = self._wrist_pose(np.concatenate([mount, grasp[arm:]]), frame)
                turn = (target_rotation * rotation.inv()).as_rotvec() * self.config.carry_rotation_scale_m
                return np.concatenate([position - target_position, turn])

            mount = _solve(residuals, current[:arm], scene.low[:arm], scene.high[:arm], self.config.max_evaluations).x
            current = np.concatenate([mount, grasp[arm:]])
            out.append(current)
        return np.array(out).reshape(-1, HAND_QPOS_DIM)

    def carried_object(self, hand_qpos: np.ndarray, g: int) -> tuple[np.ndarray, np.ndarray]:
        """(T, 3) positions and (T, 4) wxyz orientations of the object held in the grasp of frame ``g`` by the
        hand at ``hand_qpos`` (T, 29) from ``g`` on: the grasp's wrist-to-object transform applied to each
        frame's wrist pose (see :attr:`GraspConfig.carry_object_follows_hand`)."""
        reference = self.reference
        wrist_g, wrist_rotation_g = self._wrist_pose(hand_qpos[0], g)
        object_rotation_g = Rotation.from_quat(reference.object_quat_wxyz[g, [1, 2, 3, 0]])
        offset = wrist_rotation_g.inv().apply(reference.object_pos_m[g] - wrist_g)
        relative = wrist_rotation_g.inv() * object_rotation_g
        positions, quaternions = [], []
        for i, qpos in enumerate(hand_qpos):
            wrist, rotation = self._wrist_pose(qpos, g + i)
            positions.append(wrist + rotation.apply(offset))
            xyzw = (rotation * relative).as_quat()
            quaternions.append(xyzw[[3, 0, 1, 2]] * (1 if xyzw[3] >= 0 else -1))
        return np.array(positions), np.array(quaternions)

    def build(self) -> ReferenceMotion:
        """The executable reference: approach, closing, grasp at ``g``, carry."""
        config, reference = self.config, self.reference
        g = grasp_frame(reference, config)
        if config.grasp_waits_for_hand:
            g = self.hand_arrival_frame(g)
        rest_record = {}
        if config.object_rests_until_grasp:
            recorded = reference.object_pos_m[g]
            reference = self.rested(g)
            rest_record = {"object_rest_shift_m": float(np.linalg.norm(reference.object_pos_m[g] - recorded))}
        touch_at, approach_end = g - config.touch_frames, g - config.touch_frames - config.closing_frames
        approach = self.approach(approach_end)
        self.choose_contacts(g)
        grasp = self.grasp(g, approach[-1], contact_m=-config.squeeze_m)
        touch = self.posture(touch_at, grasp, contact_m=config.touch_m).x
        anchored = config.pregrasp_blend_frames > 0
        if config.reach == "synthesized":  # the reach replaces every approach frame but the pre-grasp posture
            if anchored:
                approach[-1] = self.pregrasp(len(approach) - 1, touch)
            approach = self.reach(approach)
        elif anchored:
            approach = self.onto_pregrasp(approach, touch)
        ramp = _cosine_ramp(np.arange(1, config.closing_frames), config.closing_frames)
        closing = [self.posture(approach_end + 1 + i, approach[-1] + s * (touch - approach[-1]),
                                config.approach_clearance_m + s * (config.touch_m - config.approach_clearance_m), anchored).x
                   for i, s in enumerate(ramp)] + [touch]
        shares = np.arange(1, config.touch_frames) / config.touch_frames
        squeeze = [self.posture(touch_at + 1 + i, touch + s * (grasp - touch),
                                config.touch_m + s * (-config.squeeze_m - config.touch_m), anchored).x
                   for i, s in enumerate(shares)] + [grasp]
        hand_qpos = np.concatenate([approach, closing, squeeze, self.carry(grasp, g)])
        error = np.linalg.norm(forward_keypoints_m(hand_qpos) - self.targets, axis=2)
        bodies = [self.scene.model.body(self._body(group)).name for group in self.contact_groups]
        record = {**dataclasses.asdict(config), "grasp_frame": g, "contact_bodies": bodies, "grasp_start": self.grasp_start,
                  **rest_record}
        changes = {}
        if config.carry_object_follows_hand:
            position, quaternion = self.carried_object(hand_qpos[g:], g)
            shift = np.linalg.norm(position - reference.object_pos_m[g:], axis=1)
            record["carry_object_shift_m"] = {"max": float(shift.max()), "median": float(np.median(shift))}
            changes = {"object_pos_m": np.concatenate([reference.object_pos_m[:g], position]),
                       "object_quat_wxyz": np.concatenate([reference.object_quat_wxyz[:g], quaternion])}
        provenance = {**reference.provenance, "executable_grasp": record}
        return dataclasses.replace(reference, hand_qpos=hand_qpos, retarget_error_m=error, provenance=provenance, **changes)


def make_executable(reference: ReferenceMotion, config: GraspConfig = GraspConfig()) -> ReferenceMotion:
    """The executable version of ``reference`` (see the module docstring)."""
    return ExecutableGrasp(reference, config).build()
