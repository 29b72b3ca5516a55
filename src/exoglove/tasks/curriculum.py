"""Help that is withdrawn over training (issue 12, lever 5): an object-assist controller, a failure
threshold that tightens, and starts that move from the formed grasp back to the first frame.

The object-assist controller is the "virtual object controller" of DexMachina and ManipTrans: a force on
the object's centre of mass that cancels its weight and pulls it toward the reference with a PD law,
``F = s · (m g ẑ + kp (x̂ − x) − kd ẋ)``, applied through ``xfrc_applied``. Its strength ``s`` falls
linearly from ``object_assist`` to 0 over ``duration_steps`` environment steps of training, so early on the
policy sees what carrying the object along the reference earns, and by the end it must carry it alone.
The termination threshold on the object error moves linearly, over the same steps, from the task's
``terminate_object_error_m`` to ``final_terminate_object_error_m`` (e.g. 25 cm → 5 cm).

Evaluation never assists (:func:`exoglove.envs.trials.evaluation_config` switches the curriculum off).
"""

from __future__ import annotations

import dataclasses

from exoglove.errors import UserError


@dataclasses.dataclass(frozen=True)
class CurriculumConfig:
    """The schedule of help over a training run; the defaults give none."""

    object_assist: float = 0.0
    """Strength of the object-assist controller when training starts (1: the object's whole weight
    cancelled and the gains below at full; 0: off)."""
    assist_kp_n_per_m: float = 100.0
    """Stiffness of the pull toward the reference position at strength 1 (N/m)."""
    assist_kd_n_s_per_m: float = 8.0
    """Damping of the object's velocity at strength 1 (N·s/m)."""
    duration_steps: int = 1_000_000
    """Environment steps of training (counted over all environments) over which the help is withdrawn."""
    final_terminate_object_error_m: float | None = None
    """Object-error termination threshold when the curriculum ends; ``None``: the task's threshold
    throughout."""
    start_from_pregrasp: bool = False
    """A reverse curriculum on where episodes start (Florensa et al., 2017, "Reverse curriculum generation"): each
    starts at a step drawn between an earliest one and the reference's pregrasp frame (the hand round the object at
    rest), the earliest moving from the pregrasp frame back to the first frame over ``duration_steps``; after it, at
    the task's own start. The policy meets the lift from a formed grasp first and the approach last."""

    def __post_init__(self):
        if self.object_assist < 0:
            raise UserError(f"curriculum.object_assist must be >= 0, got {self.object_assist}")
        if self.duration_steps < 1:
            raise UserError(f"curriculum.duration_steps must be >= 1, got {self.duration_steps}")
        if self.final_terminate_object_error_m is not None and self.final_terminate_object_error_m <= 0:
            raise UserError(f"curriculum.final_terminate_object_error_m must be > 0 or null, "
                            f"got {self.final_terminate_object_error_m}")

    @property
    def active(self) -> bool:
        """Whether the curriculum changes anything."""
        return self.object_assist > 0 or self.final_terminate_object_error_m is not None or self.start_from_pregrasp

    def progress(self, env_steps: int) -> float:
        """Share of the curriculum done after ``env_steps`` training steps, in [0, 1]."""
        return min(max(env_steps / self.duration_steps, 0.0), 1.0)

    def earliest_start_step(self, pregrasp_step: int, env_steps: int) -> int | None:
        """With ``start_from_pregrasp``, the earliest step an episode may start at after ``env_steps`` training steps
        (it starts between there and ``pregrasp_step``); ``None``: the task's own start (off, or the curriculum done)."""
        if not self.start_from_pregrasp or self.progress(env_steps) >= 1.0:
            return None
        return int(round(pregrasp_step * (1.0 - self.progress(env_steps))))

    def assist_strength(self, env_steps: int) -> float:
        """Strength ``s`` of the object-assist controller after ``env_steps`` training steps."""
        return self.object_assist * (1.0 - self.progress(env_steps))

    def terminate_object_error_m(self, start_m: float | None, env_steps: int) -> float | None:
        """The object-error termination threshold after ``env_steps``, starting from ``start_m``."""
        final = self.final_terminate_object_error_m
        if final is None or start_m is None:
            return start_m
        return start_m + (final - start_m) * self.progress(env_steps)
