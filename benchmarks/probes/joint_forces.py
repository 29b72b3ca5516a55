"""What moves one joint under the CMC oracle: per control step its angle beside the reference's and
the generalised forces on it (muscles, passive, constraint = contacts and limits, bias = gravity and
Coriolis), with the hand's contacts against the table — on the residual policies' scene (positioner
mount, grip contacts), optionally with ideal torque on some joint groups (as ``muscle_levels.py``).

    .venv/bin/python benchmarks/probes/joint_forces.py REFERENCE.npz [--joint pro_sup] [--ideal thumb index ...]
        [--every 3]

Prints the oracle's success and lift-phase success, then one Markdown row per ``--every`` control steps.

Found (session 6, docs/journal.md "The chef can's forearm runaway is the table"): on the chef can 141754
(ideal fingers, muscle forearm and wrist) the index-to-little segments are in the table (up to 24 mm deep)
from the first control steps, and the contact pushes the forearm into supination (constraint force +5 to
+12 N·m) against the pronators at their limit (muscles −3 to −11 N·m); pro_sup comes back to its reference
only once the hand leaves the table (step ≈ 70), with the grasp lost.
"""

import dataclasses
from pathlib import Path

import mujoco
import tyro

from exoglove.envs.oracles import cmc
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.table import table_top_geom
from exoglove.tasks.config import TrackingConfig


@dataclasses.dataclass(frozen=True)
class Args:
    reference: tyro.conf.Positional[Path]
    """Reference npz file."""
    joint: str = "pro_sup"
    """The joint whose forces are printed."""
    ideal: tuple[str, ...] = ()
    """Joint groups given ideal torque instead of their muscles."""
    every: int = 3
    """Print every this many control steps."""


def table_contacts(model: mujoco.MjModel, data: mujoco.MjData, table: int) -> list[str]:
    """Names of the bodies touching the table geom, with their penetration (mm)."""
    touching = []
    for contact in data.contact[:data.ncon]:
        if table in (contact.geom1, contact.geom2):
            other = contact.geom2 if contact.geom1 == table else contact.geom1
            touching.append(f"{model.body(model.geom_bodyid[other]).name or 'object'} {1000 * contact.dist:.1f}")
    return touching


def main(args: Args) -> None:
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

    result = cmc(reference, task=TrackingConfig().with_fields(mount="positioner", contact="grip"), ideal_joint_groups=args.ideal,
                 observe=observe)
    print(f"success {100 * result['success_rate']:.1f}%, lift-phase {100 * (result['lift_success_rate'] or 0):.1f}%; "
          f"ideal torque on: {' + '.join(args.ideal) or 'none'}\n")
    print(f"| step | {args.joint} (rad) | reference | muscles (N·m) | passive | constraint | bias | table contacts (mm) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
