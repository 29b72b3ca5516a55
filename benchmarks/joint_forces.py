"""What moves one joint under the CMC oracle: per control step its angle beside the reference's and
the generalised forces on it (muscles, passive, constraint = contacts and limits, bias = gravity and
Coriolis), with the hand's contacts against the table — on the residual policies' scene (positioner
mount, grip contacts), optionally with ideal torque on some joint groups (as ``muscle_levels.py``).

    .venv/bin/python benchmarks/joint_forces.py REFERENCE.npz [--joint pro_sup] [--ideal thumb index ...]
        [--every 3]

Prints the oracle's success and lift-phase success, then one Markdown row per ``--every`` control steps.
"""

import argparse

import mujoco

from exoglove.envs.oracles import cmc
from exoglove.envs.tracking import TrackingConfig
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.table import table_top_geom


def table_contacts(model: mujoco.MjModel, data: mujoco.MjData, table: int) -> list[str]:
    """Names of the bodies touching the table geom, with their penetration (mm)."""
    touching = []
    for contact in data.contact[:data.ncon]:
        if table in (contact.geom1, contact.geom2):
            other = contact.geom2 if contact.geom1 == table else contact.geom1
            touching.append(f"{model.body(model.geom_bodyid[other]).name or 'object'} {1000 * contact.dist:.1f}")
    return touching


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("reference")
    parser.add_argument("--joint", default="pro_sup")
    parser.add_argument("--ideal", nargs="*", default=[])
    parser.add_argument("--every", type=int, default=3)
    args = parser.parse_args()
    reference = ReferenceMotion.load(args.reference)
    rows = []

    def observe(model, data, step, target):
        if step % args.every:
            return
        dof = model.jnt_dofadr[model.joint(args.joint).id]
        qpos = model.jnt_qposadr[model.joint(args.joint).id]
        forces = (data.qfrc_actuator[dof], data.qfrc_passive[dof], data.qfrc_constraint[dof], data.qfrc_bias[dof])
        contacts = ", ".join(table_contacts(model, data, table_top_geom(model))[:4])
        rows.append(f"| {step} | {data.qpos[qpos]:.3f} | {target[qpos]:.3f} | " + " | ".join(f"{f:.2f}" for f in forces)
                    + f" | {contacts} |")

    result = cmc(reference, task=TrackingConfig(mount="positioner", contact="grip"), ideal_joint_groups=args.ideal,
                 observe=observe)
    print(f"success {100 * result['success_rate']:.1f}%, lift-phase {100 * (result['lift_success_rate'] or 0):.1f}%; "
          f"ideal torque on: {' + '.join(args.ideal) or 'none'}\n")
    print(f"| step | {args.joint} (rad) | reference | muscles (N·m) | passive | constraint | bias | table contacts (mm) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
