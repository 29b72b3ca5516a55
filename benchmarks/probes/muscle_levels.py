"""Which joints' muscles fail a carry: the CMC oracle with the muscles of some joint groups replaced
by ideal torque (``exoglove.envs.oracles.cmc(..., ideal_joint_groups=...)``), every subset of the
given groups, on the positioner mount with grip contacts (the residual policies' scene).

    .venv/bin/python benchmarks/probes/muscle_levels.py REFERENCE.npz [--groups pro_sup wrist thumb index middle]
        [--finger-kp 10 --finger-kd 0.04 --squeeze-rad 0.05]   (defaults: the residual task's feed-forward)
        [--mount-reach actuators]   (for references imported with it, e.g. the checked set)

Prints one Markdown row per subset: the ideal groups, success and lift-phase success (%).

Found (session 5, docs/journal.md "Which muscles fail: the levels oracle"): on the chef can 141754 the muscles
fail at four levels at once (only pro_sup + wrist + thumb + index ideal carries, 1 of 128 subsets); on the sugar
box 142553 even ideal torque on every joint carries only 29% of the lift phase; on the demo's synthetic tomato
power grasp the thumb is the missing level (ideal thumb alone 42% lift, thumb + one finger 100%); tomato 142853
is carried by the muscles with the feed-forward's gains (100%), but with the torque-PD oracle's gains drops the
can in 38% of its lift phase.
"""

import dataclasses
import itertools
from pathlib import Path

import tyro

from exoglove.envs.oracles import cmc
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.scene import MountReach
from exoglove.tasks.config import TrackingConfig

#: The residual policies' scene, whose feed-forward gives the defaults.
BASE = TrackingConfig().with_fields(mount="positioner", contact="grip")


@dataclasses.dataclass(frozen=True)
class Args:
    reference: tyro.conf.Positional[Path]
    """Reference npz file."""
    groups: tuple[str, ...] = ("pro_sup", "wrist", "thumb", "index", "middle")
    """Joint groups whose every subset is given ideal torque."""
    finger_kp: float = BASE.action.feedforward_cmc.finger_kp
    """CMC's finger PD stiffness."""
    finger_kd: float = BASE.action.feedforward_cmc.finger_kd
    """CMC's finger PD damping."""
    squeeze_rad: float = BASE.action.feedforward_squeeze_rad
    """The feed-forward's squeeze (rad)."""
    mount_reach: MountReach = BASE.scene.mount_reach
    """TrackingConfig.mount_reach (the reference's import setting)."""


def main(args: Args) -> None:
    reference = ReferenceMotion.load(args.reference)
    gains = dataclasses.replace(BASE.action.feedforward_cmc, finger_kp=args.finger_kp, finger_kd=args.finger_kd)
    task = BASE.with_fields(feedforward_cmc=gains, feedforward_squeeze_rad=args.squeeze_rad, mount_reach=args.mount_reach)
    print("| ideal torque on | success | lift-phase |\n| --- | --- | --- |")
    for size in range(len(args.groups) + 1):
        for groups in itertools.combinations(args.groups, size):
            result = cmc(reference, task=task, ideal_joint_groups=groups)
            lift = result["lift_success_rate"]
            print(f"| {' + '.join(groups) or 'none (muscles everywhere)'} | {100 * result['success_rate']:.1f} | "
                  f"{'n/a' if lift is None else f'{100 * lift:.1f}'} |", flush=True)


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
