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


#: Seconds each test module took (setup, calls and teardown) on a fresh clone, session 19 (`pytest -n 2 --dist loadfile
#: --durations=0` beside a training, so about twice the idle times; only their order matters). `make test` hands whole
#: files to the two workers in collection order (`--no-loadscope-reorder`; xdist's own order is by number of tests),
#: and the longest first is the schedule that ends soonest (LPT); a module not listed goes after them.
MODULE_SECONDS = {"test_sweep.py": 900, "test_pipeline.py": 453, "test_mjx_training.py": 362, "test_training.py": 286,
                  "test_mjx.py": 251, "test_executable.py": 235, "test_bad_input.py": 100, "test_glove.py": 83,
                  "test_grasp_search.py": 68, "test_evaluation.py": 55, "test_tracking_env.py": 54,
                  "test_retarget.py": 38, "test_scene.py": 34, "test_speed.py": 34, "test_cli.py": 24,
                  "test_vector.py": 18}


def pytest_collection_modifyitems(config, items):
    """The longest modules first (a stable sort: each module's tests keep their order)."""
    items.sort(key=lambda item: -MODULE_SECONDS.get(item.path.name, 0))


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
