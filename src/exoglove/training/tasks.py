"""Named tasks: a task and its learner under one name, so that the method is a word, not fifteen flags.

MuJoCo Playground's ``_envs``/``_cfgs`` and mjlab's ``register_mjlab_task`` are the model: each entry holds
the task (:class:`~exoglove.tasks.config.TrackingConfig`), the learner settings it trains with, and how the
glove on a hand trained on it is designed and trained (:class:`GloveTask`).
``exoglove train manipulation --task residual --references FILE`` trains the method that lifts with no other
flag; a flag given beside ``--task`` changes that one field (a flag given at the command's own default
cannot be told from no flag: there the task's value stands).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from exoglove.tasks.curriculum import CurriculumConfig
from exoglove.tasks.config import PRIOR_TASK, RESIDUAL_SCENE, TrackingConfig
from exoglove.tasks.rewards import RewardConfig
from exoglove.references.grasp_config import GraspSearchConfig
from exoglove.sim.glove import GloveConfig
from exoglove.training.ppo import PPOConfig
from exoglove.training.runs import TrainingSettings
from exoglove.training.stages import STAGES

TaskName = Literal["paper", "residual", "residual-perturbed", "residual-robust"]


@dataclasses.dataclass(frozen=True)
class GloveTask:
    """The glove of a task's hand: its design, the reward per newton of cable force, and its learner."""

    glove: GloveConfig = GloveConfig()
    """The glove design (default: the paper's three cables)."""
    effort_weight: float = RewardConfig().glove_effort_weight
    """``RewardConfig.glove_effort_weight``: reward per newton of summed cable force (negative: a cost)."""
    settings: TrainingSettings = STAGES["glove"].settings
    """How the glove learns."""
    hand_cmc_strength: Literal["scene", "healthy"] = "healthy"
    """``CMCConfig.strength`` of the frozen hand's CMC feed-forward on the impaired hand (a hand without one
    ignores it): ``healthy``, the healthy hand's controller unaware of the weakness, leaves all of the lost
    strength to the glove; ``scene`` (the committed gloves until session 17) plans with the weakened muscles."""

    def tracking(self, hand: TrackingConfig) -> TrackingConfig:
        """The glove stage's task: the hand's, with this glove's effort term and the strength its CMC plans with."""
        return hand.with_fields(glove_effort_weight=self.effort_weight,
                                feedforward_cmc=dataclasses.replace(hand.action.feedforward_cmc, strength=self.hand_cmc_strength))


@dataclasses.dataclass(frozen=True)
class Task:
    """One named manipulation task, how it learns, and how its glove is made."""

    description: str
    tracking: TrackingConfig
    settings: TrainingSettings
    glove: GloveTask = GloveTask()


#: The manipulation tasks by name.
TASKS: dict[str, Task] = {
    "paper": Task("the paper's task as written: plain muscle excitations toward the human's keypoints, MyoSuite's "
                  "arm mount and contacts, R_demo + R_obj, TCDM's learner (sits at its floor: BENCHMARKS.md)",
                  STAGES["manipulation"].tracking(), STAGES["manipulation"].settings),
    "residual": Task("the method that lifts: the policy's 39 muscle actions added to computed muscle control toward the "
                     "next reference pose (scale 0.5), arm-mount offsets of 2 cm per unit action, R_demo toward the "
                     "executable reference's own hand, the positioner mount with its actuators' reach, grip contacts, "
                     "an object-assist curriculum withdrawn over 300k env steps; lr 3e-4, initial log-std -2",
                     TrackingConfig(scene=RESIDUAL_SCENE).with_fields(
                         feedforward="cmc", arm_offset_scale=0.02, demo_targets="reference_hand",
                         curriculum=CurriculumConfig(object_assist=1.0, duration_steps=300_000)),
                     # lr 3e-4: the chef can lifted at it (600k) and sat at 3.6% at 1e-4 (900k); the synthetic tomato
                     # can lifts at ~150k instead of ~300k on three seeds (BENCHMARKS.md, session 15)
                     TrainingSettings(ppo=PPOConfig(learning_rate=3e-4, log_std_init=-2.0), eval_every=100_000,
                                      eval_trials=3, checkpoint_every=50_000),
                     # the committed gloves': the paper's cables plus thumb CMC extension (what the sarcopenic grasp
                     # loses; the paper's design alone gives 59.3 / 15.1 on the sugar box), 0.003 per N of effort; the
                     # frozen hand's CMC plans with the healthy muscles (the committed sugar and tomato gloves, trained
                     # with CMC planning on the weakened ones, give 100 / 100 under it too: BENCHMARKS.md, session 17)
                     GloveTask(GloveConfig(extra_cables=("thumb_cmc_extension",), extra_cable_force_limit_n=50.0), -0.003,
                               TrainingSettings(ppo=PPOConfig(learning_rate=3e-4), eval_every=60_000, eval_trials=3,
                                                checkpoint_every=60_000))),
}
#: The method trained under the perturbations a real grasp meets, the ones the grasp search accepts a grasp under
#: and ``evaluate --robustness`` checks (object mass and friction, each ±20%), and the prior's 3% observation noise.
TASKS["residual-perturbed"] = Task(
    "the residual task with each episode's object mass and friction drawn within ±20% and 3% observation noise",
    TASKS["residual"].tracking.with_fields(physics_perturbation=GraspSearchConfig().mass_change,  # = its friction change
                        obs_noise_std=PRIOR_TASK["obs_noise_std"]),
    TASKS["residual"].settings, TASKS["residual"].glove)
#: And on six re-solves of each reference beside it (the grasps another machine's import makes; chef 141754 fine-tuned
#: on three holds its can on an unseen re-solve in 75.9% of the lift phase, against 8.5% (session 16); 200k env steps
#: more on six: 100% under every perturbation, on three: 73.3–100, 90.1 on the re-solve (session 17)).
TASKS["residual-robust"] = Task(
    "the perturbed residual task trained also on six executable re-solves of each reference from 10 µm-jittered "
    "keypoints (TrainingSettings.reference_variants)",
    TASKS["residual-perturbed"].tracking,
    dataclasses.replace(TASKS["residual-perturbed"].settings, reference_variants=6), TASKS["residual"].glove)


def overlay(base: Any, given: Any, default: Any, typed: frozenset[str] = frozenset()) -> Any:
    """``base`` with every field where ``given`` differs from ``default``, or whose name is in ``typed`` (the fields
    a person's flags name, whatever their value), taken from ``given`` (nested dataclasses field by field): the flags
    a person typed laid over a named task."""
    if not dataclasses.is_dataclass(base):
        return given if given != default else base
    changes = {}
    for field in dataclasses.fields(base):
        if not field.init:
            continue
        b, g, d = (getattr(x, field.name) for x in (base, given, default))
        if dataclasses.is_dataclass(b) and dataclasses.is_dataclass(g) and dataclasses.is_dataclass(d) \
                and type(b) is type(g) is type(d):
            changes[field.name] = overlay(b, g, d, typed)
        elif g != d or field.name in typed:
            changes[field.name] = g
    return dataclasses.replace(base, **changes)


def task_run_settings(name: str, tracking: TrackingConfig, settings: TrainingSettings,
                      stage: str = "manipulation", typed: frozenset[str] = frozenset()) -> tuple[TrackingConfig, TrainingSettings]:
    """The task ``name``'s tracking as the training stage ``stage`` makes it (the prior's: R_demo, random phases,
    observation noise; ``STAGES[stage].task``) and its learner settings, with the flags that differ from that
    stage's command defaults, or that ``typed`` names, laid over them."""
    task, spec = TASKS[name], STAGES[stage]
    return (overlay(spec.tracking(task.tracking), tracking, spec.tracking(), typed),
            overlay(task.settings, settings, spec.settings, typed))


def glove_run_settings(hand_task: str | None, given: GloveTask, typed: frozenset[str] = frozenset()) -> GloveTask:
    """The glove of the hand's named task (the paper's glove when the hand run names none) with what
    ``given`` sets apart from the glove command's defaults, or what ``typed`` names, laid over it."""
    return overlay(TASKS[hand_task].glove if hand_task else GloveTask(), given, GloveTask(), typed)
