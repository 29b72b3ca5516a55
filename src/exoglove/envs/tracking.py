"""``TrackingEnv``: the MyoHand follows a reference motion on the tabletop scene (the paper's task).

One control step is ``frame_skip`` (10) physics steps of 2 ms, as in MyoDex. The observation is the
paper's: arm-mount and hand joint positions and velocities (58), object centre of mass (3), object
orientation as the three hinge angles OBJRx/y/z (3) and object linear velocity (3), a sinusoidal encoding
of the reference step, and the reference keypoints at the current step (K×3).

Action: 45 values in [−1, 1], in the model's actuator order. The 6 arm-mount position targets are in
metres / radians as in MyoSuite, clipped to each actuator's control range (e.g. ARTx [−0.75, 0.5]);
with ``arm_action="reference_offset"`` (the default) they are offsets from the retargeted arm-mount pose
of the next reference step, so action 0 follows the recorded wrist path, and with ``"absolute"`` they
are the targets themselves, as in MyoSuite (action 0 holds the mount at its origin). The 39 muscles are
mapped to excitation by MyoSuite's sigmoid ``1 / (1 + exp(−5 (a − 0.5)))`` (a = −1 gives 5.5e-4,
a = 1 gives 0.924).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from exoglove.envs.guard import PhysicsGuard
from exoglove.envs.scene_index import SceneIndex
from exoglove.envs.synergies import blend_muscle_actions, synergy_map
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.impairment import Impairment, muscle_factors
from exoglove.sim.objects import ObjectPhysics, object_qpos
from exoglove.sim.scene import FINGERTIP_SITES, HAND_QPOS_DIM, squeeze_offsets
from exoglove.tasks import rewards
from exoglove.tasks.cmc import ComputedMuscleControl
from exoglove.tasks.config import TrackingConfig, check_mount_reach, task_rewards, task_scene
from exoglove.tasks.rewards import RewardConfig
from exoglove.tasks.score import EpisodeScore
from exoglove.tasks.schedule import (ReferenceSchedule, positional_encoding, reference_contact_steps, schedule_reference,
                                     target_coms)
from exoglove.tasks.terms import (REWARD_INFO_KEYS, Measurement, inertia_quat_wxyz, myodex_failure, out_of_time,
                                  weighted_reward_terms)


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    delta = a - b
    return math.sqrt(delta @ delta)


class TrackingEnv(gym.Env):
    """Gymnasium environment: follow one :class:`ReferenceMotion` with the MyoHand.

    ``info`` on every step holds ``success``, ``object_error_m``, ``rotation_error_rad``,
    ``accumulated_error_m``, ``pip_wrist_m`` (middle-finger PIP joint to wrist), ``mean_activation``,
    ``reward_<term>`` (each weighted term: demo, object, wrist_object, lift_bonus, termination), ``success_rate``
    (successful steps so far / the steps the episode would have had: steps lost to an early
    termination count as failures),
    ``reference_step`` and ``physics_diverged``; ``lift_phase`` (the reference object is more than the
    success threshold from its start at this step: the part of the task a policy must earn) and
    ``lift_success_rate`` (successful lift-phase steps so far / the lift-phase steps the episode would
    have had; NaN when the episode has none).

    Args:
        reference: The motion to follow.
        config: Task settings.
        model: Compiled scene; by default the shared scene of ``reference.object_name`` with
            ``config.scene.mount`` (never modified), weakened by ``impairment``.
        impairment: The muscle weakness of the scene (``model``'s, when given): what a CMC feed-forward that
            plans with the healthy muscles (``CMCConfig.strength``) undoes.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, reference: ReferenceMotion, config: TrackingConfig = TrackingConfig(),
                 model: mujoco.MjModel | None = None, render_mode: str | None = None, impairment: Impairment | None = None):
        self.reference, self.config, self.render_mode = reference, config, render_mode
        check_mount_reach(reference, config)
        self.model = model if model is not None else task_scene(reference.object_name, config, impairment)
        self._physics = None
        if config.episode.physics_perturbation > 0:
            self.model = copy.copy(self.model)  # drawn each episode: never the shared scene
            self._physics = ObjectPhysics(self.model, reference.object_name)
        self.data = mujoco.MjData(self.model)
        self._index = SceneIndex(self.model, reference.object_name)
        self.schedule: ReferenceSchedule = schedule_reference(reference, self.model.opt.timestep * config.action.frame_skip)
        if config.rewards.demo_targets == "reference_hand":
            self.schedule = dataclasses.replace(self.schedule, tracked_m=self._hand_keypoints_m(self.schedule.hand_qpos))
        self._target_com_m = target_coms(self.schedule, config.score.object_target, self._index.com_offset_m)
        self._object_qpos = object_qpos(self.schedule.object_pos_m, self.schedule.object_quat_wxyz)
        self._reference_wrist_object_m = np.linalg.norm(self.schedule.tracked_m[:, 0] - self._target_com_m, axis=1)
        self.lift_phase = np.linalg.norm(self._target_com_m - self._target_com_m[0], axis=1) > config.score.success_threshold_m
        """Per reference step: the reference object is more than the success threshold from its start."""
        self._time_encoding = positional_encoding(self.schedule.steps, config.observation.time_encoding_dim)
        self.reward_weights: RewardConfig = task_rewards(config)
        """The reward constants in effect (the prior's turn the object terms off)."""
        self.lift_z_m = self._index.resting_com_z_m + config.rewards.lift_height_m
        """Height the object's centre of mass must reach for the lift bonus (m)."""
        self._guard = PhysicsGuard(self.model, self.data)
        weights = self.reward_weights
        self.needs_contacts = bool(weights.object_reward_needs_contact or weights.contact_bonus_weight
                                   or weights.lift_bonus_needs_lift_off)
        """Whether the reward reads the contacts (:meth:`contacts`) each step."""
        obs_dim = 2 * HAND_QPOS_DIM + 9 + config.observation.time_encoding_dim + 3 * len(reference.keypoint_names)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        synergies = len(synergy_map()[0]) if config.action.muscle_action == "synergy" else 0
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self._index.hand_actuators + synergies,), np.float32)
        self._step = self._episode_step = 0
        self._score = EpisodeScore(config.score)
        self.planned_reference_steps = np.zeros(1, dtype=int)
        """The reference step of every step the current episode would have (lost steps included)."""
        self._pending_divergence: bool | None = None
        self._first_substep_begun = False
        """Whether :meth:`apply_action` began the coming physics step (``mj_step1``, for the CMC feed-forward)."""
        self._keypoint_buffer = np.empty((len(FINGERTIP_SITES) + 1, 3))
        self._feedforward = None
        if config.action.feedforward == "cmc":
            self._feedforward = ComputedMuscleControl(self.model, config.action.feedforward_cmc, self.dt,
                                                      muscle_factors(self.model, impairment))
            self._reference_touches = reference_contact_steps(reference, self.dt)
            self._squeeze = squeeze_offsets(self.model, config.action.feedforward_squeeze_rad)
        self._object_weight_n = float(self.model.body_subtreemass[self._index.object_root] * -self.model.opt.gravity[2])
        self.set_training_steps(0)

    def set_training_steps(self, env_steps: int) -> None:
        """Where training stands (environment steps over all environments): sets the curriculum's
        object-assist strength and termination threshold (:mod:`exoglove.tasks.curriculum`)."""
        curriculum = self.config.curriculum
        self.assist_strength = curriculum.assist_strength(env_steps)
        """Current strength of the object-assist controller (0: off)."""
        task_threshold_m = self.config.termination.terminate_object_error_m
        self.terminate_object_error_m = curriculum.terminate_object_error_m(task_threshold_m, env_steps)
        """Current object-error termination threshold (m; ``None``: none)."""
        self.earliest_start_step = curriculum.earliest_start_step(self.schedule.pregrasp_step, env_steps)
        """The start curriculum's earliest start step (``None``: the task's start)."""

    def _hand_keypoints_m(self, hand_qpos: np.ndarray) -> np.ndarray:
        """(N, 6, 3) wrist and fingertip positions of the hand posed at each row of ``hand_qpos``."""
        data = mujoco.MjData(self.model)
        keypoints = np.empty((len(hand_qpos), len(FINGERTIP_SITES) + 1, 3))
        for qpos, out in zip(hand_qpos, keypoints):
            data.qpos[:HAND_QPOS_DIM] = qpos
            mujoco.mj_kinematics(self.model, data)
            self.read_keypoints_m(data, out)
        return keypoints

    def read_keypoints_m(self, data: mujoco.MjData, out: np.ndarray) -> np.ndarray:
        """Write the wrist and fingertip positions of ``data`` (R_demo's keypoints) into ``out`` (6, 3)."""
        out[0], out[1:] = data.xpos[self._index.wrist], data.site_xpos[self._index.tips]
        return out

    @property
    def dt(self) -> float:
        """Control step (s)."""
        return self.schedule.dt_s

    @property
    def scene_index(self) -> SceneIndex:
        """Ids and offsets of the scene elements the task reads (object, wrist, fingertips, actuators)."""
        return self._index

    @property
    def step_count(self) -> int:
        """The reference step the episode has reached (its start step plus the steps taken)."""
        return self._step

    @property
    def episode_step(self) -> int:
        """Control steps taken in this episode."""
        return self._episode_step

    @property
    def planned_steps(self) -> int:
        """Control steps this episode has if it runs to its end."""
        return self._score.planned_steps

    @property
    def keypoint_count(self) -> int:
        """Keypoints R_demo compares (the wrist and the fingertips)."""
        return len(self._keypoint_buffer)

    def step_targets(self) -> dict[str, np.ndarray]:
        """Per reference step, what the task compares the state with and what it observes (for a
        batched backend that indexes these arrays): ``target_com_m`` (N, 3), ``object_qpos`` (N, 6),
        ``reference_wrist_object_m`` (N,), ``lift_phase`` (N,), ``time_encoding`` (N, D),
        ``keypoints_m`` (N, K, 3), ``tracked_m`` (N, 6, 3), ``hand_qpos`` (N, 29)."""
        schedule = self.schedule
        return {"target_com_m": self._target_com_m, "object_qpos": self._object_qpos,
                "reference_wrist_object_m": self._reference_wrist_object_m, "lift_phase": self.lift_phase,
                "time_encoding": self._time_encoding, "keypoints_m": schedule.keypoints_m,
                "tracked_m": schedule.tracked_m, "hand_qpos": schedule.hand_qpos}

    def _reference_step(self) -> int:
        return min(self._step, self.schedule.steps - 1)

    # -- state ------------------------------------------------------------------------------------

    def _start_step(self, options: dict | None) -> int:
        if options and "start_step" in options:
            return int(np.clip(options["start_step"], 0, self.schedule.steps - 1))
        if self.earliest_start_step is not None:
            return int(self.np_random.integers(self.earliest_start_step, self.schedule.pregrasp_step + 1))
        if self.config.episode.start == "pregrasp":
            return self.schedule.pregrasp_step
        if self.config.episode.start == "random_phase":
            latest = max(self.schedule.steps - self.config.episode.min_episode_steps, 0)
            return int(self.np_random.integers(0, latest + 1))
        return 0

    def set_reference_state(self, step: int) -> None:
        """Put hand and object at the reference's step ``step``, at rest, muscles inactive."""
        schedule, index = self.schedule, self._index
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:HAND_QPOS_DIM] = schedule.hand_qpos[step]
        self.data.qpos[index.object_qpos] = self._object_qpos[step]
        self.data.ctrl[index.position_actuators] = schedule.hand_qpos[step][:index.position_count]
        mujoco.mj_forward(self.model, self.data)
        self._step = step
        self._first_substep_begun = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``options={"start_step": k}`` starts at reference step ``k``."""
        super().reset(seed=seed)
        if self._physics is not None:
            p = self.config.episode.physics_perturbation
            self._physics.scale(*self.np_random.uniform(1 - p, 1 + p, 2))
        self.set_reference_state(self._start_step(options))
        if self.config.episode.reset_noise_std > 0:
            hand = slice(self._index.position_count, HAND_QPOS_DIM)
            noise = self.np_random.standard_normal(HAND_QPOS_DIM - self._index.position_count)
            self.data.qpos[hand] += self.config.episode.reset_noise_std * noise
            mujoco.mj_forward(self.model, self.data)
        self._episode_step = 0
        planned = self.config.episode.episode_steps or max(self.schedule.steps - 1 - self._step, 1)
        self.planned_reference_steps = np.minimum(self._step + np.arange(1, planned + 1), self.schedule.steps - 1)
        self._score = EpisodeScore(self.config.score, planned, int(self.lift_phase[self.planned_reference_steps].sum()))
        return self._observation(), {"reference_step": self._step}

    def measure(self) -> Measurement:
        """Read the current state against the current reference step (needs up-to-date kinematics).

        The arrays are views into ``data``, valid until the next step.
        """
        data, index, k = self.data, self._index, self._reference_step()
        keypoints = self.read_keypoints_m(data, self._keypoint_buffer)
        keypoints -= self.schedule.tracked_m[k]
        object_com, wrist_com = data.xipos[index.object_com], data.xipos[index.wrist]
        target_com, target_quat = self._target_com_m[k], self.schedule.object_quat_wxyz[k]
        object_quat = data.xquat[index.object_root]
        touching, on_table = self.contacts() if self.needs_contacts else (0, False)
        return Measurement(
            object_com_m=object_com, object_quat_wxyz=object_quat,
            object_inertia_frame=data.ximat[index.object_com],
            target_com_m=target_com, target_quat_wxyz=target_quat, wrist_com_m=wrist_com,
            keypoint_errors_m=np.sqrt(np.einsum("ij,ij->i", keypoints, keypoints)),
            object_error_m=_distance(object_com, target_com), wrist_object_m=_distance(object_com, wrist_com),
            rotation_error_rad=rewards.rotation_error_rad(object_quat, target_quat),
            touching_digits=touching, object_on_table=on_table,
        )

    def contacts(self) -> tuple[int, bool]:
        """(digits touching the object, whether the object touches the table) in the current contacts."""
        return self._index.contacts(self.data)

    def terminated(self, measurement: Measurement) -> bool:
        """MyoDex's failure conditions (manipulation mode only, see :func:`myodex_failure`)."""
        if self.config.mode == "prior":
            return False
        return bool(myodex_failure(measurement, self._reference_wrist_object_m[self._reference_step()],
                                   self.terminate_object_error_m, self.config.termination.terminate_wrist_object_m))

    def reward_terms(self, measurement: Measurement, terminated: bool) -> dict[str, float]:
        """Each weighted reward term at ``measurement``; the reward is their sum."""
        rotation = measurement.rotation_error_rad
        if self.reward_weights.rotation_error != "geodesic":
            rotation = rewards.rotation_error_rad(inertia_quat_wxyz(measurement.object_inertia_frame),
                                                  measurement.target_quat_wxyz, self.reward_weights.rotation_error)
        remaining = max(self._score.planned_steps - self._episode_step, 0)
        return weighted_reward_terms(self.reward_weights, measurement, rotation, self.lift_z_m, terminated, remaining)

    # -- stepping ---------------------------------------------------------------------------------

    def apply_action(self, action: np.ndarray) -> None:
        """Set the controls from a normalised action (see the module docstring)."""
        a = np.clip(action, -1.0, 1.0)
        index, ctrl = self._index, self.data.ctrl
        arm = a[index.position_actuators]
        if self.config.action.arm_action == "reference_offset":
            arm = self.config.action.arm_offset_scale * arm + \
                self.schedule.hand_qpos[min(self._step + 1, self.schedule.steps - 1), :index.position_count]
        ctrl[index.position_actuators] = np.clip(arm, index.position_low, index.position_high)
        muscles = a[index.muscles]
        if self.config.action.muscle_action == "synergy":
            muscles = blend_muscle_actions(a[index.hand_actuators:], muscles, self.config.action.synergy_phi)
        if self._feedforward is None:
            ctrl[index.muscles] = 1.0 / (1.0 + np.exp(-5.0 * (muscles - 0.5)))
        else:
            mujoco.mj_step1(self.model, self.data)  # what CMC reads; advance_physics finishes this physics step
            self._first_substep_begun = True
            ctrl[index.muscles] = np.clip(self._cmc_excitations() + self.config.action.residual_scale * muscles, 0.0, 1.0)
        if self.config.curriculum.object_assist > 0:  # also once withdrawn: the force is then zero
            self.data.xfrc_applied[index.object_com, :3] = self.assist_force_n()

    def feedforward_excitations(self) -> np.ndarray:
        """The CMC feed-forward's 39 excitations for the coming control step: toward the next
        reference step's hand pose (plus the squeeze while the reference touches the object)."""
        mujoco.mj_forward(self.model, self.data)
        return self._cmc_excitations()

    def _cmc_excitations(self) -> np.ndarray:
        """:meth:`feedforward_excitations` at ``data``'s positions and velocities as last computed (``mj_forward``,
        or the ``mj_step1`` that begins a control step's physics)."""
        schedule, k = self.schedule, min(self._step, self.schedule.steps - 2)
        target = schedule.hand_qpos[k + 1] + self._squeeze * self._reference_touches[k]
        velocity = (schedule.hand_qpos[k + 1] - schedule.hand_qpos[k]) / schedule.dt_s
        return self._feedforward.excitations(self.data, target, velocity)

    def assist_force_n(self) -> np.ndarray:
        """The object-assist force (N, world frame) at the object's centre of mass for the coming step:
        ``s · (m g ẑ + kp (x̂ − x) − kd ẋ)`` toward the next reference step."""
        curriculum, index = self.config.curriculum, self._index
        target = self._target_com_m[min(self._step + 1, self.schedule.steps - 1)]
        pull = curriculum.assist_kp_n_per_m * (target - self.data.xipos[index.object_com])
        pull -= curriculum.assist_kd_n_s_per_m * self.data.qvel[index.object_translation_dof]
        pull[2] += self._object_weight_n
        return self.assist_strength * pull

    def accept_stepped_state(self, state: np.ndarray) -> None:
        """Take the full physics state reached by stepping elsewhere (another ``MjData``) after
        :meth:`apply_action`; the next :meth:`step` then skips the physics.

        MuJoCo's automatic reset after a bad acceleration sets the time back to zero, so a state
        whose time is not one control step later marks a divergence, as does a non-finite one.
        """
        time_before, self._first_substep_begun = self.data.time, False
        mujoco.mj_setState(self.model, self.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._settle(self._guard.diverged(time_before, self.config.action.frame_skip, stepped_here=False))

    def advance_physics(self) -> None:
        """The physics of the coming control step (after :meth:`apply_action`): ``frame_skip`` steps
        of ``mj_step`` in this environment's own ``MjData`` (the first finished by ``mj_step2`` when the feed-forward
        began it: ``mj_step1`` + ``mj_step2`` is ``mj_step``, without a second ``mj_forward``), the divergence guard, then the
        kinematics the measurements read; the next :meth:`step` then skips the physics.

        MuJoCo releases the GIL while it steps, so worker threads can run this for many environments
        at once (:class:`exoglove.envs.vector.BatchedTrackingVecEnv`).
        """
        time_before = self.data.time
        steps = self.config.action.frame_skip
        if self._first_substep_begun:  # apply_action ran mj_step1 for CMC: the first step's second half, then the rest
            self._first_substep_begun = False
            mujoco.mj_step2(self.model, self.data)
            steps -= 1
        if steps:
            mujoco.mj_step(self.model, self.data, nstep=steps)
        self._settle(self._guard.diverged(time_before, self.config.action.frame_skip))

    def _settle(self, diverged: bool) -> None:
        """After a control step's physics: MuJoCo's default state if it diverged, kinematics."""
        if diverged:
            mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_kinematics(self.model, self.data)
        self._pending_divergence = diverged

    def take_physics_result(self) -> bool:
        """Whether the physics advanced by :meth:`advance_physics` diverged; marks it consumed."""
        diverged, self._pending_divergence = self._pending_divergence, None
        if diverged is None:
            raise RuntimeError("take_physics_result() before advance_physics()")
        return diverged

    def step(self, action):
        if self._pending_divergence is None:
            self.apply_action(action)
            self.advance_physics()
        diverged = self.take_physics_result()
        self.count_step()
        measurement = self.measure()
        terminated = not diverged and self.terminated(measurement)
        terms = self.reward_terms(measurement, terminated)
        info = self._metrics(measurement, terms)
        info["physics_diverged"] = diverged
        reward = 0.0 if diverged else float(sum(terms.values()))
        truncated = diverged or bool(out_of_time(self.config, self._step, self._episode_step, self.schedule.steps))
        observation = self._observation()
        return observation, self.finish_step(observation, reward, info), terminated, truncated, info

    #: Whether a vec env may compute this class's steps batched (:func:`exoglove.envs.batched.finish_steps`,
    #: then :meth:`finish_step` per environment); a subclass whose ``step`` adds more than ``finish_step`` says no.
    batchable_step = True

    @classmethod
    def prepare_chunk_actions(cls, envs: list[TrackingEnv], actions: np.ndarray) -> list[tuple]:
        """:meth:`apply_action`'s arguments for each of ``envs`` (a vec env's chunk of environments of this class)
        given their ``actions``, worked out once for them all before their physics; here nothing to prepare: each
        environment's own action."""
        return [(action,) for action in actions]

    def finish_step(self, observation: np.ndarray, reward: float, info: dict[str, Any]) -> float:
        """What a subclass adds to a step once the task's part is done (``info`` in place); returns the reward."""
        return reward

    def count_step(self) -> int:
        """Advance the step counters once a control step's physics has run (what :meth:`step` does
        next); returns the reference step the new state is compared with."""
        self._step += 1
        self._episode_step += 1
        return self._reference_step()

    def record_success(self, error_m: float, lift_phase: bool) -> dict[str, Any]:
        """Count one step's outcome in the episode's score (:meth:`EpisodeScore.record_success`)."""
        return self._score.record_success(error_m, lift_phase)

    def _metrics(self, measurement: Measurement, terms: dict[str, float]) -> dict[str, Any]:
        error, k = measurement.object_error_m, self._reference_step()
        lift_phase = bool(self.lift_phase[k])
        counted = self.record_success(error, lift_phase)
        return {
            "success": counted["success"], "object_error_m": error, "rotation_error_rad": measurement.rotation_error_rad,
            "accumulated_error_m": counted["accumulated_error_m"], "pip_wrist_m": self.pip_wrist_m(),
            "mean_activation": float(self.data.act.sum()) / self.model.na,
            **{REWARD_INFO_KEYS[name]: value for name, value in terms.items()},
            "success_rate": counted["success_rate"], "lift_phase": lift_phase,
            "lift_success_rate": counted["lift_success_rate"], "reference_step": k,
        }

    def lost_steps(self, last_info: dict[str, Any]) -> list[dict[str, Any]]:
        """The metrics of the steps an episode that ended early (termination, divergence) would still
        have had, with the state frozen where it ended: no success, the last object error (the
        accumulated error keeps adding it and its penalty), every other value as at the end.

        This is how figures over whole references avoid survivor bias, and it matches the success
        rates, which count lost steps as failures.
        """
        lost = []
        for k in self.planned_reference_steps[self._episode_step:]:
            self._episode_step += 1
            lost.append({**last_info, "success": False, "reference_step": int(k), "lift_phase": bool(self.lift_phase[k]),
                         "accumulated_error_m": self._score.accumulate_error(last_info["object_error_m"]),
                         "success_rate": self._score.success_rate(),
                         "lift_success_rate": self._score.lift_success_rate()})
        return lost

    def at_rest(self) -> TrackingEnv | None:
        """This task on the same scene with the feed-forward off (action 0 is then the hand at rest:
        :func:`exoglove.envs.trials.floors`' ``no_feedforward``); ``None`` without a feed-forward."""
        if self.config.action.feedforward == "none":
            return None
        return TrackingEnv(self.reference, self.config.with_fields(feedforward="none"), model=self.model)

    def static_floor(self) -> float:
        """The paper's success rate of an object that never moves over the current episode: the share
        of its steps with the reference object within the success threshold of its start."""
        return float(1.0 - self.lift_phase[self.planned_reference_steps].mean())

    def pip_wrist_m(self) -> float:
        """Distance from the middle finger's PIP joint to the wrist (the paper's Fig. 6)."""
        index = self._index
        return _distance(self.data.xanchor[index.middle_pip], self.data.xpos[index.wrist])

    def _observation(self) -> np.ndarray:
        data, index, k = self.data, self._index, self._reference_step()
        kinematics = np.concatenate([
            data.qpos[:HAND_QPOS_DIM], data.qvel[:HAND_QPOS_DIM], data.xipos[index.object_com],
            data.qpos[index.object_rotation_qpos], data.qvel[index.object_translation_dof],
        ])
        if self.config.observation.obs_noise_std > 0:
            kinematics *= 1.0 + self.config.observation.obs_noise_std * self.np_random.standard_normal(kinematics.shape)
        return np.concatenate([kinematics, self._time_encoding[k], self.schedule.keypoints_m[k].ravel()],
                              dtype=np.float32)

    def reference_qpos(self) -> np.ndarray:
        """The current joint positions with the object's joints at the reference pose of the current
        step (for drawing the reference object as a ghost)."""
        qpos = self.data.qpos.copy()
        qpos[self._index.object_qpos] = self._object_qpos[self._reference_step()]
        return qpos

    def render(self):
        """An RGB frame from the close object camera (needs an offscreen GL, see docs/guide.md)."""
        from exoglove.sim.render import render_frame

        return render_frame(self.model, self.data.qpos)
