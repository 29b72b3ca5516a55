"""What would give a weakened hand its lift back? Oracles for the glove stage, before any glove learning.

The sarcopenic hand runs its frozen (healthy-trained) hand policy; sarcopenia halves each muscle's
active force, so at any state the torque it took away equals the weakened muscles' active torque
(their force minus their passive force, through their moment arms). Two oracles, per control step:

- ``restore`` — no oracle but the question before it: the impairment with some muscles (or muscle
  groups, ``exoglove.sim.impairment.MUSCLE_GROUPS``) given back their full strength, or (``--weaken``)
  only those weakened by the impairment's uniform factor (``everything``, as sarcopenia's): whose
  weakness takes the lift;
- ``ideal`` — that deficit applied as joint torque (``qfrc_applied``) on the chosen joints (group names
  of ``exoglove.sim.scene.HAND_JOINT_GROUPS`` or joint names; a trailing ``+``/``-`` keeps only that
  sign of the torque, what one cable could give): which joints' lost torque has to come back;
- ``cables`` — the glove's cable commands in [0, 1] that best reproduce the deficit on the hand's
  joints (bounded least squares, ``scipy.optimize.lsq_linear``, over the cables' moment arms): what
  the glove design could give back if it were commanded perfectly.

    .venv/bin/python benchmarks/probes/glove_oracle.py GLOVE_RUN [--restore wrist thumb] [--weaken OP]
        [--ideal pro_sup wrist thumb ...] [--ideal pro_sup+ cmc_flexion-]
        [--extra-cables thumb_cmc_extension forearm_pronation] [--extra-cable-force-limit-n 20]
        [--match pro_sup wrist thumb] [--cmc-strength scene|healthy] [--trials 3]

Prints Markdown rows: oracle, joints or glove design, success and lift-phase success (%), mean cable
force (N).

Found (session 8, docs/journal.md "The glove on the sugar box"): on ``models/glove-paper-design/004_sugar_box``
the finger flexors are not what the grasp loses (at half strength alone they leave the lift at 100%); the
wrist and thumb groups take it (restoring wrist + thumb: 100% / 100%); the lost torque on the thumb's CMC
flexion joint alone, its extension sign only, gives it back; and a ``thumb_cmc_extension`` cable commanded by
the cables oracle gives 100% / 100% (27 N mean summed pull) where the paper's three cables give 53.7% / 3.4%.

Found (session 17, BENCHMARKS.md): the ideal oracle is exact only when the hand's CMC feed-forward plans with the
healthy muscles (``--cmc-strength healthy``, the glove stage's default since): planning with the weakened ones, CMC
already compensates and the lost torque added on top over-compensates (chef can: 23.3 / 0 against 100 / 100). On the
chef can 141754 it needs the wrist (flexion +, deviation −), the thumb's CMC and the index and middle fingers' every
joint, MCP abduction − included; the cables oracle finds no lift with the paper's three + thumb CMC extension, nor
with the ``wrist_ulnar_flexion`` cable added.
"""

import dataclasses
from typing import Literal

import mujoco
import numpy as np
import tyro
from scipy.optimize import lsq_linear

from exoglove.envs.glove import GloveEnv
from exoglove.envs.oracles import hand_joint_dofs
from exoglove.envs.trials import evaluation_config, run_trials, summarize
from exoglove.evaluation.conditions import load_glove_run
from exoglove.sim.impairment import MUSCLE_GROUPS, Impairment, muscle_factors
from exoglove.sim.moments import actuator_moments
from exoglove.sim.scene import HAND_JOINT_GROUPS
from exoglove.training.policies import load_run_policy


@dataclasses.dataclass(frozen=True)
class Args:
    glove_run: tyro.conf.Positional[str]
    """Glove run folder (its task, impairment, design and hand policy)."""
    restore: tyro.conf.UseAppendAction[tuple[tuple[str, ...], ...]] = ()
    """Muscles or muscle groups at full strength, the rest impaired (repeat for rows)."""
    weaken: tyro.conf.UseAppendAction[tuple[tuple[str, ...], ...]] = ()
    """Muscles or muscle groups weakened by the impairment's factor, the rest healthy (repeat)."""
    ideal: tyro.conf.UseAppendAction[tuple[tuple[str, ...], ...]] = ()
    """Joints given their lost torque (repeat for several rows; empty: none)."""
    extra_cables: tyro.conf.UseAppendAction[tuple[tuple[str, ...], ...]] = ()
    """The cables oracle's designs: extra cables on top of the paper's three (repeat; empty: none)."""
    extra_cable_force_limit_n: float | None = None
    """``GloveConfig.extra_cable_force_limit_n`` of the cables oracle's designs (default: the run's)."""
    match: tuple[str, ...] = tuple(HAND_JOINT_GROUPS)
    """Joint groups whose lost torque the cables oracle reproduces (default: all)."""
    trials: int = 3
    """Trials per row."""
    cmc_strength: Literal["scene", "healthy"] | None = None
    """``CMCConfig.strength`` of the hand's CMC feed-forward (default: the glove run's): plan with the weakened
    muscles or with the healthy ones (the healthy hand's controller, frozen)."""


def removed_torque(env: GloveEnv, factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint torque the impairment removed at the current state: each muscle's active force × (1/factor − 1)
    through its moment arms (the healthy muscle's active force is the weakened one's / factor); and the
    (nu, nv) moment arms of every actuator there."""
    model, data = env.model, env.data
    mujoco.mj_forward(model, data)
    muscles = env.scene_index.muscles
    force = data.actuator_force.copy()
    act = data.act.copy()
    data.act[:] = 0.0
    mujoco.mj_fwdActuation(model, data)
    active = force[muscles] - data.actuator_force[muscles]
    data.act[:] = act
    mujoco.mj_forward(model, data)
    moment = actuator_moments(model, data)
    return moment[muscles].T @ (active * (1.0 / factors - 1.0)), moment


def ideal_joints(model: mujoco.MjModel, tokens: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Degrees of freedom and sign filters (+1, −1, 0: both) of ``--ideal`` tokens (groups or joints,
    optionally suffixed ``+``/``-``)."""
    dofs, signs = [], []
    for token in tokens:
        name, sign = (token[:-1], 1 if token[-1] == "+" else -1) if token[-1] in "+-" else (token, 0)
        joints = HAND_JOINT_GROUPS.get(name, (name,))
        dofs += [model.jnt_dofadr[model.joint(joint).id] for joint in joints]
        signs += [sign] * len(joints)
    return np.array(dofs, dtype=int), np.array(signs)


def ideal_policy(env: GloveEnv, factors: np.ndarray, tokens: list[str]):
    idle = np.zeros(env.action_space.shape, np.float32)
    dofs, signs = ideal_joints(env.model, tokens)

    def policy(observation):
        torque = removed_torque(env, factors)[0][dofs]
        env.data.qfrc_applied[:] = 0.0
        env.data.qfrc_applied[dofs] = np.where(signs == 0, torque, np.where(signs * torque > 0, torque, 0.0))
        return idle
    return policy


def muscles_of(tokens: list[str]) -> tuple[str, ...]:
    """Muscle names of ``--restore``/``--weaken`` tokens (groups or muscles)."""
    return tuple(m for token in tokens for m in MUSCLE_GROUPS.get(token, (token,)))


def cable_policy(env: GloveEnv, factors: np.ndarray, dofs: np.ndarray):
    glove = env.scene_index.glove
    limits = -env.model.actuator_gainprm[glove, 0]  # N per unit command

    def policy(observation):
        deficit, moment = removed_torque(env, factors)
        deficit = deficit[dofs]
        torque_per_command = moment[glove][:, dofs].T * -limits  # a pull u gives moment · (−limit · u)
        # joints no cable reaches only add a constant to the cost, which lsq_linear's relative tolerance
        # then mistakes for convergence: leave them out of the fit
        reached = np.abs(torque_per_command).max(axis=1) > 1e-9
        return lsq_linear(torque_per_command[reached], deficit[reached], bounds=(0.0, 1.0)).x.astype(np.float32)
    return policy


def main(args: Args) -> None:
    run = load_glove_run(args.glove_run)
    config, hand = run.config, load_run_policy(run.config.hand_run)[0]
    task = evaluation_config(config.tracking)
    if args.cmc_strength is not None:
        task = task.with_fields(feedforward_cmc=dataclasses.replace(task.action.feedforward_cmc, strength=args.cmc_strength))
    print("| oracle | muscles / joints / design | success | lift-phase | cable force (N) |\n| --- | --- | --- | --- | --- |")
    factor = config.impairment.everything
    for label, rows, impairment in (("restore", args.restore, lambda ms: Impairment("restore", factor, muscles=tuple((m, 1.0) for m in ms))),
                                    ("weaken", args.weaken, lambda ms: Impairment("weaken", muscles=tuple((m, factor) for m in ms)))):
        for tokens in rows or []:
            env = GloveEnv(run.reference, task, hand, impairment(muscles_of(tokens)), config.glove)
            idle = np.zeros(env.action_space.shape, np.float32)
            s = summarize(run_trials(env, lambda observation: idle, args.trials), env.dt)
            print(f"| {label} | {' + '.join(tokens) or 'none'} | {100 * s['success_rate']['mean']:.1f} | "
                  f"{100 * s['lift_success_rate']['mean']:.1f} | – |", flush=True)
    for groups in args.ideal or []:
        env = GloveEnv(run.reference, task, hand, config.impairment, config.glove)
        factors = muscle_factors(env.model, config.impairment)
        s = summarize(run_trials(env, ideal_policy(env, factors, groups), args.trials), env.dt)
        print(f"| ideal torque | {' + '.join(groups) or 'none'} | {100 * s['success_rate']['mean']:.1f} | "
              f"{100 * s['lift_success_rate']['mean']:.1f} | – |", flush=True)
    for extra in args.extra_cables or []:
        changes = {"extra_cables": tuple(extra)}
        if args.extra_cable_force_limit_n is not None:
            changes["extra_cable_force_limit_n"] = args.extra_cable_force_limit_n
        glove = dataclasses.replace(config.glove, **changes)
        env = GloveEnv(run.reference, task, hand, config.impairment, glove)
        factors = muscle_factors(env.model, config.impairment)
        s = summarize(run_trials(env, cable_policy(env, factors, hand_joint_dofs(env.model, args.match)), args.trials), env.dt)
        print(f"| cables | paper's three{''.join(' + ' + c for c in extra)} | {100 * s['success_rate']['mean']:.1f} | "
              f"{100 * s['lift_success_rate']['mean']:.1f} | {s['glove_force_n']:.1f} |", flush=True)


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
