"""Import any supported recording: detect its format, retarget, save as a reference npz."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from exoglove.references.importers.dexycb import is_dexycb_sequence, load_dexycb
from exoglove.references.importers.myodex import is_myodex_file, load_myodex
from exoglove.references.importers.vividex import is_vividex_file, load_vividex
from exoglove.references.keypoints import TRACKED_KEYPOINTS
from exoglove.references.motion import Demonstration, ReferenceFormatError, ReferenceMotion, is_reference_file
from exoglove.references.grasp import GraspConfig, GraspRefused, make_executable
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
    def executable(self) -> bool | None:
        """Whether the grasp search accepted the grasp (passes every perturbed check); ``None``: not searched."""
        search = self.reference.provenance.get("grasp_search")
        return None if search is None else bool(search["executable"])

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
            "executable": self.executable,
            "grasp_search": _search_summary(self.reference.provenance.get("grasp_search")),
            "path": str(self.path),
        }


def _search_summary(search: dict | None) -> dict | None:
    """The chosen candidate of a grasp search, its settings, margin and time (the candidates' rows are in the file)."""
    if search is None:
        return None
    chosen = search["candidates"][search["chosen"]]
    return {"chosen": search["chosen"], "settings": search["settings"], "margin": chosen["margin"],
            "cmc_lift": chosen["nominal"]["cmc"], "seconds": search["seconds"]}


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
    """A recording that was not imported, and why: an object the simulation has no model for, or a
    recording refused (unreadable, no contact with the object, object never lifted, ...)."""

    source: Path
    reason: str
    object_name: str | None = None
    """The object without a simulation model (``None``: refused for another reason)."""

    @property
    def message(self) -> str:
        """The line a person reads."""
        if self.object_name is not None:
            return f"{self.source}: skipped: no simulation model for {self.object_name}; catalogued: {', '.join(catalogue())}"
        return f"{self.source}: refused: {self.reason}"


def read_recordings(sources: list[str | Path], strict: bool = False) -> tuple[list[tuple[Path, Demonstration | ReferenceMotion, str]], list[Skipped]]:
    """Every recording in ``sources``, read and checked (nothing written); recordings of objects
    without a simulation model and unreadable ones are set aside with their reason (``strict``: the first
    raises, naming its file)."""
    recordings, skipped = [], []
    for source in expand_sources(sources):
        try:
            recordings.append((source, *_read(source)))
        except UnknownObjectError as error:
            skipped.append(Skipped(source, "no simulation model", error.name))
        except UserError as error:
            if strict:
                raise
            skipped.append(Skipped(source, _reason(source, error)))
    return recordings, skipped


def _reason(source: Path, error: UserError) -> str:
    """The error's message without the file name it starts with (the refusal line names the file)."""
    text = str(error)
    for prefix in (f"{source}: ", f"{source.name}: "):
        if text.startswith(prefix):
            return text[len(prefix):]
    return text


GraspStage = Callable[[ReferenceMotion], ReferenceMotion]
"""Makes a retargeted reference executable (the settings given, or searched: ``exoglove.envs.grasp_search``)."""


def import_references(sources: list[str | Path], out_dir: str | Path, progress: bool = True,
                      config: RetargetConfig = RetargetConfig(), strict: bool = False,
                      grasp: GraspStage | None = None) -> tuple[list[ImportResult], list[Skipped]]:
    """Import every recording in ``sources`` into ``out_dir/<name>.npz``; recordings of objects
    without a simulation model are skipped, and a recording whose grasp cannot be built (no contact with
    the object, the object never lifted, ...) is refused with its reason (both returned; with ``strict``
    a skipped recording is refused before anything is written, and a refused grasp raises). With
    ``grasp``, each retargeted reference is made executable by it; every result carries its hand–object
    penetration."""
    recordings, skipped = read_recordings(sources, strict)
    if strict and skipped:
        raise UserError(f"{skipped[0].message} (--strict: a skipped recording is an error; nothing was written)")
    retargeter = Retargeter(config)
    results = []
    for source, recording, source_format in tqdm(recordings, desc="import", unit="motion", disable=not progress or not recordings):
        reference = recording if isinstance(recording, ReferenceMotion) else retargeter.retarget(recording)
        if grasp is not None:
            try:
                reference = grasp(reference)
            except GraspRefused as error:
                reason = str(error).removeprefix(f"{reference.name}: ")
                if strict:
                    raise UserError(f"{source}: refused: {reason} (--strict; {len(results)} written before it)") from None
                skipped.append(Skipped(source, reason))
                continue
        path = reference.save(Path(out_dir) / f"{reference.name}.npz")
        results.append(ImportResult(reference, source_format, path, measure_penetration(reference)))
    return results, skipped


def settings_stage(base: GraspConfig, settings: GraspSettings | None = None) -> GraspStage:
    """The grasp stage with fixed settings: ``base``, with each reference's own from ``settings`` laid over it."""
    return lambda reference: make_executable(reference, settings.config(reference.name, base) if settings else base)


def reference_files(sources: tuple[str | Path, ...], import_to: Path | None = None) -> tuple[str, ...]:
    """The reference files of ``sources``. With ``import_to``, recordings in any importable format
    (DexYCB, ViViDex, MyoDex) are accepted too: they are imported there first, as ``reference import``
    does (everything is read and checked before anything is written)."""
    paths = expand_sources(list(sources))
    if not paths:
        raise UserError(f"no reference files in {', '.join(map(str, sources))}")
    recordings = [p for p in paths if not is_reference_file(p)]
    if recordings and import_to is None:
        raise UserError(f"{recordings[0]}: not an exoglove reference; import it first (exoglove reference import)")
    imported = {}
    if recordings:
        results, _ = import_references(recordings, import_to, progress=False, strict=True)
        imported = dict(zip(recordings, (r.path for r in results)))
    return tuple(str(Path(imported.get(p, p)).resolve()) for p in paths)


def import_summary(results: list[ImportResult], skipped: list[Skipped]) -> str:
    """``N imported, M executable, K refused: ...`` (executable: the grasp search accepted the grasp)."""
    executable = sum(result.executable is True for result in results)
    refused = [s for s in skipped if s.object_name is None]
    line = f"{len(results)} imported, {executable} executable, {len(refused)} refused"
    if refused:
        line += ": " + "; ".join(f"{s.source.name} ({s.reason})" for s in refused)
    others = len(skipped) - len(refused)
    return line + (f"; {others} skipped (no simulation model)" if others else "")
