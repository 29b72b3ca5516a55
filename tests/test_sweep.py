"""`exoglove sweep` on a local Ray with 2 CPUs: 2 impairment factors × 2 force limits on tiny budgets,
plus a point whose reference file is damaged; shared stages run once, finished points are skipped."""

import csv
import json
import subprocess
from pathlib import Path

import pytest
import yaml

from cli_runner import EXOGLOVE
from exoglove.errors import UserError

pytestmark = pytest.mark.slow  # runs a sweep on a local Ray

TINY = {"name": "tiny", "executable_grasps": False, "manipulation_from_prior": True,  # the prior path (the demo's is scratch)
        "prior_steps": 256, "manipulation_steps": 256, "glove_steps": 256,
        "transfer_steps": 256, "trials": 1, "n_envs": 2, "checkpoint_every": 256, "video_seconds": 0.1,
        "ppo": {"learning_rate": 3e-4, "steps_per_update": 256, "batch_size": 128, "n_epochs": 1},
        "glove_ppo": {"learning_rate": 3e-4, "steps_per_update": 256, "batch_size": 128, "n_epochs": 1}}
GRID = {"impairment.everything": [0.3, 0.7], "glove.contraction_force_limit_n": [20, 40]}
TOMATO = "005_tomato_soup_can"
SHARED = ("references", "prior", "transfer/with-prior", "transfer/scratch", f"manipulation/{TOMATO}")
OWN = ("impairment", f"glove/{TOMATO}", f"evaluation/{TOMATO}", "report")


def write_spec(folder: Path, name: str = "spec.yaml", **values) -> Path:
    (folder / "base.yaml").write_text(yaml.safe_dump(TINY))
    path = folder / name
    path.write_text(yaml.safe_dump({"base": "base.yaml", "grid": GRID, **values}))
    return path


def exoglove_sweep(spec: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([EXOGLOVE, "sweep", str(spec), "--out", str(out), "--cpus", "2", "--cpus-per-task", "1",
                           "--max-concurrent", "2"], capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    folder = tmp_path_factory.mktemp("sweep")
    damaged = folder / "damaged-references"
    damaged.mkdir()
    (damaged / f"{TOMATO}-20200709_142853.npz").write_bytes(b"")  # passes the checks, fails when imported
    spec = write_spec(folder, points=[{"references": str(damaged), "seed": 5}])
    result = exoglove_sweep(spec, folder / "out")
    assert result.returncode == 1, result.stderr[-3000:]  # one point failed
    return folder / "out", result


def _rows(out: Path) -> list[dict]:
    return json.loads((out / "sweep.json").read_text())["points"]


def _grid_rows(out: Path) -> list[dict]:
    return [row for row in _rows(out) if "set.references" not in row]


def _stages(row: dict) -> dict:
    return json.loads((Path(row["run_folder"]) / "results.json").read_text())["stages"]


def test_every_point_has_a_complete_row(sweep):
    out, _ = sweep
    rows = _grid_rows(out)
    assert len(rows) == 4 and {row["status"] for row in rows} == {"done"}
    assert {(row["impairment_factor"], row["contraction_force_limit_n"]) for row in rows} == {
        (0.3, 20), (0.3, 40), (0.7, 20), (0.7, 40)}
    for row in rows:
        for condition in ("healthy", "impaired", "assisted"):
            assert 0 <= row[f"{condition}_success_rate"] <= 1 and 0 <= row[f"{condition}_lift_success_rate"] <= 1
            assert row[f"{condition}_zero_action_success_rate"] is not None
        assert row["assisted_glove_force_n"] >= 0 and row["assisted_glove_work_j"] is not None
        assert row["static_floor_success_rate"] > 0
        assert row["recovery_valid"] is False and "not clearly above" in row["recovery_reason"]  # tiny budgets
        assert row["env_steps"] >= 5 * 256 and row["wall_clock_s"] > 0
        assert (out / row["report"]).is_file() and row["per_object"][TOMATO]["conditions"]["assisted"]
    with (out / "sweep.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 5 and {"recovery_paper_success_rate", "recovery_normalised_lift_success_rate",
                                "assisted_glove_force_n", "run_folder", "error"} <= set(table[0])


def test_each_point_gets_the_impairment_factor_it_asked_for(sweep):
    out, _ = sweep
    for row in _grid_rows(out):
        profile = json.loads((Path(row["run_folder"]) / "impairment" / "impairment.json").read_text())
        assert profile["everything"] == row["set.impairment.everything"]
        glove_config = json.loads((Path(row["run_folder"]) / "glove" / TOMATO / "config.json").read_text())
        assert glove_config["glove"]["contraction_force_limit_n"] == row["set.glove.contraction_force_limit_n"]


def test_shared_stages_run_once_and_are_reused_by_the_others(sweep):
    out, _ = sweep
    records = [_stages(row) for row in _grid_rows(out)]
    for stage in SHARED:
        computed = [r[stage] for r in records if not r[stage]["skipped"] and not r[stage].get("reused")]
        assert len(computed) == 1, stage
        assert sum(bool(r[stage].get("reused")) for r in records) == 3, stage
        assert len({r[stage]["key"] for r in records}) == 1, stage
    for stage in OWN:
        assert all(not r[stage]["skipped"] and not r[stage].get("reused") for r in records), stage


def test_a_reused_training_stage_names_its_own_point_folder(sweep):
    """Reused stages are copies: their config.json paths are moved to the point that reuses them."""
    out, _ = sweep
    for row in _grid_rows(out):
        folder = Path(row["run_folder"])
        manipulation = json.loads((folder / "manipulation" / TOMATO / "config.json").read_text())
        glove = json.loads((folder / "glove" / TOMATO / "config.json").read_text())
        assert manipulation["init_from"] == str(folder / "prior")
        assert all(p.startswith(str(folder / "references")) for p in manipulation["references"])
        assert glove["hand_run"] == str(folder / "manipulation" / TOMATO)


def test_figures_and_the_sweep_page(sweep):
    out, _ = sweep
    for name in ("recovery_vs_impairment_factor.png", "recovery_vs_contraction_force_limit_n.png"):
        assert (out / "figures" / name).stat().st_size > 10_000, name
    page = (out / "sweep.html").read_text()
    for row in _grid_rows(out):
        assert f'href="{row["report"]}"' in page
    assert 'src="figures/recovery_vs_impairment_factor.png"' in page


def test_a_failing_point_is_reported_and_the_others_finish(sweep):
    out, result = sweep
    failed = [row for row in _rows(out) if row["status"] == "failed"]
    assert len(failed) == 1 and "not a valid npz" in failed[0]["error"]
    assert "Traceback" in (Path(failed[0]["run_folder"]) / "sweep.log").read_text()
    assert f"failed {failed[0]['point']}" in result.stderr and "1 failed" in result.stdout


def test_a_bad_spec_names_the_field_before_anything_is_written(tmp_path):
    from exoglove.sweep.spec import load_spec

    cases = [({"grid": {"glove.bogus": [1]}}, "glove.bogus: unknown key"),
             ({"grid": {"seed": []}}, "grid.seed: expected a non-empty list"),
             ({"grid": {"impairment.everything": [1.5]}}, "everything = 1.5 is outside [0, 1]"),
             ({"grid": {"impairment.tiredness": [0.5]}}, "impairment.tiredness: unknown field"),
             ({"grid": {"objects": [["011_banana"]]}}, "valid objects are"),
             ({"colour": "red"}, "colour: unknown key; valid keys: base, grid, points")]
    for values, message in cases:
        spec = tmp_path / "bad.yaml"
        spec.write_text(yaml.safe_dump({"base": "demo", **values}))
        with pytest.raises(UserError) as caught:
            load_spec(spec, tmp_path / "out")
        assert str(caught.value).startswith(str(spec)) and message in str(caught.value), caught.value
    assert not (tmp_path / "out").exists()


def test_a_task_no_node_can_take_is_refused():
    from exoglove.sweep.engine import Engine

    with pytest.raises(UserError, match="--cpus 2 is fewer than --cpus-per-task 4"):
        Engine(cpus=2, cpus_per_task=4)


def test_a_second_invocation_runs_nothing(sweep):
    """Last: it rewrites the sweep's table (the failing point left out of the spec)."""
    out, _ = sweep
    before = {row["point"]: (Path(row["run_folder"]) / "results.json").stat().st_mtime_ns for row in _grid_rows(out)}
    result = exoglove_sweep(write_spec(out.parent, "grid-only.yaml"), out)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "4 finished earlier, 0 to run" in result.stderr and "Started a local Ray" not in result.stderr
    rows = _rows(out)
    assert len(rows) == 4 and {row["status"] for row in rows} == {"skipped"}
    assert all(row["recovery_valid"] is False and row["wall_clock_s"] > 0 for row in rows)
    assert {row["point"]: (Path(row["run_folder"]) / "results.json").stat().st_mtime_ns for row in rows} == before


def test_the_example_spec_expands_into_its_points(tmp_path):
    from exoglove.sweep.spec import load_spec

    points = load_spec(Path(__file__).parents[1] / "examples" / "sweep-glove-design.yaml", tmp_path / "out")
    assert len(points) == 3 * 3 * 2 + 1 and len({p.id for p in points}) == len(points)
    assert {p.impairment.everything for p in points} == {0.3, 0.5, 0.7, 1.0}
    assert {p.config.glove.contraction_force_limit_n for p in points} == {20, 40, 60}
    assert not (tmp_path / "out").exists()
