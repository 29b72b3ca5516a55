"""The paper's figures as PNG files: learning curves, Fig. 5 (prior vs scratch), Fig. 6 (PIP-to-wrist
distance), Fig. 7 (accumulated object error)."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

CONDITION_COLOURS = {"healthy": "tab:green", "impaired": "tab:red", "assisted": "tab:blue"}


def read_curve(path: Path) -> dict[str, np.ndarray]:
    """A run's ``learning_curve.csv`` as arrays."""
    with Path(path).open() as handle:
        rows = list(csv.DictReader(handle))
    return {key: np.array([float(row[key]) if row[key] not in ("", None) else np.nan for row in rows])
            for key in rows[0]} if rows else {}


def _save(figure, png: Path) -> Path:
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(png, dpi=110)
    plt.close(figure)
    return png


def learning_curves(curves: dict[str, Path], png: Path) -> Path:
    """Evaluation success rate (solid) and lift-phase success rate (dashed, where recorded) vs
    environment steps for each run (wall-clock in the legend)."""
    figure, axis = plt.subplots(figsize=(7, 3.6 + 0.25 * len(curves)))
    for label, path in curves.items():
        curve = read_curve(path)
        if curve:
            line, = axis.plot(curve["env_steps"], 100 * curve["success_rate_mean"], marker="o",
                              label=f"{label} ({curve['wall_clock_s'][-1] / 60:.1f} min)")
            if "lift_success_rate_mean" in curve:
                axis.plot(curve["env_steps"], 100 * curve["lift_success_rate_mean"], marker="x", linestyle="--",
                          color=line.get_color())
    axis.set(xlabel="environment steps", ylabel="success rate (%)", ylim=(-2, 102),
             title="Learning curves (dashed: lift phase)")
    axis.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2)
    return _save(figure, png)


def prior_transfer(with_prior: Path, scratch: Path, png: Path) -> Path:
    """Fig. 5: trajectory-following error |mean R_demo| vs steps, with and without the prior; beside
    it, the success rate (solid) and the lift-phase success rate (dashed, where recorded)."""
    figure, (error_axis, success_axis) = plt.subplots(1, 2, figsize=(10, 3.6))
    for (label, path), colour in zip((("with prior", with_prior), ("from scratch", scratch)), ("C0", "C1")):
        curve = read_curve(path)
        if curve:
            error_axis.plot(curve["env_steps"], curve["demo_error"], marker="o", color=colour, label=label)
            success_axis.plot(curve["env_steps"], 100 * curve["success_rate_mean"], marker="o", color=colour, label=label)
            if "lift_success_rate_mean" in curve:
                success_axis.plot(curve["env_steps"], 100 * curve["lift_success_rate_mean"], marker="x",
                                  linestyle="--", color=colour, label=f"{label}, lift phase")
    error_axis.set(xlabel="environment steps", ylabel="trajectory-following error |mean R_demo|",
                   title="Unseen reference: with and without the prior")
    success_axis.set(xlabel="environment steps", ylabel="success (%)", ylim=(-2, 102), title="Success on it")
    error_axis.legend()
    success_axis.legend()
    return _save(figure, png)


def pip_wrist_distance(series: dict[str, np.ndarray], dt_s: float, png: Path, title: str) -> Path:
    """Fig. 6: middle-finger PIP-to-wrist distance over time, mean ± std over all trials (trials × reference
    steps, carried forward after an early end), per condition."""
    figure, axis = plt.subplots(figsize=(6, 3.6))
    for condition, colour in CONDITION_COLOURS.items():
        values = series.get(f"{condition}/pip_wrist_m")
        if values is None:
            continue
        mean, std = values.mean(axis=0) * 100, values.std(axis=0) * 100
        time_s = np.arange(len(mean)) * dt_s
        axis.plot(time_s, mean, color=colour, label=condition)
        axis.fill_between(time_s, mean - std, mean + std, color=colour, alpha=0.2)
    axis.set(xlabel="time (s)", ylabel="PIP-to-wrist distance (cm)", title=title)
    axis.legend()
    return _save(figure, png)


def accumulated_error(series_by_object: dict[str, dict[str, np.ndarray]], dt_s: float, png: Path) -> Path:
    """Fig. 7: accumulated object error per object (mean over all trials, each covering the whole reference),
    per condition."""
    figure, axes = plt.subplots(1, len(series_by_object), figsize=(4.2 * len(series_by_object), 3.4), squeeze=False)
    for axis, (name, series) in zip(axes[0], series_by_object.items()):
        for condition, colour in CONDITION_COLOURS.items():
            values = series.get(f"{condition}/accumulated_error_m")
            if values is not None:
                mean = values.mean(axis=0)
                axis.plot(np.arange(len(mean)) * dt_s, mean, color=colour, label=condition)
        axis.set(xlabel="time (s)", ylabel="accumulated error (m)", title=name)
        axis.legend(fontsize=8)
    return _save(figure, png)
