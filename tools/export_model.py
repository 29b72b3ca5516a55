"""Copy a trained run folder into ``models/`` (small, committed): its final policy with its
normalisation, config, metadata, learning curve and evaluation files — not its checkpoints (``--resume`` continues from
``final/``) — and the exact reference files it was trained on, into its own ``references/`` with their
licence notice. Paths in the config become relative to the repository root and name those copies, so the folder
works on another machine with nothing imported (see models/README.md).

    .venv/bin/python tools/export_model.py RUN models/manipulation/004_sugar_box/004_sugar_box-20200709_142517 \\
        [--init-from models/prior] [--hand-run models/manipulation/004_sugar_box/004_sugar_box-20200709_142517]
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from pathlib import Path

import tyro

from exoglove.files import read_json, write_json

ROOT = Path(__file__).resolve().parents[1]
#: The licence notice beside a model's DexYCB-derived references.
NOTICE = """# The reference this model was trained and evaluated on

Derived from DexYCB (Chao et al., CVPR 2021) through the ViViDex trajectory files (Chen et al., 2024):
**CC BY-NC 4.0** — non-commercial use only; cite DexYCB and ViViDex. The file is this project's reference
format (`exoglove reference show FILE`); its `provenance_json` names the source sequence and the grasp
settings it was built with. It is committed so that the model reproduces on any machine: the grasp solve
that made it gives other grasps on other CPUs.
"""


#: The evaluation files a run may hold (``exoglove evaluate``, ``--conditions``, ``--robustness``), copied when present.
EVALUATIONS = ("evaluation.json", "conditions.json", "condition_series.npz", "robustness.json")


@dataclasses.dataclass(frozen=True)
class Args:
    run: tyro.conf.Positional[Path]
    """Trained run folder."""
    destination: tyro.conf.Positional[Path]
    """Folder under ``models/`` to write (replaced)."""
    init_from: str | None = None
    """The config's ``init_from`` (default: the run's, made relative to the repository root)."""
    hand_run: str | None = None
    """The config's ``hand_run`` (default: the run's, made relative to the repository root)."""


def _relative(path: str) -> str:
    return os.path.relpath(Path(path).resolve(), ROOT)


def export(run: Path, destination: Path, init_from: str | None, hand_run: str | None) -> Path:
    """Copy ``run`` to ``destination`` (replacing it) and return it."""
    config = read_json(run / "config.json")
    sources = [Path(p) if Path(p).is_absolute() else ROOT / p for p in config["references"]]
    config["references"] = [_relative(destination / "references" / p.name) for p in sources]
    variants = [Path(p) if Path(p).is_absolute() else ROOT / p for p in config.get("variant_references", [])]
    config["variant_references"] = [_relative(destination / "references" / "variants" / p.name) for p in variants]
    config["init_from"] = init_from if init_from is not None else (config["init_from"] and _relative(config["init_from"]))
    config["hand_run"] = hand_run if hand_run is not None else (config["hand_run"] and _relative(config["hand_run"]))
    staging = destination.with_name(destination.name + ".part")
    shutil.rmtree(staging, ignore_errors=True)
    (staging / "final").mkdir(parents=True)
    for name in ("final/model.zip", "final/vecnormalize.pkl", "metadata.json", "learning_curve.csv"):
        shutil.copy2(run / name, staging / name)
    for name in EVALUATIONS:
        if (run / name).is_file():
            shutil.copy2(run / name, staging / name)
    (staging / "references").mkdir()
    if variants:
        (staging / "references" / "variants").mkdir()
    for source in variants:
        shutil.copy2(source, staging / "references" / "variants" / source.name)
    for source in sources:
        shutil.copy2(source, staging / "references" / source.name)
    (staging / "references" / "NOTICE.md").write_text(NOTICE)
    write_json(staging / "config.json", config)
    shutil.rmtree(destination, ignore_errors=True)
    staging.replace(destination)
    return destination


def main(args: Args) -> None:
    print(export(args.run, args.destination, args.init_from, args.hand_run))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
