"""Re-solved variants of a reference: the grasp another machine's import would make.

The keypoint IK and the executable-grasp solve turn floating-point differences into different grasps (issue 26:
10 µm of keypoint jitter moves the grasp by millimetres, and one re-solve in five of chef 141754 no longer carries
the can). :func:`rebuilt_reference` imports a reference again from jittered keypoints (what
``exoglove evaluate --robustness`` scores a policy on, with seed 0); :func:`reference_variants` makes the executable
ones for training beside the reference itself (``TrainingSettings.reference_variants``), from seeds 1, 2, … so that
the robustness check's re-solve stays unseen.
"""

from __future__ import annotations

import dataclasses

from exoglove.config import from_dict
from exoglove.envs.oracles import replay
from exoglove.envs.perturbations import jittered
from exoglove.references.grasp_config import GraspSearchConfig
from exoglove.references.motion import ReferenceMotion
from exoglove.tasks.config import TrackingConfig

#: Keypoint jitter of a re-solve (metres): the grasp search's.
KEYPOINT_JITTER_M = GraspSearchConfig().keypoint_jitter_m
#: The kinematic replay's lift-phase success a variant needs to be trained on: the grasp search's bound.
MIN_REPLAY_LIFT = GraspSearchConfig().min_replay_lift


def rebuilt_reference(reference: ReferenceMotion, seed: int = 0, jitter_m: float = KEYPOINT_JITTER_M) -> ReferenceMotion:
    """``reference`` imported again from keypoints jittered by ``jitter_m``: the keypoint IK solved again, and, if it
    has an executable grasp, the grasp rebuilt with the settings it records."""
    from exoglove.references.grasp import GraspConfig, make_executable
    from exoglove.references.retarget import retarget

    demonstration = reference.demonstration()
    plain = retarget(dataclasses.replace(demonstration, keypoints_m=jittered(reference, seed, jitter_m).keypoints_m))
    settings = reference.provenance.get("executable_grasp")
    if settings is None:
        return plain
    fields = {f.name for f in dataclasses.fields(GraspConfig)}
    grasp = from_dict(GraspConfig, {k: v for k, v in settings.items() if k in fields}, "executable_grasp")
    return make_executable(plain, grasp)


@dataclasses.dataclass(frozen=True)
class Variant:
    """One re-solve of a reference and what its kinematic replay carried."""

    seed: int
    reference: ReferenceMotion
    replay_lift: float
    """Lift-phase success of the kinematic replay on the task's scene."""


def reference_variants(reference: ReferenceMotion, count: int, task: TrackingConfig,
                       tries: int | None = None) -> tuple[list[Variant], list[Variant]]:
    """Up to ``count`` re-solves of ``reference`` (seeds 1, 2, …, at most ``tries``, default ``3 * count``) whose
    kinematic replay on ``task``'s scene carries the object (lift phase ≥ :data:`MIN_REPLAY_LIFT`); returns the kept
    ones and the refused ones."""
    kept, refused = [], []
    for seed in range(1, (3 * count if tries is None else tries) + 1):
        if len(kept) == count:
            break
        variant = rebuilt_reference(reference, seed)
        lift = replay(variant, task)["lift_success_rate"]
        found = Variant(seed, variant, 0.0 if lift is None else float(lift))
        (kept if found.replay_lift >= MIN_REPLAY_LIFT else refused).append(found)
    return kept, refused
