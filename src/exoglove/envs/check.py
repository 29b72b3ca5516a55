"""``exoglove reference check``: is a reference executable? Penetration and every oracle, on one page."""

from __future__ import annotations

import json

import numpy as np

from exoglove.envs.oracles import cmc, replay, static_hold, torque_pd
from exoglove.references.motion import ReferenceMotion
from exoglove.references.penetration import measure_penetration
from exoglove.references.thumb_torque import unmet_share_at_grasp
from exoglove.sim.impairment import SARCOPENIA
from exoglove.tasks.config import TrackingConfig


def check_reference(reference: ReferenceMotion, kp: float = 5.0, kd: float = 0.02, squeeze_rad: float = 0.1,
                    task: TrackingConfig = TrackingConfig()) -> dict:
    """Penetration and the oracles of one reference (what ``exoglove reference check`` prints): replay,
    torque PD, and computed muscle control on the healthy and the sarcopenic hand, on ``task``'s scene
    (its mount, contact and collision settings); for an executable grasp, the share of the thumb's holding torque its
    muscles cannot make at the grasp frame (``exoglove.references.thumb_torque``; None without a grasp); and whether
    the hand, held still at the grasp and along the carry with the table gone, holds the object (``static_hold``: a
    reference it holds but the replay drops is lost on the way to its grasp, not by it)."""
    penetration = measure_penetration(reference)
    return {"name": reference.name, "object": reference.object_name, "penetration_m": penetration.summary(),
            "contacts_per_step": penetration.contacts_per_step,
            "retarget_error_m": {"median": float(np.median(reference.retarget_error_m)),
                                 "p95": float(np.percentile(reference.retarget_error_m, 95))},
            "task": {name: getattr(task.scene, name) for name in ("mount", "mount_reach", "contact", "collision")},
            "grasp_search": reference.provenance.get("grasp_search"),
            "thumb_torque_unmet_share": (unmet_share_at_grasp(reference) if "executable_grasp" in reference.provenance
                                         else None),
            "static_hold": static_hold(reference, task),
            "oracles": {"replay": replay(reference, task), "torque_pd": torque_pd(reference, kp, kd, squeeze_rad, task),
                        "cmc": cmc(reference, task=task), "cmc_sarcopenia": cmc(reference, SARCOPENIA, task=task)}}


def search_table(search: dict) -> str:
    """The grasp search a reference records (``grasp_search`` provenance) as text: the chosen candidate,
    then one row per candidate with its nominal scores and its worst perturbed run."""
    verdict = "accepted" if search["executable"] else "none passes every perturbed check; kept the largest margin"
    lines = [f"  grasp search ({search['seconds']:.0f} s): candidate {search['chosen']} {json.dumps(search['settings'])}: {verdict}",
             "  # | settings | penetration mm | replay / torque-PD / CMC lift % | worst perturbed replay / torque-PD % | margin"]
    for c in search["candidates"]:
        n, runs = c["nominal"], list(c["perturbed"].values())
        worst = (f"{100 * min(r['replay'] for r in runs):.0f} / {100 * min(r['torque_pd'] for r in runs):.0f}" if runs else "-")
        muscle = f"{100 * n['cmc']:.0f}" if "cmc" in n else "-"  # run for the accepted and the chosen only
        lines.append(f"  {c['index']}{'*' if c['index'] == search['chosen'] else ' '} | {json.dumps(c['settings'])} | "
                     f"{1000 * n['penetration_m']:.2f} | {100 * n['replay']:.0f} / {100 * n['torque_pd']:.0f} / {muscle} | "
                     f"{worst} | {c['margin']:+.2f}")
    return "\n".join(lines)
