"""Where does computed muscle control lose the hand on a recorded grasp: before the object, or holding it?

Two measurements on one reference, with the residual task's feed-forward gains on its scene:

1. **trace** — the CMC oracle (``exoglove.envs.oracles.cmc``) played along the reference; every
   ``--every`` control steps, the largest joint error of the thumb, index and middle finger and the wrist
   (rad), the arm mount's position error (cm), the hand–object contacts and the object's displacement (cm);
2. **reach** — with the object out of the way, the hand started in the reference's first posture and CMC
   asked to hold the same posture with the thumb's four joints moved by ``--targets`` random offsets within
   ±``--offset-rad``: the share of each offset still left after ``--hold-s`` seconds, beside the share of it
   that lies outside the cone of the five thumb muscles' torques at the start (FPL, EPL, EPB, APL, OP;
   non-negative least squares), and the error when started at the target instead.

    .venv/bin/python benchmarks/probes/cmc_reach.py REFERENCE.npz [--every 5] [--targets 24]

Found (session 13, BENCHMARKS.md "Why computed muscle control drops the recorded grasps"): on the committed tomato
reference 142853 (CMC lift phase 0% on this machine; 90.7% on the one it was made on) the thumb is 0.25 rad off by
control step 5 and 0.45 rad by step 25, the middle finger 0.78 rad at step 5, the mount 2.9 cm at step 10, all
before any contact (first at step ~35); the object is pushed 3.2 cm at steps 30–45 and never lifted. Reach: of 24
thumb targets within ±0.4 rad of the first posture, CMC leaves 60–240% of the offset after 1 s whether the offset
lies inside the thumb muscles' torque cone (10 of them) or not (correlation 0.32), while started at the target it
holds them within 0.03–0.26 rad (median 0.08): CMC cannot move the MyoHand's thumb between postures it can hold — the failing level is the controller's tracking, not the grasp's statics
(``exoglove.sim.holding``: a grasp solved with its holding torque met, 0.002 N·m unmet, still carries 0%).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import tyro
from scipy.optimize import nnls

from exoglove.envs.oracles import cmc
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.moments import actuator_moments
from exoglove.sim.objects import OBJECT_JOINTS, object_collision_geoms
from exoglove.sim.scene import ARM_JOINTS, HAND_JOINT_GROUPS, HAND_QPOS_DIM, hand_geoms
from exoglove.tasks.cmc import ComputedMuscleControl
from exoglove.tasks.config import TrackingConfig, task_scene
from exoglove.training.tasks import TASKS

#: The thumb's five muscles in the MyoHand.
THUMB_MUSCLES = ("FPL", "EPL", "EPB", "APL", "OP")
#: Where the object waits while the hand moves alone (metres, far outside the scene).
AWAY_M = (5.0, 5.0, 5.0)


@dataclasses.dataclass(frozen=True)
class Args:
    reference: tyro.conf.Positional[Path]
    """Reference npz file."""
    every: int = 5
    """Print the trace every this many control steps."""
    targets: int = 24
    """Random thumb targets of the reach test."""
    offset_rad: float = 0.4
    """Largest offset of each thumb joint from the first posture."""
    hold_s: float = 1.0
    """How long CMC has to reach each target."""
    seed: int = 0
    """Seed of the targets."""


def _task(reference: ReferenceMotion) -> TrackingConfig:
    reach = reference.provenance.get("executable_grasp", {}).get("mount_reach", "model")
    return TASKS["residual"].tracking.with_fields(mount_reach=reach)


def trace(reference: ReferenceMotion, every: int) -> None:
    task, rows = _task(reference), []

    def observe(model, data, step, target):
        if step % every:
            return
        hand, body = set(hand_geoms(model).tolist()), model.body(reference.object_name).id
        held = set(object_collision_geoms(model, reference.object_name))
        contacts = sum((c.geom1 in hand and c.geom2 in held) or (c.geom2 in hand and c.geom1 in held) for c in data.contact[:data.ncon])
        errors = [np.abs(target[adr] - data.qpos[adr]).max() for adr in
                  ([model.jnt_qposadr[model.joint(j).id] for j in HAND_JOINT_GROUPS[g]] for g in ("thumb", "index", "middle", "wrist"))]
        moved = 100 * np.linalg.norm(data.xipos[body] - reference.object_pos_m[0])
        rows.append(f"| {step} | {' | '.join(f'{e:.2f}' for e in errors)} | {100 * np.linalg.norm(target[:3] - data.qpos[:3]):.1f} | "
                    f"{contacts} | {moved:.1f} |")

    result = cmc(reference, task=task, observe=observe)
    print(f"CMC oracle: success {100 * result['success_rate']:.1f}%, lift phase {100 * (result['lift_success_rate'] or 0):.1f}%\n")
    print("| step | thumb rad | index rad | middle rad | wrist rad | mount cm | contacts | object moved cm |\n"
          "| --- | --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))


def reach(reference: ReferenceMotion, args: Args) -> None:
    task = _task(reference)
    model = task_scene(reference.object_name, task)
    data = mujoco.MjData(model)
    control = ComputedMuscleControl(model, task.action.feedforward_cmc, model.opt.timestep * task.action.frame_skip)
    away = model.jnt_qposadr[model.joint(OBJECT_JOINTS[0]).id]
    joints = [model.joint(j).id for j in HAND_JOINT_GROUPS["thumb"]]
    qpos, dofs = model.jnt_qposadr[joints], model.jnt_dofadr[joints]
    start = reference.hand_qpos[0]

    def settle(posture: np.ndarray, target: np.ndarray) -> np.ndarray:
        mujoco.mj_resetData(model, data)
        data.qpos[:HAND_QPOS_DIM], data.ctrl[:len(ARM_JOINTS)] = posture, target[:len(ARM_JOINTS)]
        for _ in range(int(round(args.hold_s / control.dt))):
            data.qpos[away:away + 3] = AWAY_M
            mujoco.mj_forward(model, data)
            data.ctrl[control.muscles] = control.excitations(data, target, np.zeros_like(target))
            mujoco.mj_step(model, data, nstep=task.action.frame_skip)
        return data.qpos[qpos].copy()

    data.qpos[:HAND_QPOS_DIM] = start
    mujoco.mj_forward(model, data)
    muscles = [model.actuator(name).id for name in THUMB_MUSCLES]
    cone = -actuator_moments(model, data)[muscles][:, dofs].T  # joint torque per unit of each muscle's pull
    low, high = model.jnt_range[joints].T
    rng, rows = np.random.default_rng(args.seed), []
    for _ in range(args.targets):
        target = start.copy()
        target[qpos] = np.clip(start[qpos] + rng.uniform(-args.offset_rad, args.offset_rad, len(qpos)), low, high)
        offset = target[qpos] - start[qpos]
        outside = nnls(cone, offset)[1] / np.linalg.norm(offset)
        left = np.linalg.norm(target[qpos] - settle(start, target)) / np.linalg.norm(offset)
        held = np.abs(target[qpos] - settle(target, target)).max()
        rows.append((outside, left, held))
    print("\n| offset outside the thumb muscles' torque cone | offset left after the hold | started at the target: error rad |\n"
          "| --- | --- | --- |")
    for outside, left, held in sorted(rows):
        print(f"| {100 * outside:.0f}% | {100 * left:.0f}% | {held:.2f} |")
    outside, left, _ = np.array(rows).T
    print(f"\ncorrelation (outside, left): {np.corrcoef(outside, left)[0, 1]:.2f}")


def main(args: Args) -> None:
    reference = ReferenceMotion.load(args.reference)
    trace(reference, args.every)
    reach(reference, args)


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
