"""The oracles of references built with and without the synthesised reach, side by side: penetration, kinematic
replay, torque PD and computed muscle control (the residual task's action 0) from the first frame, lift-phase
success (2.5 cm), nominal and with the object's mass and the friction ±20%.

    .venv/bin/python benchmarks/probes/reach_check.py FOLDER_A FOLDER_B [--perturbed]

Each folder holds reference npz files of the same sequences (e.g. ``exoglove reference import … --reach recorded``
and ``--reach synthesized`` with the same ``--grasp-settings``). Prints a Markdown row per sequence and the count
with CMC lift ≥ 50%.
"""

import dataclasses
from pathlib import Path

import numpy as np
import tyro

from exoglove.envs.grasp_search import method_task
from exoglove.envs.oracles import cmc, replay, torque_pd
from exoglove.envs.perturbations import perturbed_model
from exoglove.references.motion import ReferenceMotion
from exoglove.references.penetration import measure_penetration


@dataclasses.dataclass(frozen=True)
class Args:
    folders: tyro.conf.Positional[tuple[Path, ...]]
    perturbed: bool = False
    """Also CMC's lift phase with the object's mass and the friction ±20% (the worst of the four)."""


def lift(result: dict) -> float:
    return 0.0 if result["lift_success_rate"] is None else 100 * result["lift_success_rate"]


def row(path: Path, perturbed: bool) -> tuple[str, float]:
    reference = ReferenceMotion.load(path)
    task = method_task(reference.provenance.get("executable_grasp", {}).get("mount_reach", "actuators"))
    muscle = cmc(reference, task=task)
    cells = [f"{1000 * measure_penetration(reference).max_m:.1f}", f"{lift(replay(reference, task)):.0f}",
             f"{lift(torque_pd(reference, config=task)):.0f}", f"{100 * muscle['success_rate']:.0f} / {lift(muscle):.0f}"]
    if perturbed:
        worst = min(lift(cmc(reference, task=task, model=perturbed_model(reference.object_name, task, m, f)))
                    for m, f in ((0.8, 1), (1.2, 1), (1, 0.8), (1, 1.2)))
        cells.append(f"{worst:.0f}")
    return " | ".join(cells), lift(muscle)


def main(args: Args) -> None:
    names = sorted({p.name for p in args.folders[0].glob("*.npz")})
    columns = "penetration mm | replay lift | torque PD lift | CMC success / lift" + (" | CMC lift, worst of mass/friction ±20%" if args.perturbed else "")
    print("| sequence | " + " | ".join(f"{folder.parent.name}: {columns}" for folder in args.folders) + " |")
    counts = np.zeros(len(args.folders), int)
    for name in names:
        cells = []
        for i, folder in enumerate(args.folders):
            text, muscle = row(folder / name, args.perturbed)
            counts[i] += muscle >= 50
            cells.append(text)
        print(f"| {Path(name).stem} | " + " | ".join(cells) + " |", flush=True)
    print("CMC lift phase ≥ 50%: " + ", ".join(f"{folder.parent.name} {c} of {len(names)}" for folder, c in zip(args.folders, counts)))


if __name__ == "__main__":
    main(tyro.cli(Args))
