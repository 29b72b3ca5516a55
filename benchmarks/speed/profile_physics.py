"""Where ``mj_step`` spends its time on a run's task, and which hand geom pairs ever touch.

    .venv/bin/python benchmarks/speed/profile_physics.py models/manipulation/004_sugar_box/004_sugar_box-20200709_142517 \
        --reference runs/refs-exec/005_tomato_soup_can-20200709_142853.npz [more references] [--trials 3] \
        [--solver-tolerance 1e-6] [--no-contacts]

Plays the run's policy (deterministic, seeds 0..trials-1, the evaluation's reset noise) and action 0 (the
task's feed-forward alone) on the run's task (its mount, contact, collision and physics options, with
the ``PhysicsConfig`` options given here laid over):
1. on the first reference, with MuJoCo's timers (``data.timer``, ``mjtTimer``): time per physics step in each stage, over the
   whole episode and over the reference's contact phase (grasp and lift: the control steps where the
   reference hand touches the object), and the solver's iterations per step;
2. on every reference (the policy only on those of its own object), with a control callback that reads
   every substep's contacts (and those of the feed-forward's ``mj_forward``): for each pair of colliding geoms, the
   substeps with a contact in the list (within the margin) and with one that touches (distance ≤ 0).
The timers need a clock callback; a C clock is compiled with ``cc`` when there is one (else a Python
callable, whose call overhead inflates the small stages: ``clock`` in the output says which).

Prints one JSON object. The hand's body pairs (both on the arm mount or hand) none of whose geom pairs
ever came within the margin are ``hand_self_pairs_never_in_contact_bodies`` (what
``bench_physics_options.py --exclude-pairs`` excludes).
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import shutil
import subprocess
import tempfile
import time
from collections import Counter
from pathlib import Path

import mujoco
import numpy as np
import tyro

from exoglove.envs.speed import machine
from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import evaluation_config, zero_action
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.scene import hand_geoms
from exoglove.tasks.schedule import reference_contact_steps
from exoglove.training.policies import load_run_policy
from exoglove.training.runs import RunFolder

#: The stages reported: (name, timer), the position stages split as MuJoCo's profiler does.
STAGES = {"step": mujoco.mjtTimer.mjTIMER_STEP, "position_kinematics": mujoco.mjtTimer.mjTIMER_POS_KINEMATICS,
          "position_inertia": mujoco.mjtTimer.mjTIMER_POS_INERTIA, "collision": mujoco.mjtTimer.mjTIMER_POS_COLLISION,
          "collision_broad": mujoco.mjtTimer.mjTIMER_COL_BROAD, "collision_narrow": mujoco.mjtTimer.mjTIMER_COL_NARROW,
          "make_constraint": mujoco.mjtTimer.mjTIMER_POS_MAKE, "project_constraint": mujoco.mjtTimer.mjTIMER_POS_PROJECT,
          "velocity": mujoco.mjtTimer.mjTIMER_VELOCITY, "actuation": mujoco.mjtTimer.mjTIMER_ACTUATION,
          "constraint_solver": mujoco.mjtTimer.mjTIMER_CONSTRAINT, "advance": mujoco.mjtTimer.mjTIMER_ADVANCE}
C_CLOCK = ("#include <time.h>\ndouble exoglove_now(void) { struct timespec t; "
           "clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }\n")


@dataclasses.dataclass(frozen=True)
class Args:
    run_dir: tyro.conf.Positional[Path]
    """Run folder whose policy and task are played."""
    reference: tuple[Path, ...]
    """Reference npz files (the timers use the first)."""
    trials: int = 3
    """Seeded episodes per policy."""
    no_policy: tyro.conf.FlagCreatePairsOff[bool] = False
    """Only action 0 (the feed-forward)."""
    no_contacts: tyro.conf.FlagCreatePairsOff[bool] = False
    """Only the timers (1.)."""
    solver_tolerance: float | None = None
    """``PhysicsConfig.solver_tolerance`` laid over the run's physics."""


def set_clock(folder: Path) -> str:
    """Give MuJoCo's timers a clock (seconds): a compiled C function if ``cc`` exists, else Python's."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler:
        source, library = folder / "clock.c", folder / "libclock.so"
        source.write_text(C_CLOCK)
        subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
        clock = ctypes.CDLL(str(library)).exoglove_now
        clock.restype = ctypes.c_double
        mujoco.set_mjcb_time(clock)
        return "c"
    mujoco.set_mjcb_time(time.perf_counter)
    return "python"


def _episode(env: TrackingEnv, policy, seed: int, per_step) -> None:
    """One episode; ``per_step(env, contact_phase)`` after each control step."""
    observation, _ = env.reset(seed=seed)
    touches = reference_contact_steps(env.reference, env.dt)
    done = False
    while not done:
        k = min(env.step_count, env.schedule.steps - 2)
        contact_phase = bool(touches[k])
        observation, _, terminated, truncated, _ = env.step(policy(observation))
        per_step(env, contact_phase)
        done = terminated or truncated


def profile_timers(env: TrackingEnv, policies: dict, trials: int) -> dict:
    """Seconds per physics step in each stage (all steps, contact phase), solver iterations per step."""
    sums = {phase: Counter() for phase in ("all", "contact_phase")}
    steps, iterations = Counter(), Counter()

    def per_step(env, contact_phase):
        data = env.data
        for phase in ("all", "contact_phase") if contact_phase else ("all",):
            for name, timer in STAGES.items():
                sums[phase][name] += data.timer[timer].duration
            steps[phase] += data.timer[mujoco.mjtTimer.mjTIMER_STEP].number
            iterations[phase] += int(data.solver_niter[0])
        for timer in range(mujoco.mjtTimer.mjNTIMER):
            data.timer[timer].duration, data.timer[timer].number = 0.0, 0

    for name, policy in policies.items():
        for seed in range(trials):
            _episode(env, policy, seed, per_step)
    result = {}
    for phase, total in sums.items():
        per_step_s = {name: total[name] / steps[phase] for name in STAGES}
        result[phase] = {"physics_steps": steps[phase], "us_per_step": {k: 1e6 * v for k, v in per_step_s.items()},
                         "share_of_step": {k: v / per_step_s["step"] for k, v in per_step_s.items()},
                         # solver_niter is the last substep's; sampled once per control step
                         "solver_iterations_last_substep_mean": iterations[phase] * env.config.action.frame_skip / steps[phase]}
    return result


def contact_pairs(envs: list[TrackingEnv], policies: dict, trials: int, object_name: str) -> dict:
    """Per geom pair, substeps with a contact within the margin and with one at distance <= 0, over
    ``envs`` (``policies`` other than ``zero_action`` only on those of ``object_name``)."""
    near, touching = Counter(), Counter()
    substeps = [0]

    def record(model, data):
        substeps[0] += 1
        for contact in data.contact[:data.ncon]:
            pair = (min(contact.geom1, contact.geom2), max(contact.geom1, contact.geom2))
            near[pair] += 1
            touching[pair] += contact.dist <= 0

    mujoco.set_mjcb_control(record)
    try:
        for env in envs:
            for name, policy in policies.items():
                if name == "zero_action" or env.reference.object_name == object_name:
                    for seed in range(trials):
                        _episode(env, zero_action(env) if name == "zero_action" else policy, seed, lambda *_: None)
    finally:
        mujoco.set_mjcb_control(None)
    model = envs[0].model
    name = lambda g: model.geom(g).name or f"geom {g}"  # noqa: E731
    return {"substeps": substeps[0],
            "pairs": {f"{name(a)} / {name(b)}": {"near": near[(a, b)], "touching": int(touching[(a, b)])}
                      for a, b in sorted(near)}, "ids": sorted(near)}


def excluded_bodies(signature: int) -> tuple[int, int]:
    """The (lower, higher) body ids of an ``exclude_signature`` (body1 << 16 | body2)."""
    a, b = int(signature) >> 16, int(signature) & 0xFFFF
    return min(a, b), max(a, b)


def hand_self_pairs(model: mujoco.MjModel) -> list[tuple[int, int]]:
    """Geom pairs of the hand that MuJoCo may collide: both colliding, bitmasks compatible, different
    bodies that are neither parent and child (filterparent) nor excluded."""
    geoms = hand_geoms(model)
    excluded = {excluded_bodies(signature) for signature in model.exclude_signature}
    pairs = []
    for i, a in enumerate(geoms):
        for b in geoms[i + 1:]:
            ba, bb = int(model.geom_bodyid[a]), int(model.geom_bodyid[b])
            compatible = (model.geom_contype[a] & model.geom_conaffinity[b]) or (model.geom_contype[b] & model.geom_conaffinity[a])
            related = ba == bb or model.body_parentid[ba] == bb or model.body_parentid[bb] == ba
            if compatible and not related and (min(ba, bb), max(ba, bb)) not in excluded:
                pairs.append((int(a), int(b)))
    return pairs


def main(args: Args) -> None:
    tracking = RunFolder(args.run_dir).load_config().tracking
    physics = tracking.scene.physics if args.solver_tolerance is None else \
        dataclasses.replace(tracking.scene.physics, solver_tolerance=args.solver_tolerance)
    tracking = tracking.with_fields(physics=physics)
    references = [ReferenceMotion.load(path) for path in args.reference]
    env = TrackingEnv(references[0], evaluation_config(tracking))
    policies = {"zero_action": zero_action(env)}
    if not args.no_policy:
        policies["policy"] = load_run_policy(args.run_dir)[0]
    with tempfile.TemporaryDirectory() as folder:
        clock = set_clock(Path(folder))
        timers = profile_timers(env, policies, args.trials)
    mujoco.set_mjcb_time(None)
    if args.no_contacts:
        print(json.dumps({"run": str(args.run_dir), "references": [str(p) for p in args.reference[:1]],
                          "trials": args.trials, "policies": list(policies), "clock": clock,
                          "physics": dataclasses.asdict(physics), "timers": timers, **machine()}))
        return
    envs = [env] + [TrackingEnv(reference, evaluation_config(tracking)) for reference in references[1:]]
    for other in envs[1:]:  # the object is attached last: the hand's geoms have the same ids in every scene
        assert np.array_equal(hand_geoms(other.model), hand_geoms(env.model))
    contacts = contact_pairs(envs, policies, args.trials, references[0].object_name)
    model = env.model
    candidates = hand_self_pairs(model)
    seen = {tuple(p) for p in contacts.pop("ids")}
    body = lambda g: model.body(model.geom_bodyid[g]).name  # noqa: E731
    bodies = lambda pairs: {tuple(sorted((body(a), body(b)))) for a, b in pairs}  # noqa: E731
    touched = bodies(p for p in candidates if p in seen)
    print(json.dumps({"run": str(args.run_dir), "references": [str(p) for p in args.reference], "trials": args.trials,
                      "policies": list(policies), "clock": clock, "physics": dataclasses.asdict(physics), "timers": timers, "contacts": contacts,
                      "hand_self_pairs": len(candidates), "hand_self_pairs_in_contact": sum(p in seen for p in candidates),
                      # body pairs none of whose geom pairs came within the margin: excluding them changes nothing here
                      "hand_self_pairs_never_in_contact_bodies": sorted(bodies(candidates) - touched),
                      "hand_self_pairs_in_contact_bodies": sorted(touched),
                      **machine()}))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
