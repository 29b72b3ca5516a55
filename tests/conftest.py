import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from exoglove.sim.objects import PAPER_OBJECTS  # noqa: E402  (after MUJOCO_GL: mujoco reads it on import)

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "dexycb-subject01"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The DexYCB-derived subject-01 files beside the checkout (present on CI machines)."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"{SHARED_DATA} is absent on this machine: the DexYCB subject-01 files live in "
                    "../shared/data beside the checkout")
    return SHARED_DATA


@pytest.fixture(scope="session")
def paper_sequences(shared_data) -> list[Path]:
    """The 12 subject-01 sequences of the paper's six objects."""
    files = sorted(p for p in shared_data.glob("ycb-*.npz") if p.name.split("-")[1] in PAPER_OBJECTS)
    assert len(files) == 12
    return files
