"""Physics cost of each ``PhysicsConfig`` option beside the default, interleaved in one process.

    .venv/bin/python benchmarks/speed/bench_physics_options.py models/manipulation/004_sugar_box/004_sugar_box-20200709_142517 \
        --reference runs/refs-exec/005_tomato_soup_can-20200709_142853.npz [--rounds 5] [--trials 3] \
        [--exclude-pairs profile.json]

For each variant (default; ``solver_tolerance`` 1e-6; 1e-5; the hand's body pairs that never came into
contact in the executable grasps excluded: ``hand_self_pairs_never_in_contact_bodies`` of a
``profile_physics.py`` output given as ``--exclude-pairs``, MuJoCo ``<exclude>`` elements), every round:
- **grasp task**: the run's policy and action 0 (its feed-forward), ``--trials`` episodes each, on the run's
  task and reference; physics µs per ``mj_step`` from MuJoCo's step timer (a C clock, see
  ``profile_physics.py``), so the policy, the feed-forward's solve and the task logic are not counted;
- **bench task**: ``exoglove bench train``'s raw physics (behaviour prior, synthetic tomato can, its
  default scene: actuated mount, myodm contacts), env steps/s on one core.
Rounds alternate the variants (machines are noisy); medians, and each variant's speed over the default's.
"""

from __future__ import annotations

import dataclasses
import json
import statistics
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import tyro

from exoglove.envs.speed import machine, raw_physics_rate, task_episodes
from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import evaluation_config, run_trial, zero_action
from exoglove.references.motion import ReferenceMotion
from exoglove.references.synthetic import synthesize
from exoglove.sim.scene import PhysicsConfig, build_scene_spec
from exoglove.tasks.config import prior_config
from exoglove.training.policies import load_run_policy
from exoglove.training.runs import RunFolder

VARIANTS = {"default": PhysicsConfig(), "solver_tolerance_1e-6": PhysicsConfig(solver_tolerance=1e-6),
            "solver_tolerance_1e-5": PhysicsConfig(solver_tolerance=1e-5)}


@dataclasses.dataclass(frozen=True)
class Args:
    run_dir: tyro.conf.Positional[Path]
    """Run folder whose policy and task the grasp task uses."""
    reference: Path
    """Reference npz file of the grasp task."""
    rounds: int = 5
    """Rounds alternating the variants (medians over them)."""
    trials: int = 3
    """Grasp-task episodes per policy per round."""
    raw_steps: int = 600
    """Control steps of the bench task's raw physics."""
    exclude_pairs: Path | None = None
    """profile_physics.py output (its last line)."""


def grasp_step_us(env: TrackingEnv, policies: list, trials: int) -> float:
    """Mean µs per ``mj_step`` over ``trials`` episodes of each policy (MuJoCo's step timer)."""
    timer = env.data.timer[mujoco.mjtTimer.mjTIMER_STEP]
    duration, number = 0.0, 0
    for policy in policies:
        for seed in range(trials):
            env.reset(seed=seed)  # mj_resetData clears the timers
            run_trial(env, policy, seed)
            duration, number = duration + timer.duration, number + timer.number
    return 1e6 * duration / number


def main(args: Args) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from profile_physics import set_clock

    tracking = RunFolder(args.run_dir).load_config().tracking
    reference, synthetic = ReferenceMotion.load(args.reference), synthesize("005_tomato_soup_can")
    policy = load_run_policy(args.run_dir)[0]
    grasp = {name: TrackingEnv(reference, evaluation_config(tracking.with_fields(physics=physics)))
             for name, physics in VARIANTS.items()}
    bench = {name: TrackingEnv(synthetic, prior_config(physics=physics)) for name, physics in VARIANTS.items()}
    if args.exclude_pairs:
        pairs = json.loads(args.exclude_pairs.read_text().splitlines()[-1])["hand_self_pairs_never_in_contact_bodies"]
        for envs, task, motion in ((grasp, evaluation_config(tracking), reference), (bench, prior_config(), synthetic)):
            spec = build_scene_spec(motion.object_name, mount=task.scene.mount, contact=task.scene.contact, collision=task.scene.collision)
            for body1, body2 in pairs:
                spec.add_exclude(bodyname1=body1, bodyname2=body2)
            envs["exclude_never_in_contact"] = TrackingEnv(motion, task, model=spec.compile())
    actions = np.random.default_rng(0).uniform(-1, 1, (args.raw_steps, 45)).astype(np.float32)
    samples = {name: {"grasp_step_us": [], "bench_raw_env_steps_per_s": []} for name in grasp}
    with tempfile.TemporaryDirectory() as folder:
        clock = set_clock(Path(folder))
        episodes = {name: task_episodes(env, actions) for name, env in bench.items()}
        raw_physics_rate(bench["default"], episodes["default"])  # warm-up
        for _ in range(args.rounds):
            for name, env in grasp.items():
                samples[name]["grasp_step_us"].append(grasp_step_us(env, [policy, zero_action(env)], args.trials))
                samples[name]["bench_raw_env_steps_per_s"].append(raw_physics_rate(bench[name], episodes[name]))
    mujoco.set_mjcb_time(None)
    median = {name: {k: statistics.median(v) for k, v in s.items()} for name, s in samples.items()}
    base = median["default"]
    speed = {name: {"grasp_physics": base["grasp_step_us"] / m["grasp_step_us"],
                    "bench_raw": m["bench_raw_env_steps_per_s"] / base["bench_raw_env_steps_per_s"]}
             for name, m in median.items()}
    print(json.dumps({"median": median, "speed_over_default": speed, "samples": samples, "clock": clock,
                      "rounds": args.rounds, "trials": args.trials, "run": str(args.run_dir),
                      "reference": str(args.reference), **machine()}))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
