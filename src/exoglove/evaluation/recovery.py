"""How much of the healthy function the glove gives back, with the checks that make the number mean
something.

The paper's ratio is success(assisted) / success(healthy) ("restores 90.5% of the original success
rate"). It is only informative when the healthy hand clearly does better than doing nothing and
better than the impaired hand; the normalised ratio (assisted − impaired) / (healthy − impaired)
says how much of the *lost* function comes back (0: none, 1: all). Both are given for the paper's
success rate and for the lift-phase success rate, and ``valid`` is false (with the reason in words)
when any check fails.
"""

from __future__ import annotations

import math

METRICS = ("success_rate", "lift_success_rate")
#: How a person reads each metric's name.
METRIC_LABELS = {"success_rate": "paper success", "lift_success_rate": "lift-phase success"}
#: "Clearly above": by at least this much (a share of steps) and by two standard errors of the difference.
MIN_MARGIN = 0.05


def _mean_se(summary: dict) -> tuple[float | None, float]:
    """A rate's mean and its standard error over trials."""
    values = [v for v in summary["per_trial"] if v is not None]
    if not values:
        return None, 0.0
    return summary["mean"], summary["std"] / math.sqrt(len(values))


def clearly_above(a: dict, b: dict) -> bool:
    """Whether rate ``a`` is above rate ``b`` by :data:`MIN_MARGIN` and by two standard errors."""
    (mean_a, se_a), (mean_b, se_b) = _mean_se(a), _mean_se(b)
    if mean_a is None or mean_b is None:
        return False
    return mean_a - mean_b >= max(MIN_MARGIN, 2.0 * math.hypot(se_a, se_b))


def _ratio(numerator: float | None, denominator: float | None) -> float | None:
    if numerator is None or denominator is None or denominator == 0:
        return None
    return numerator / denominator


def recovery(conditions: dict[str, dict], healthy_floors: dict) -> dict:
    """Paper and normalised recovery for both metrics, and whether they are valid.

    Valid when, on both metrics, the healthy hand is clearly above the hand doing nothing and clearly
    above the impaired hand. "Doing nothing" is the healthy task's zero action, or, on a task with a
    muscle feed-forward, the hand at rest (``no_feedforward``): the feed-forward alone is a controller,
    and the healthy policy's margin over it is reported as ``above_feedforward`` (a finding, not a
    condition of validity: it says how much the learnt residual adds, not whether the glove's ratio means
    something).

    Args:
        conditions: Summaries of ``healthy``, ``impaired`` and ``assisted`` (as ``summarize`` gives).
        healthy_floors: The healthy hand's floors (``floors(...)``: ``zero_action``, with a feed-forward
            also ``no_feedforward``).
    """
    at_rest = healthy_floors.get("no_feedforward", healthy_floors["zero_action"])
    paper, normalised, problems, above_feedforward = {}, {}, [], {}
    for metric in METRICS:
        healthy, impaired, assisted = (conditions[c][metric] for c in ("healthy", "impaired", "assisted"))
        paper[metric] = _ratio(assisted["mean"], healthy["mean"])
        lost = None if healthy["mean"] is None or impaired["mean"] is None else healthy["mean"] - impaired["mean"]
        regained = None if assisted["mean"] is None or impaired["mean"] is None else assisted["mean"] - impaired["mean"]
        normalised[metric] = _ratio(regained, lost)
        label = METRIC_LABELS[metric]
        if not clearly_above(healthy, at_rest[metric]):
            floor = "hand-at-rest" if "no_feedforward" in healthy_floors else "zero-action"
            problems.append(f"healthy {label} ({percent(healthy['mean'])}) is not clearly above the {floor} "
                            f"floor ({percent(at_rest[metric]['mean'])})")
        if not clearly_above(healthy, impaired):
            problems.append(f"healthy {label} ({percent(healthy['mean'])}) is not clearly above impaired "
                            f"({percent(impaired['mean'])})")
        if "no_feedforward" in healthy_floors:
            above_feedforward[metric] = clearly_above(healthy, healthy_floors["zero_action"][metric])
    reason = "; ".join(problems) if problems else "healthy is clearly above the hand doing nothing and the impaired hand on both metrics"
    result = {"paper": paper, "normalised": normalised, "valid": not problems, "reason": reason}
    return {**result, "above_feedforward": above_feedforward} if above_feedforward else result


def percent(value: float | None) -> str:
    """A share as a percentage with one decimal (``n/a`` when undefined)."""
    return "n/a" if value is None else f"{100 * value:.1f}%"


def zero_action_floor(floors: dict, metric: str) -> str:
    """The zero-action floor of ``metric`` as a percentage, with the hand-at-rest floor beside it on a
    task with a feed-forward (``91.7% (at rest 47.8%)``)."""
    text = percent(floors["zero_action"][metric]["mean"])
    return f"{text} (at rest {percent(floors['no_feedforward'][metric]['mean'])})" if "no_feedforward" in floors else text


def mean_recovery(recoveries: list[dict]) -> dict:
    """Recovery averaged over objects; valid only when every object's is."""
    def mean(kind: str, metric: str) -> float | None:
        values = [r[kind][metric] for r in recoveries]
        return None if not values or any(v is None for v in values) else sum(values) / len(values)
    invalid = [r["reason"] for r in recoveries if not r["valid"]]
    return {"paper": {m: mean("paper", m) for m in METRICS}, "normalised": {m: mean("normalised", m) for m in METRICS},
            "valid": bool(recoveries) and not invalid,
            "reason": "; ".join(invalid) if invalid else "every object's recovery is valid"}


def describe_recovery(result: dict) -> str:
    """One line: both ratios on both metrics as percentages, then valid or why not."""
    ratios = ", ".join(f"{kind} {percent(result[kind]['success_rate'])} (lift-phase {percent(result[kind]['lift_success_rate'])})"
                       for kind in ("paper", "normalised"))
    below = [METRIC_LABELS[m] for m, above in result.get("above_feedforward", {}).items() if not above]
    note = f" (healthy not clearly above the feed-forward alone on {' and '.join(below)})" if below else ""
    return f"recovery {ratios}; " + ("valid" if result["valid"] else f"not valid yet: {result['reason']}") + note
