"""Which joints' muscles fail a carry: the CMC oracle with the muscles of some joint groups replaced
by ideal torque (``exoglove.envs.oracles.cmc(..., ideal_joint_groups=...)``), every subset of the
given groups, on the positioner mount with grip contacts (the residual policies' scene).

    .venv/bin/python benchmarks/muscle_levels.py REFERENCE.npz [--groups pro_sup wrist thumb index middle]
        [--finger-kp 10 --finger-kd 0.04 --squeeze-rad 0.05]   (defaults: the residual task's feed-forward)
        [--mount-reach actuators]   (for references imported with it, e.g. the checked set)

Prints one Markdown row per subset: the ideal groups, success and lift-phase success (%).
"""

import argparse
import dataclasses
import itertools
import typing

from exoglove.envs.oracles import cmc
from exoglove.envs.tracking import TrackingConfig
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.scene import MountReach


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("reference")
    parser.add_argument("--groups", nargs="+", default=["pro_sup", "wrist", "thumb", "index", "middle"])
    base = TrackingConfig(mount="positioner", contact="grip")
    parser.add_argument("--finger-kp", type=float, default=base.feedforward_cmc.finger_kp)
    parser.add_argument("--finger-kd", type=float, default=base.feedforward_cmc.finger_kd)
    parser.add_argument("--squeeze-rad", type=float, default=base.feedforward_squeeze_rad)
    parser.add_argument("--mount-reach", choices=typing.get_args(MountReach), default=base.mount_reach)
    args = parser.parse_args()
    reference = ReferenceMotion.load(args.reference)
    gains = dataclasses.replace(base.feedforward_cmc, finger_kp=args.finger_kp, finger_kd=args.finger_kd)
    task = dataclasses.replace(base, feedforward_cmc=gains, feedforward_squeeze_rad=args.squeeze_rad, mount_reach=args.mount_reach)
    print("| ideal torque on | success | lift-phase |\n| --- | --- | --- |")
    for size in range(len(args.groups) + 1):
        for groups in itertools.combinations(args.groups, size):
            result = cmc(reference, task=task, ideal_joint_groups=groups)
            lift = result["lift_success_rate"]
            print(f"| {' + '.join(groups) or 'none (muscles everywhere)'} | {100 * result['success_rate']:.1f} | "
                  f"{'n/a' if lift is None else f'{100 * lift:.1f}'} |", flush=True)


if __name__ == "__main__":
    main()
