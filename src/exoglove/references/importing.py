"""Import any supported recording: detect its format, retarget, save as a reference npz."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from tqdm import tqdm

from exoglove.references.importers.dexycb import is_dexycb_sequence, load_dexycb
from exoglove.references.importers.myodex import is_myodex_file, load_myodex
from exoglove.references.importers.vividex import is_vividex_file, load_vividex
from exoglove.references.keypoints import TRACKED_KEYPOINTS
from exoglove.references.motion import Demonstration, ReferenceFormatError, ReferenceMotion, is_reference_file
from exoglove.references.grasp import GraspConfig, make_executable
from exoglove.references.grasp_config import GraspSettings
from exoglove.references.penetration import MAX_PENETRATION_M, Penetration, measure_penetration
from exoglove.references.retarget import RetargetConfig, Retargeter
from exoglove.errors import UserError
from exoglove.sim.objects import UnknownObjectError, catalogue

FORMATS = ("dexycb-trajectory (ViViDex npz)", "dexycb-raw (sequence folder)", "myodex (npz)",
           "exoglove reference (npz, retargeted again)")


@dataclasses.dataclass(frozen=True)
class ImportResult:
    """One imported reference and how well the MyoHand follows it."""

    reference: ReferenceMotion
    source_format: str
    path: Path
    penetration: Penetration

    @property
    def penetrates(self) -> bool:
        """Whether the hand sits deeper in the object than a checked reference may."""
        return self.penetration.max_m > MAX_PENETRATION_M

    def summary(self) -> dict:
        """The JSON line printed by ``exoglove reference import --json``."""
        error = self.reference.retarget_error_m
        return {
            "name": self.reference.name,
            "object": self.reference.object_name,
            "frames": self.reference.frames,
            "fps": round(self.reference.fps, 6),
            "source": self.source_format,
            "retarget_error_m": {
                "median": float(np.median(error)),
                "p95": float(np.percentile(error, 95)),
                "per_keypoint": {name: float(np.median(error[:, k]))
                                 for k, name in enumerate(TRACKED_KEYPOINTS)},
            },
            "penetration_m": self.penetration.summary(),
            "executable_grasp": "executable_grasp" in self.reference.provenance,
            "path": str(self.path),
        }


def expand_sources(sources: list[str | Path]) -> list[Path]:
    """Files and sequence folders to import: folders of recordings are expanded, sorted."""
    out = []
    for source in map(Path, sources):
        if not source.exists():
            raise ReferenceFormatError(f"{source}: no such file or folder")
        if source.is_dir() and not is_dexycb_sequence(source):
            found = sorted(source.glob("*.npz")) + sorted(p for p in source.iterdir() if is_dexycb_sequence(p))
            if not found:
                raise ReferenceFormatError(f"{source}: holds no recordings ({'; '.join(FORMATS)})")
            out += found
        else:
            out.append(source)
    return out


def _read(source: Path) -> tuple[Demonstration | ReferenceMotion, str]:
    """The recording in ``source`` (a demonstration to retarget, or a MyoDex reference as it is)."""
    if is_dexycb_sequence(source):
        return load_dexycb(source), "dexycb-raw"
    if is_vividex_file(source):
        return load_vividex(source), "dexycb-trajectory"
    if is_myodex_file(source):
        return load_myodex(source), "myodex"
    if is_reference_file(source):
        return ReferenceMotion.load(source).demonstration(), "exoglove-reference"
    raise ReferenceFormatError(f"{source}: format not recognised; supported: {'; '.join(FORMATS)}")


@dataclasses.dataclass(frozen=True)
class Skipped:
    """A recording of an object the simulation has no model for."""

    source: Path
    object_name: str

    @property
    def message(self) -> str:
        """The line a person reads."""
        return (f"{self.source}: skipped: no simulation model for {self.object_name}; "
                f"catalogued: {', '.join(catalogue())}")


def read_recordings(sources: list[str | Path]) -> tuple[list[tuple[Path, Demonstration | ReferenceMotion, str]], list[Skipped]]:
    """Every recording in ``sources``, read and checked (nothing written); recordings of objects
    without a simulation model are set aside, any other problem raises naming its file."""
    recordings, skipped = [], []
    for source in expand_sources(sources):
        try:
            recordings.append((source, *_read(source)))
        except UnknownObjectError as error:
            skipped.append(Skipped(source, error.name))
    return recordings, skipped


def import_references(sources: list[str | Path], out_dir: str | Path, progress: bool = True,
                      config: RetargetConfig = RetargetConfig(), strict: bool = False,
                      grasp: GraspConfig | None = None,
                      grasp_settings: GraspSettings | None = None) -> tuple[list[ImportResult], list[Skipped]]:
    """Import every recording in ``sources`` into ``out_dir/<name>.npz``; recordings of objects
    without a simulation model are skipped (returned), or with ``strict`` refused before anything is
    written. With ``grasp``, each retargeted reference is made executable
    (:mod:`exoglove.references.grasp`), with ``grasp_settings`` by its own settings laid over ``grasp``
    (:meth:`GraspSettings.config`); every result carries its hand–object penetration."""
    recordings, skipped = read_recordings(sources)
    if strict and skipped:
        raise UserError(f"{skipped[0].message} (--strict: a skipped recording is an error; nothing was written)")
    retargeter = Retargeter(config)
    results = []
    for source, recording, source_format in tqdm(recordings, desc="import", unit="motion", disable=not progress):
        reference = recording if isinstance(recording, ReferenceMotion) else retargeter.retarget(recording)
        if grasp is not None:
            reference = make_executable(reference, grasp_settings.config(reference.name, grasp) if grasp_settings else grasp)
        path = reference.save(Path(out_dir) / f"{reference.name}.npz")
        results.append(ImportResult(reference, source_format, path, measure_penetration(reference)))
    return results, skipped
