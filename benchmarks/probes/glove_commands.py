"""Can the glove give the lift back at all? Fixed cable commands on a glove run's assisted setup (the
sarcopenic hand, its frozen hand policy), before any learning: feasibility before learning, for the glove.

    .venv/bin/python benchmarks/probes/glove_commands.py GLOVE_RUN [--commands 1,0,0 0,0,1 ...] [--from-steps 0 40]
        [--fingers index middle ring little] [--thumb-force-limit-n 20] [--contraction-force-limit-n 80]
        [--extra-cables thumb_flexion thumb_extension] [--extra-cable-force-limit-n 20] [--trials 3]

Each command (contraction, extension, thumb, then the extra cables', in [0, 1]) is held from reference
step k on (0 before it);
the glove design is the run's with the given fields replaced. Prints one Markdown row per design,
step and command: success and lift-phase success (%) and the mean summed cable force; then the healthy
hand's and the idle glove's rows as the bounds.

Found (sessions 7–8, docs/journal.md "The glove on the sugar box"): on ``models/glove/004_sugar_box/004_sugar_box-20200709_142517``'s
grasp no fixed command gives the lift back — the paper's glove at any constant command ≤ 58.1% / 12.6% lift
(thumb only), the thumb cable at 20 or 40 N or the contraction cable at 80 N ≤ 58.1% / 12.6%, commands from
step 40, 50 or 60 ≤ 57.0% / 10.3%, a four-finger glove ≤ 58.4% / 13.2%.
"""

import dataclasses

import numpy as np
import tyro

from exoglove.envs.glove import GloveEnv
from exoglove.envs.trials import evaluation_config, run_trials, summarize
from exoglove.evaluation.conditions import load_glove_run
from exoglove.sim.glove import glove_actuators
from exoglove.training.policies import load_run_policy


@dataclasses.dataclass(frozen=True)
class Args:
    glove_run: tyro.conf.Positional[str]
    """Glove run folder (its task, design and hand; its glove policy is not used)."""
    commands: tuple[str, ...] = ("1,0,0", "0,0,1", "1,0,1", "0.5,0,0.5", "0.25,0,0.5")
    """Commands, each comma-separated values in [0, 1], one per cable."""
    from_steps: tuple[int, ...] = (0,)
    """Reference steps from which each command is held."""
    fingers: tuple[str, ...] | None = None
    """``GloveConfig.fingers`` (default: the run's)."""
    thumb_force_limit_n: float | None = None
    """``GloveConfig.thumb_force_limit_n`` (default: the run's)."""
    contraction_force_limit_n: float | None = None
    """``GloveConfig.contraction_force_limit_n`` (default: the run's)."""
    extra_cables: tuple[str, ...] | None = None
    """``GloveConfig.extra_cables`` (default: the run's)."""
    extra_cable_force_limit_n: float | None = None
    """``GloveConfig.extra_cable_force_limit_n`` (default: the run's)."""
    trials: int = 3
    """Trials per row."""


def main(args: Args) -> None:
    run = load_glove_run(args.glove_run)  # its glove policy is not used: only its task, design and hand
    config, hand = run.config, load_run_policy(run.config.hand_run)[0]
    changes = {k: v for k, v in (("fingers", tuple(args.fingers) if args.fingers else None),
                                 ("thumb_force_limit_n", args.thumb_force_limit_n),
                                 ("contraction_force_limit_n", args.contraction_force_limit_n),
                                 ("extra_cables", tuple(args.extra_cables) if args.extra_cables else None),
                                 ("extra_cable_force_limit_n", args.extra_cable_force_limit_n)) if v is not None}
    glove = dataclasses.replace(config.glove, **changes)
    env = GloveEnv(run.reference, evaluation_config(config.tracking), hand, config.impairment, glove)
    print(f"glove: {glove}; lift phase from step {int(np.flatnonzero(env.lift_phase)[0])}\n")
    print(f"| from step | command ({', '.join(glove_actuators(glove))}) | success | lift-phase | cable force (N) |\n"
          "| --- | --- | --- | --- | --- |")
    idle = np.zeros(env.action_space.shape, np.float32)
    for start in args.from_steps:
        for text in args.commands:
            command = np.array([float(v) for v in text.split(",")], np.float32)
            s = summarize(run_trials(env, lambda observation: command if env.step_count >= start else idle, args.trials), env.dt)
            print(f"| {start} | {text} | {100 * s['success_rate']['mean']:.1f} | {100 * s['lift_success_rate']['mean']:.1f} | "
                  f"{s['glove_force_n']:.1f} |", flush=True)
    for label, (bound_env, policy) in (("healthy hand", run.setups["healthy"]()), ("idle glove", (env, lambda o: idle))):
        s = summarize(run_trials(bound_env, policy, args.trials))
        print(f"| – | {label} | {100 * s['success_rate']['mean']:.1f} | {100 * s['lift_success_rate']['mean']:.1f} | – |")


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
