"""Tables of searched grasps, one per subject: what `exoglove reference import` chose for each recording and how
it scored (the search's own record in each reference's provenance), beside `reference check`'s oracles.

    .venv/bin/python benchmarks/probes/grasp_search_table.py REFERENCES_DIR [--check CHECK.jsonl] [--refused IMPORT.err]

REFERENCES_DIR holds references written by `exoglove reference import` (searched); CHECK.jsonl is the output
of `exoglove reference check REFERENCES_DIR/*.npz --json` (adds the sarcopenic CMC column); IMPORT.err the
import's stderr (its refusal lines are listed under the tables). Prints Markdown; with CHECK.jsonl, a static-hold
column (``reference check``'s ``static_hold``: the object's drift, mm, with the hand held still at the grasp, mid-carry
and last frames, table gone).

Found (session 11, BENCHMARKS.md "Why searched grasps fail, and the v3 search"): with the v3 search 8 of the 22
development-set sequences are executable under every perturbation (v2: 6), 14 pass nominally, and none reaches a
healthy CMC lift phase of 50% (largest 7%).
"""

from __future__ import annotations

import dataclasses
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import tyro

from exoglove.references.motion import ReferenceMotion


@dataclasses.dataclass(frozen=True)
class Args:
    references: tyro.conf.Positional[Path]
    """Folder of searched references."""
    check: Path | None = None
    """`reference check --json` output for the same references."""
    refused: Path | None = None
    """The import's stderr (refusal lines)."""


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.0f}"


def main(args: Args) -> None:
    checks = {}
    if args.check and args.check.is_file():
        for line in args.check.read_text().splitlines():
            if line.startswith("{"):
                row = json.loads(line)
                checks[row["name"]] = row
    by_subject = defaultdict(list)
    for path in sorted(args.references.glob("*.npz")):
        reference = ReferenceMotion.load(path)
        by_subject[reference.provenance.get("subject", "unknown")].append(reference)
    totals = defaultdict(int)
    for subject, references in sorted(by_subject.items()):
        print(f"\n#### {subject}\n")
        print("| sequence | chosen settings | penetration mm | replay / torque PD lift % (worst perturbed) | CMC lift % healthy / sarcopenic | static hold drift mm | margin | executable | keypoint error median cm | search s |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for reference in references:
            search = reference.provenance["grasp_search"]
            chosen = search["candidates"][search["chosen"]]
            runs = [chosen["nominal"], *chosen["perturbed"].values()]
            check = checks.get(reference.name, {}).get("oracles", {})
            sarcopenic = check.get("cmc_sarcopenia", {}).get("lift_success_rate")
            hold = checks.get(reference.name, {}).get("static_hold")
            hold = " / ".join(f"{1000 * d:.0f}" for d in hold["drift_m"]) if hold else "n/a"
            totals["sequences"] += 1
            totals["executable"] += bool(search["executable"])
            totals["cmc50"] += chosen["nominal"]["cmc"] >= 0.5
            print(f"| {reference.name} | {json.dumps(search['settings'])} | {1000 * max(r['penetration_m'] for r in runs):.2f} | "
                  f"{_pct(chosen['nominal']['replay'])} / {_pct(chosen['nominal']['torque_pd'])} "
                  f"({_pct(min(r['replay'] for r in runs))} / {_pct(min(r['torque_pd'] for r in runs))}) | "
                  f"{_pct(chosen['nominal']['cmc'])} / {_pct(sarcopenic)} | {hold} | {chosen['margin']:+.2f} | "
                  f"{'yes' if search['executable'] else '**no**'} | {100 * np.median(reference.retarget_error_m):.1f} | {search['seconds']:.0f} |")
    refused = []
    if args.refused and args.refused.is_file():
        refused = [line for line in args.refused.read_text().splitlines() if ": refused: " in line]
    print(f"\n{totals['executable']} of {totals['sequences']} executable under every perturbation; CMC lift phase >= 50% on "
          f"{totals['cmc50']}; {len(refused)} refused" + ("".join(f"\n- {line}" for line in refused)))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
