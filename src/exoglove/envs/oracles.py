"""Simple controllers that check a reference is physically executable before anything learns it.

Each oracle drives the hand of a :class:`TrackingEnv` (terminations off, first frame, no noise) every
2 ms physics substep and reads the environment's own metrics (the paper's success and the lift-phase
success), so an oracle's number means what a policy's does:

- ``replay``: kinematic replay — the arm mount and the 23 hand joints follow the reference's
  ``hand_qpos`` (linear between control steps, velocities by finite difference), made truly kinematic
  by a large armature on their degrees of freedom in a private model copy (with the model's finger
  armature of 1e-4 a finger contact has the effective mass of a few grams and cannot carry an
  object); the object is free.
- ``torque_pd``: muscles off (actuation disabled: no active or passive muscle force); arm mount and
  wrist kinematic as above; the 20 finger and thumb joints by a gravity-compensated joint-torque PD
  ``qfrc_applied = kp (q_ref + squeeze − q) − kd q̇ + qfrc_bias`` with a small flexion offset
  ``squeeze`` on the flexion joints while the reference hand touches the object (a grip needs its
  targets slightly inside the object; before the contact the offset would push the object away).
- ``cmc``: computed muscle control (``exoglove.tasks.cmc``) drives the 39 muscles; the arm mount is the
  task's own, on its position actuators.
- ``static_hold``: the grasp without its motion — hand and object placed as the reference has them at a few
  frames, the table's collisions off, the hand kinematic and still, gravity on: does the object stay? It tells a grasp
  that cannot hold the object from one the replay never reaches (the object pushed during the closing).

If a hand moved exactly along a reference cannot lift the object, no policy on that reference can.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import evaluation_config
from exoglove.errors import UserError
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.impairment import Impairment, muscle_factors
from exoglove.sim.scene import ARM_JOINTS, HAND_JOINT_GROUPS, HAND_QPOS_DIM, squeeze_offsets
from exoglove.sim.table import TABLE_BODY
from exoglove.tasks.cmc import ComputedMuscleControl
from exoglove.tasks.config import TrackingConfig, task_scene
from exoglove.tasks.schedule import reference_contact_steps

#: Armature (kg·m² or kg) that makes a degree of freedom follow its set trajectory regardless of contacts.
KINEMATIC_ARMATURE = 100.0
#: Degrees of freedom of the arm mount and the wrist (pro_sup, deviation, flexion): kinematic in ``torque_pd``.
MOUNT_AND_WRIST_DOFS = len(ARM_JOINTS) + 3
#: ``static_hold``: how long the hand holds still (s), and the object's drift (m) under which it is held.
HOLD_DURATION_S = 0.5
HOLD_DRIFT_M = 0.02


def oracle_task(config: TrackingConfig = TrackingConfig()) -> TrackingConfig:
    """The task an oracle is scored on: ``config`` as evaluated, without the trials' reset noise and
    without terminations."""
    return evaluation_config(config, reset_noise_std=0.0).with_fields(terminate_object_error_m=None, terminate_wrist_object_m=None)


def kinematic_model(model: mujoco.MjModel, dofs: int) -> mujoco.MjModel:
    """A private copy of ``model`` whose first ``dofs`` degrees of freedom are kinematic (armature;
    their damping off: the oracle sets their motion, and a damper, e.g. the positioner mount's,
    would stop it within a substep, so the hand would jump between poses instead of moving)."""
    heavy = copy.copy(model)
    heavy.dof_armature[:dofs] = KINEMATIC_ARMATURE
    heavy.dof_damping[:dofs] = 0.0
    return heavy


Substep = Callable[[mujoco.MjData, int, np.ndarray, np.ndarray], None]
"""Sets a substep's controls from (data, control step, reference hand qpos at the substep, its velocity)."""


def run_oracle(reference: ReferenceMotion, model: mujoco.MjModel, substep: Substep,
               config: TrackingConfig = TrackingConfig()) -> dict:
    """Play ``reference`` with ``substep`` on ``model``; the environment's success, lift-phase success,
    largest object error and the wrist's tracking error."""
    env = TrackingEnv(reference, oracle_task(config), model=model)
    env.reset(seed=0)
    sim, schedule, skip = mujoco.MjData(model), env.schedule, config.action.frame_skip
    state_size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state = np.empty(state_size)
    done, info, errors, wrist, joints = False, {}, [], [], []
    while not done:
        k = min(env.step_count, schedule.steps - 2)  # the reference step this control step starts from
        mujoco.mj_getState(model, env.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_setState(model, sim, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        velocity = (schedule.hand_qpos[k + 1] - schedule.hand_qpos[k]) / schedule.dt_s
        for i in range(skip):
            target = schedule.hand_qpos[k] + (i + 1) / skip * (schedule.hand_qpos[k + 1] - schedule.hand_qpos[k])
            substep(sim, k, target, velocity)
            mujoco.mj_step(model, sim)
        mujoco.mj_getState(model, sim, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        env.accept_stepped_state(state)
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        errors.append(info["object_error_m"])
        joints.append(np.abs(env.data.qpos[len(ARM_JOINTS):HAND_QPOS_DIM] - schedule.hand_qpos[k + 1, len(ARM_JOINTS):]))
        wrist.append(float(env.measure().keypoint_errors_m[0]))
        done = terminated or truncated
    return {"success_rate": float(info["success_rate"]), "lift_success_rate": _finite(info["lift_success_rate"]),
            "object_error_max_m": float(max(errors)), "wrist_error_median_m": float(np.median(wrist)),
            "hand_joint_error_rad": {"median": float(np.median(joints)), "p95": float(np.percentile(joints, 95))},
            "physics_diverged": bool(info["physics_diverged"])}


def _finite(value: float) -> float | None:
    return None if np.isnan(value) else float(value)


def _set_kinematic(data: mujoco.MjData, dofs: int, target: np.ndarray, velocity: np.ndarray) -> None:
    data.qpos[:dofs] = target[:dofs]
    data.qvel[:dofs] = velocity[:dofs]


def replay(reference: ReferenceMotion, config: TrackingConfig = TrackingConfig(),
           model: mujoco.MjModel | None = None) -> dict:
    """Kinematic replay of the whole hand along the reference (see the module docstring)."""
    model = kinematic_model(model if model is not None else task_scene(reference.object_name, config), HAND_QPOS_DIM)
    muscles = model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE

    def substep(data, step, target, velocity):
        data.ctrl[muscles] = 0.0
        data.ctrl[:len(ARM_JOINTS)] = target[:len(ARM_JOINTS)]
        _set_kinematic(data, HAND_QPOS_DIM, target, velocity)

    return run_oracle(reference, model, substep, config)


def contact_steps(reference: ReferenceMotion, config: TrackingConfig = TrackingConfig()) -> np.ndarray:
    """Per control step of ``config``'s task, whether the reference hand touches the object."""
    return reference_contact_steps(reference, task_scene(reference.object_name, config).opt.timestep * config.action.frame_skip)


def torque_pd(reference: ReferenceMotion, kp: float = 5.0, kd: float = 0.02, squeeze_rad: float = 0.1,
              config: TrackingConfig = TrackingConfig(), model: mujoco.MjModel | None = None) -> dict:
    """Fingers by joint-torque PD (N·m/rad, N·m·s/rad) toward the reference plus ``squeeze_rad``,
    muscles off, arm mount and wrist kinematic; the gains are in the result."""
    model = kinematic_model(model if model is not None else task_scene(reference.object_name, config), MOUNT_AND_WRIST_DOFS)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    offsets = squeeze_offsets(model, squeeze_rad)
    fingers = slice(MOUNT_AND_WRIST_DOFS, HAND_QPOS_DIM)
    touching = contact_steps(reference, config)

    def substep(data, step, target, velocity):
        _set_kinematic(data, MOUNT_AND_WRIST_DOFS, target, velocity)
        goal = target + offsets * touching[step + 1]
        data.qfrc_applied[fingers] = (kp * (goal[fingers] - data.qpos[fingers]) - kd * data.qvel[fingers]
                                      + data.qfrc_bias[fingers])

    return {**run_oracle(reference, model, substep, config), "kp": kp, "kd": kd, "squeeze_rad": squeeze_rad}


def cmc(reference: ReferenceMotion, impairment: Impairment | None = None, task: TrackingConfig = TrackingConfig(),
        ideal_joint_groups: Sequence[str] = (),
        observe: Callable[[mujoco.MjModel, mujoco.MjData, int, np.ndarray], None] | None = None,
        controller: type[ComputedMuscleControl] = ComputedMuscleControl, model: mujoco.MjModel | None = None) -> dict:
    """The muscle-level oracle: computed muscle control with the task's feed-forward settings
    (``task.action.feedforward_cmc``, ``task.action.feedforward_squeeze_rad`` while the reference touches the
    object: what residual control's action 0 does) drives the hand, healthy or weakened by
    ``impairment``, along ``reference`` with the object present; the arm mount (``task.scene.mount``, as in
    the environment) follows the reference on its actuators.

    ``ideal_joint_groups`` (names of :data:`~exoglove.sim.scene.HAND_JOINT_GROUPS`) finds the level
    that fails: on their joints the muscles' torque is replaced, every substep, by exactly the torque
    CMC asks for (``qfrc_applied`` = desired − the muscles'), as if ideal actuators drove them; the
    muscles still drive the other joints. With every group ideal this is a joint-torque PD oracle
    with CMC's gains.

    ``observe(model, data, control_step, target_hand_qpos)``, if given, is called once per control
    step, after the solve, with the state the step starts from (forces of its last ``mj_forward``).
    ``controller``: the CMC class (a variant of it, for probes that compare formulations). ``model``: the scene
    to run on instead of the task's (e.g. a perturbed copy, ``exoglove.envs.perturbations.perturbed_model``)."""
    model = model if model is not None else task_scene(reference.object_name, task, impairment)
    action = task.action
    control = controller(model, action.feedforward_cmc, model.opt.timestep * action.frame_skip, muscle_factors(model, impairment))
    touches = reference_contact_steps(reference, control.dt)
    squeeze = squeeze_offsets(model, task.action.feedforward_squeeze_rad)
    ideal = hand_joint_dofs(model, ideal_joint_groups)
    arm, unmet = len(ARM_JOINTS), []
    held = {"step": None}

    def substep(data, step, target, velocity):
        data.ctrl[:arm] = target[:arm]
        if held["step"] != step:  # one solve per control step, at its first substep
            mujoco.mj_forward(model, data)
            end = target + velocity * (control.dt - model.opt.timestep) + squeeze * touches[step]  # the step's end target
            data.ctrl[control.muscles] = control.excitations(data, end, velocity)
            unmet.append(np.abs(control.unmet_torque_nm).max())
            held["step"] = step
            if observe is not None:
                observe(model, data, step, target)
        if len(ideal):
            mujoco.mj_forward(model, data)
            desired = control.desired_torque(data, target + squeeze * touches[step], velocity)
            data.qfrc_applied[ideal] = desired[ideal - arm] - data.qfrc_actuator[ideal]

    result = run_oracle(reference, model, substep, task)
    return {**result, "impairment": impairment.name if impairment else "healthy",
            "kp": task.action.feedforward_cmc.finger_kp, "squeeze_rad": task.action.feedforward_squeeze_rad,
            "ideal_joint_groups": list(ideal_joint_groups),
            "unmet_torque_nm_median": float(np.median(unmet)) if unmet else 0.0}


def static_hold(reference: ReferenceMotion, config: TrackingConfig = TrackingConfig(),
                model: mujoco.MjModel | None = None) -> dict:
    """The object's drift (m) over :data:`HOLD_DURATION_S` with the hand held still (kinematic) and the table's
    collisions off, hand and object placed as the reference has them at the grasp frame (the executable grasp's, else
    the pre-grasp frame), the middle of the carry and the last frame; ``held``: every drift under :data:`HOLD_DRIFT_M`."""
    model = kinematic_model(model if model is not None else task_scene(reference.object_name, config), HAND_QPOS_DIM)
    table = model.geom_bodyid == model.body(TABLE_BODY).id
    model.geom_contype[table], model.geom_conaffinity[table] = 0, 0
    data = mujoco.MjData(model)
    grasp = int(reference.provenance.get("executable_grasp", {}).get("grasp_frame", reference.pregrasp_frame))
    frames = sorted({grasp, (grasp + reference.frames - 1) // 2, reference.frames - 1})
    body = model.body(reference.object_name).id
    drifts = []
    for frame in frames:
        qpos = reference.scene_qpos(frame)
        mujoco.mj_resetData(model, data)
        data.qpos[:] = qpos
        data.ctrl[:len(ARM_JOINTS)] = qpos[:len(ARM_JOINTS)]  # the mount's position actuators hold it where it is
        mujoco.mj_forward(model, data)
        start = data.xipos[body].copy()
        for _ in range(int(round(HOLD_DURATION_S / model.opt.timestep))):
            _set_kinematic(data, HAND_QPOS_DIM, qpos, np.zeros(HAND_QPOS_DIM))
            mujoco.mj_step(model, data)
        drifts.append(float(np.linalg.norm(data.xipos[body] - start)))
    return {"frames": frames, "drift_m": drifts, "held": bool(max(drifts) < HOLD_DRIFT_M)}


def hand_joint_dofs(model: mujoco.MjModel, groups: Sequence[str]) -> np.ndarray:
    """The degrees of freedom of the named :data:`~exoglove.sim.scene.HAND_JOINT_GROUPS`, in order."""
    unknown = [name for name in groups if name not in HAND_JOINT_GROUPS]
    if unknown:
        raise UserError(f"unknown joint group {unknown[0]!r}; valid: {', '.join(HAND_JOINT_GROUPS)}")
    return np.array(sorted(model.jnt_dofadr[model.joint(joint).id] for name in groups for joint in HAND_JOINT_GROUPS[name]),
                    dtype=int)
