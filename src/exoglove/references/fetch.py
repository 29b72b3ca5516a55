"""``exoglove data fetch``: download a dataset by pinned URL and verify every file's SHA-256."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import urllib.request
from importlib import resources
from pathlib import Path

from tqdm import tqdm

from exoglove.errors import UserError

DATASETS = ("dexycb-subject01",)


class FetchError(UserError):
    """A download that failed or did not match its pinned checksum."""


def manifest(dataset: str) -> dict:
    """The pinned manifest of ``dataset``: base URL, licence and SHA-256 of every file."""
    if dataset not in DATASETS:
        raise FetchError(f"unknown dataset {dataset!r}; valid datasets are: {', '.join(DATASETS)}")
    return json.loads(resources.files("exoglove.data").joinpath(f"{dataset}.json").read_text())


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _download(url: str, target: Path, expected_sha256: str, timeout_s: float) -> None:
    with tempfile.NamedTemporaryFile(dir=target.parent, suffix=".part", delete=False) as tmp:
        try:
            with urllib.request.urlopen(url, timeout=timeout_s) as response:
                for block in iter(lambda: response.read(1 << 16), b""):
                    tmp.write(block)
        except OSError as error:
            os.unlink(tmp.name)
            raise FetchError(f"downloading {url} failed: {error}") from None
    actual = sha256_of(Path(tmp.name))
    if actual != expected_sha256:
        os.unlink(tmp.name)
        raise FetchError(f"{url}: SHA-256 {actual} does not match the pinned {expected_sha256}")
    os.replace(tmp.name, target)


def fetch(dataset: str, out_dir: str | Path, base_url: str | None = None,
          timeout_s: float = 60.0, progress: bool = True) -> list[Path]:
    """Download every file of ``dataset`` into ``out_dir`` (files already there and valid are kept).

    Each file is written under a temporary name and moved into place only once its checksum matches.
    """
    pinned = manifest(dataset)
    base = base_url or pinned["base_url"]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, expected in tqdm(sorted(pinned["sha256"].items()), desc=f"fetch {dataset}",
                               unit="file", disable=not progress):
        target = out_dir / name
        if not (target.is_file() and sha256_of(target) == expected):
            _download(base.rstrip("/") + "/" + name, target, expected, timeout_s)
        paths.append(target)
    return paths


def verify(dataset: str, folder: str | Path) -> list[Path]:
    """Check that ``folder`` holds every file of ``dataset`` with its pinned checksum."""
    folder = Path(folder)
    paths = []
    for name, expected in sorted(manifest(dataset)["sha256"].items()):
        path = folder / name
        if not path.is_file():
            raise FetchError(f"{path}: missing (dataset {dataset} has {len(manifest(dataset)['sha256'])} files)")
        if (actual := sha256_of(path)) != expected:
            raise FetchError(f"{path}: SHA-256 {actual} does not match the pinned {expected}")
        paths.append(path)
    return paths
