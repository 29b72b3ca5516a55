import os
import tempfile
from pathlib import Path

import pytest
from filelock import FileLock

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
# evaluations in the test's own process (xdist already runs a test per core; a spawned worker costs seconds of imports)
os.environ.setdefault("EXOGLOVE_EVALUATION_WORKERS", "1")
# JAX's persistent compilation cache in a folder of this test process's own (the MJX tests' repeated compiles hit it;
# nothing is read from an earlier session or written to the user's cache)
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", tempfile.mkdtemp(prefix="exoglove-jax-"))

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


#: The subject-01 tomato-can sequence the executable-grasp tests build on.
TOMATO = "20200709_142853"


@pytest.fixture(scope="session")
def grasp_search_cache(tmp_path_factory) -> Path:
    """One grasp-search cache for every test worker of this session (xdist workers' base folders share a parent
    that is this session's own), so a search two test files run is computed once, and never read from an
    earlier session."""
    base = tmp_path_factory.getbasetemp()
    return (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "grasp-search-cache"


@pytest.fixture(scope="session")
def searched_tomato(paper_sequences, tmp_path_factory, grasp_search_cache):
    """The tomato can 142853: its keypoint-IK import (fingers through the can) and its executable version
    found by the grasp search (its first two candidates, one jittered re-solve and the ±20% mass and friction
    replays)."""
    from exoglove.envs.grasp_search import CANDIDATES, search_stage
    from exoglove.references.grasp_config import METHOD_GRASP, GraspSearchConfig
    from exoglove.references.importing import import_references

    [source] = [p for p in paper_sequences if TOMATO in p.name]
    folder = tmp_path_factory.mktemp("tomato")
    search = GraspSearchConfig(jitter_replicas=1, cache=grasp_search_cache)
    [plain], _ = import_references([source], folder / "plain", progress=False)
    grasp_search_cache.mkdir(parents=True, exist_ok=True)
    with FileLock(grasp_search_cache / "tomato.lock"):  # one worker searches, the others read its cache
        [executable], _ = import_references([source], folder / "executable", progress=False,
                                            grasp=search_stage(METHOD_GRASP, search, CANDIDATES[:2]))
    return plain, executable, search
