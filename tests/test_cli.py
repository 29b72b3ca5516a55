import json
import subprocess

import numpy as np
import pytest

from cli_runner import EXOGLOVE, exoglove
from exoglove.references.motion import ReferenceMotion

SUMMARY_FIELDS = {"name", "object", "frames", "fps", "source", "retarget_error_m", "penetration_m", "executable_grasp",
                  "executable", "grasp_search", "path"}


def test_import_json_lines(paper_sequences, tmp_path):
    out = exoglove("reference", "import", *paper_sequences[4:6], "--out", tmp_path, "--json", "--no-executable", check=True).stdout
    lines = [json.loads(line) for line in out.splitlines()]
    assert len(lines) == 2 and all(set(line) == SUMMARY_FIELDS for line in lines)
    first = lines[0]
    assert first["object"] == "005_tomato_soup_can" and first["fps"] == 30.0
    assert first["source"] == "dexycb-trajectory" and first["frames"] == 69
    assert set(first["retarget_error_m"]) == {"median", "p95", "per_keypoint"}
    assert first["retarget_error_m"]["median"] <= 0.015
    reference = ReferenceMotion.load(first["path"])
    assert np.median(reference.retarget_error_m) == pytest.approx(first["retarget_error_m"]["median"])


@pytest.mark.slow
def test_synth_then_show_then_reimport(tmp_path):
    path = tmp_path / "tuna.npz"
    exoglove("reference", "synth", "007_tuna_fish_can", "--grasp", "precision", "--out", path, check=True)
    reference = ReferenceMotion.load(path)
    assert reference.provenance["synthetic"] and reference.object_name == "007_tuna_fish_can"
    exoglove("reference", "show", path, "--png", tmp_path / "tuna.png", check=True)
    png = (tmp_path / "tuna.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 50_000
    [line] = exoglove("reference", "import", path, "--out", tmp_path / "again", "--json", "--no-executable", check=True).stdout.splitlines()
    again = ReferenceMotion.load(json.loads(line)["path"])
    np.testing.assert_array_equal(again.keypoints_m, reference.keypoints_m)
    np.testing.assert_array_equal(again.hand_qpos, reference.hand_qpos)  # same IK, same start: same hand


def test_user_errors_are_one_line_with_exit_status_2(tmp_path):
    result = exoglove("reference", "synth", "banana", "--out", tmp_path / "x.npz", check=False)
    assert result.returncode == 2
    assert "unknown object 'banana'; valid objects are: 002_master_chef_can" in result.stderr
    (tmp_path / "bad.npz").write_text("x")
    result = exoglove("reference", "show", tmp_path / "bad.npz", "--png", tmp_path / "o.png", check=False)
    assert result.returncode == 2 and "bad.npz: not a valid npz" in result.stderr
    assert not (tmp_path / "x.npz").exists() and not (tmp_path / "o.png").exists()


def test_figure_commands_draw_learning_curves_and_fig5(tmp_path):
    from exoglove.training.train import CURVE_FIELDS

    for run, errors in (("with-prior", (3.0, 2.0, 1.5)), ("scratch", (6.0, 5.0, 4.5))):
        (tmp_path / run).mkdir()
        rows = [",".join(CURVE_FIELDS)] + [f"{i * 1000},{i * 10.0},0.{i},0.0,{e},-{e * 50}" for i, e in enumerate(errors)]
        (tmp_path / run / "learning_curve.csv").write_text("\n".join(rows) + "\n")
    subprocess.run([EXOGLOVE, "figures", "curves", str(tmp_path / "with-prior"), str(tmp_path / "scratch"),
                    "--png", str(tmp_path / "curves.png")], check=True, capture_output=True)
    subprocess.run([EXOGLOVE, "figures", "transfer", "--with-prior", str(tmp_path / "with-prior"), "--scratch",
                    str(tmp_path / "scratch"), "--png", str(tmp_path / "fig5.png")], check=True, capture_output=True)
    for name in ("curves.png", "fig5.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
