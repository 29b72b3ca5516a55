"""The paper's metrics of one episode as it runs (:class:`EpisodeScore`): successful steps, the success rates over
the steps the episode would have had (steps lost to an early end count as failures) and the accumulated error of
the paper's Fig. 7."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal


@dataclasses.dataclass(frozen=True)
class ScoreConfig:
    """What counts as a successful step, and the accumulated error of the paper's Fig. 7."""

    success_threshold_m: float = 0.025
    """A step succeeds when the object's centre of mass is this close to its reference (the paper's 2.5 cm;
    evaluations report 1 cm, TCDM's and ViViDex's, beside it)."""
    accumulated_error_threshold_m: float = 0.2
    """Above this object error, the accumulated error of the paper's Fig. 7 adds a penalty."""
    accumulated_error_penalty_m: float = 1.0
    """The penalty added per step above the threshold."""
    object_target: Literal["centre_of_mass", "reference_position"] = "centre_of_mass"
    """What the reference's object pose is compared with (in the score and in R_obj): the centre of mass the
    reference body pose implies, or (as MyoSuite's TrackEnv does) the reference position compared directly with
    the centre of mass."""


@dataclasses.dataclass
class EpisodeScore:
    """The counters of one episode under ``config``; ``planned_steps`` and ``planned_lift_steps`` are the (lift-phase)
    steps it has if it runs to its end."""

    config: ScoreConfig
    planned_steps: int = 1
    planned_lift_steps: int = 1
    successes: int = 0
    lift_successes: int = 0
    accumulated_error_m: float = 0.0

    def record_success(self, error_m: float, lift_phase: bool) -> dict[str, Any]:
        """Count one step's outcome (object error ``error_m`` at a lift-phase step or not): ``success``, and
        the episode's ``accumulated_error_m``, ``success_rate`` and ``lift_success_rate`` so far."""
        success = bool(error_m <= self.config.success_threshold_m)
        self.successes += int(success)
        self.lift_successes += int(success and lift_phase)
        return {"success": success, "accumulated_error_m": self.accumulate_error(error_m),
                "success_rate": self.success_rate(), "lift_success_rate": self.lift_success_rate()}

    def accumulate_error(self, error_m: float) -> float:
        """Add one step's object error (and the penalty beyond the threshold) to the accumulated error."""
        self.accumulated_error_m += error_m
        if error_m > self.config.accumulated_error_threshold_m:
            self.accumulated_error_m += self.config.accumulated_error_penalty_m
        return self.accumulated_error_m

    def success_rate(self) -> float:
        """Successful steps so far / the steps the episode would have had."""
        return self.successes / self.planned_steps

    def lift_success_rate(self) -> float:
        """Successful lift-phase steps so far / the lift-phase steps the episode would have had (NaN: none)."""
        return self.lift_successes / self.planned_lift_steps if self.planned_lift_steps else math.nan
