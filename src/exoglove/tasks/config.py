"""The tracking task's settings (:class:`TrackingConfig`), composed of one small config per part of the task (scene,
action, episode, observation, rewards, termination, score, curriculum; mjlab's manager configs and MuJoCo Playground's
``_cfgs`` are the model), and its named variants: the paper's behaviour prior, its exact manipulation reward,
MyoSuite's TrackEnv, and the residual policies' scene.

Every field name is unique across the parts (the command-line flags are the bare names), so
:meth:`TrackingConfig.with_fields` sets fields by name and a run config written before the parts existed (one flat
mapping) still loads (:meth:`TrackingConfig.migrate_fields`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, Literal

import mujoco

from exoglove.errors import UserError
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.scene import Collision, Contact, Mount, MountReach, PhysicsConfig, shared_scene
from exoglove.tasks.cmc import CMCConfig
from exoglove.tasks.curriculum import CurriculumConfig
from exoglove.tasks.rewards import RewardConfig
from exoglove.tasks.score import ScoreConfig

StartMode = Literal["first_frame", "pregrasp", "random_phase"]


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """The simulated scene the task runs in (``exoglove.sim.scene``): arm mount, its reach, contacts, collision
    geometry and solver options."""

    mount: Mount = "actuated"
    """The arm mount: ``actuated`` (stiffened myodm position actuators) or ``positioner`` (follows its targets
    within millimetres; see ``exoglove.sim.scene.Mount``)."""
    mount_reach: MountReach = "model"
    """How far the arm mount reaches: ``model`` (myodm's joint ranges) or ``actuators`` (widened to the mount
    actuators' control ranges; see ``exoglove.sim.scene.MountReach``): a reference imported with
    ``--mount-reach actuators`` needs it."""
    contact: Contact = "myodm"
    """Friction of the contacts: ``myodm`` (MyoSuite's) or ``grip`` (elliptic cone, impratio 10; see
    ``exoglove.sim.scene.Contact``)."""
    collision: Collision = "mujoco"
    """Collision geometry: ``mujoco`` (myodm's) or ``mjx`` (fingertip spheres, a table plane: what MJX can
    collide; see ``exoglove.sim.scene.Collision``). The MJX backend needs ``mjx``; the CPU env runs either, so
    the two backends compare on ``mjx``."""
    physics: PhysicsConfig = PhysicsConfig()
    """Solver options that make the physics cheaper (default: none; see ``exoglove.sim.scene.PhysicsConfig``
    for what each was validated to keep)."""


@dataclasses.dataclass(frozen=True)
class ActionConfig:
    """What an action is and how it becomes controls: the arm mount's part, the muscles' part, the feed-forward
    under them, and how long each is held."""

    frame_skip: int = 10
    """Physics steps per control step (2 ms each in the myodm model: 20 ms control)."""
    arm_action: Literal["reference_offset", "absolute"] = "reference_offset"
    """Arm-mount actions as offsets from the reference arm pose (faster learning) or absolute targets
    (MyoSuite)."""
    arm_offset_scale: float = 1.0
    """With ``reference_offset``: metres / radians of arm-mount offset per unit of action (1: the
    actuators' own units; a residual policy on a stiff mount wants centimetres, e.g. 0.02)."""
    feedforward: Literal["none", "cmc"] = "none"
    """What the policy's muscle actions act on: ``none`` (the paper: they are the excitations, through
    MyoSuite's sigmoid), or ``cmc``: residual control on computed muscle control toward the reference
    (:mod:`exoglove.tasks.cmc`, with ``feedforward_squeeze_rad`` while the reference touches the
    object): excitation = clip(CMC + ``residual_scale`` × action, 0, 1), so action 0 is the
    feed-forward alone."""
    feedforward_cmc: CMCConfig = CMCConfig(finger_kp=10.0, finger_kd=0.04)
    """Gains of the CMC feed-forward (with the positioner mount and grip contacts these carry the
    executable tomato-can grasp through its whole lift; see BENCHMARKS.md)."""
    feedforward_squeeze_rad: float = 0.05
    """Flexion offset of the feed-forward's targets while the reference touches the object (rad)."""
    residual_scale: float = 0.5
    """Excitation per unit of muscle action on top of the feed-forward."""
    muscle_action: Literal["raw", "synergy"] = "raw"
    """The muscles' part of the action: 39 raw muscle actions, or SAR's blend of 20 pretrained
    manipulation synergies (appended to the action) with the raw actions
    (:mod:`exoglove.envs.synergies`; the action then has 65 values)."""
    synergy_phi: float = 0.66
    """SAR's φ: the synergies' share of the blended muscle action."""

    def __post_init__(self):
        if self.frame_skip < 1:
            raise UserError(f"frame_skip must be >= 1, got {self.frame_skip}")
        if not 0.0 <= self.synergy_phi <= 1.0:
            raise UserError(f"synergy_phi must be in [0, 1], got {self.synergy_phi}")


@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """Where an episode starts, what each reset draws, and how long it lasts."""

    start: StartMode = "first_frame"
    """Where an episode starts: the reference's first frame, its pregrasp frame, or a random phase
    (reference state initialisation: the retargeted hand and the reference object pose at that step)."""
    min_episode_steps: int = 10
    """With ``random_phase``, the latest start leaves at least this many steps of reference."""
    episode_steps: int | None = None
    """Steps per episode; ``None``: until the reference ends."""
    hold_last_frame: bool = True
    """After the reference ends, keep its last frame as the target (else the episode is truncated)."""
    reset_noise_std: float = 0.0
    """Gaussian noise (rad) on the 23 hand joint angles of the initial state; evaluation trials use it
    so that seeds give distinct trials."""
    physics_perturbation: float = 0.0
    """Training under the perturbations a real grasp meets: at each reset the object's mass (and inertia) and every
    contact's friction are scaled by factors drawn uniformly from [1 − p, 1 + p] (the grasp search and ``evaluate
    --robustness`` check ±0.2), on the environment's private copy of the scene. Evaluation runs the nominal scene (0)."""

    def __post_init__(self):
        if not 0.0 <= self.physics_perturbation < 1.0:
            raise UserError(f"physics_perturbation must be in [0, 1), got {self.physics_perturbation}")


@dataclasses.dataclass(frozen=True)
class ObservationConfig:
    """What the policy observes beyond the state: the reference step's encoding, and the noise on it all."""

    time_encoding_dim: int = 8
    """Size of the sinusoidal encoding of the reference step (even)."""
    obs_noise_std: float = 0.0
    """Relative Gaussian noise on the hand joints and object kinematics of the observation
    (each value × (1 + N(0, std))); the paper's prior used 0.03."""

    def __post_init__(self):
        if self.time_encoding_dim % 2 or self.time_encoding_dim < 0:
            raise UserError(f"time_encoding_dim must be even and >= 0, got {self.time_encoding_dim}")


@dataclasses.dataclass(frozen=True)
class TerminationConfig:
    """When a manipulation episode ends early (MyoDex's failure conditions; the prior never terminates)."""

    terminate_object_error_m: float | None = 0.25
    """Terminate when the object is this far from its reference (MyoDex)."""
    terminate_wrist_object_m: float | None = 0.25
    """Terminate when the wrist is this far from the object (MyoDex)."""


@dataclasses.dataclass(frozen=True)
class TrackingConfig:
    """Settings of the tracking task, one config per part; the defaults are the paper's manipulation task."""

    mode: Literal["prior", "manipulation"] = "manipulation"
    """``prior``: reward R_demo only, no object termination; ``manipulation``: R_demo + R_obj (+ MyoDex terms)."""
    scene: SceneConfig = SceneConfig()
    """The simulated scene."""
    action: ActionConfig = ActionConfig()
    """The action and the controls it makes."""
    episode: EpisodeConfig = EpisodeConfig()
    """Starts, resets and lengths of episodes."""
    observation: ObservationConfig = ObservationConfig()
    """The observation's encoding and noise."""
    rewards: RewardConfig = RewardConfig()
    """Constants of the reward terms."""
    termination: TerminationConfig = TerminationConfig()
    """Early ends of manipulation episodes."""
    score: ScoreConfig = ScoreConfig()
    """What counts as a successful step (the paper's metrics)."""
    curriculum: CurriculumConfig = CurriculumConfig()
    """Help withdrawn over training: object assist, tightening termination (default: none)."""

    def with_fields(self, **fields: Any) -> TrackingConfig:
        """This config with fields of its parts set by their (unique) names, e.g. ``with_fields(mount="positioner",
        feedforward="cmc", mode="prior")``; a part's name sets the whole part."""
        parts: dict[str, dict[str, Any]] = {}
        top = {}
        for name, value in fields.items():
            part = _FIELD_PART.get(name)
            if part is None and name not in _TOP_FIELDS:
                raise UserError(f"TrackingConfig has no field {name!r}")
            if part is None:
                top[name] = value
            else:
                parts.setdefault(part, {})[name] = value
        for part, changes in parts.items():
            top[part] = dataclasses.replace(top.get(part, getattr(self, part)), **changes)
        return dataclasses.replace(self, **top)

    @staticmethod
    def migrate_fields(values: Mapping[str, Any]) -> dict[str, Any]:
        """A mapping of this config in its parts' layout from one that may be flat (run configs written before
        session 18 held every field at the top level): each field not of the top level moves into its part."""
        migrated = {name: value for name, value in values.items() if name not in _FIELD_PART}
        for name, value in values.items():
            part = _FIELD_PART.get(name)
            if part is not None:
                given = migrated.get(part, {})
                given = dataclasses.asdict(given) if dataclasses.is_dataclass(given) else dict(given)
                migrated[part] = {**given, name: value}
        return migrated


#: The parts of :class:`TrackingConfig` and the part each of their fields belongs to.
_TOP_FIELDS = tuple(f.name for f in dataclasses.fields(TrackingConfig))
_PART_NAMES = tuple(name for name in _TOP_FIELDS if name != "mode")
_FIELD_PART = {field.name: part for part in _PART_NAMES
               for field in dataclasses.fields(type(getattr(TrackingConfig(), part)))}
assert len(_FIELD_PART) == sum(len(dataclasses.fields(type(getattr(TrackingConfig(), part)))) for part in _PART_NAMES), \
    "a field name occurs in two parts of TrackingConfig"


#: What makes a task the paper's behaviour-prior task: R_demo only, random phases, 3% observation noise.
PRIOR_TASK = {"mode": "prior", "start": "random_phase", "obs_noise_std": 0.03}
#: The scene the residual policies that lift train on: the positioner arm mount with its actuators' reach,
#: grip contacts (what ``reference check`` and the grasp search score a reference on).
RESIDUAL_SCENE = SceneConfig(mount="positioner", contact="grip", mount_reach="actuators")


def task_scene(object_name: str, config: TrackingConfig, impairment: Any = None, glove: Any = None) -> mujoco.MjModel:
    """The shared scene of ``object_name`` with the task's mount, contacts, collision geometry and physics
    options (and ``impairment``, ``glove``)."""
    scene = config.scene
    return shared_scene(object_name, impairment, glove, scene.mount, scene.contact, scene.collision, scene.physics,
                        scene.mount_reach)


def check_mount_reach(reference: ReferenceMotion, config: TrackingConfig) -> None:
    """Refuse a reference whose grasp was solved for a wider-reaching arm mount than the task's (its
    carry would run into the task's joint limits), one line naming the flag."""
    solved_for = reference.provenance.get("executable_grasp", {}).get("mount_reach", "model")
    reach = config.scene.mount_reach
    if solved_for == "actuators" and reach != "actuators":
        raise UserError(f"{reference.name}: its grasp was solved for the arm mount's actuator reach (reference import "
                        f"--mount-reach actuators); this task's mount reach is {reach!r}: pass --mount-reach actuators")


def prior_config(**overrides: Any) -> TrackingConfig:
    """The paper's behaviour-prior task (:data:`PRIOR_TASK`)."""
    return TrackingConfig().with_fields(**{**PRIOR_TASK, **overrides})


def paper_config(**overrides: Any) -> TrackingConfig:
    """The paper's manipulation reward exactly: R_demo + R_obj, without MyoDex's lift bonus and without
    the termination penalty or charge (the 25 cm terminations stay: the paper takes MyoDex's set-up)."""
    paper_rewards = RewardConfig(lift_bonus_weight=0.0, termination_weight=0.0, charge_remaining_on_termination=False)
    return TrackingConfig().with_fields(**{"rewards": paper_rewards, **overrides})


def myodex_config(**overrides: Any) -> TrackingConfig:
    """Settings that reproduce MyoSuite 2.12.2's TrackEnv reward and termination."""
    myodex_rewards = RewardConfig(rotation_error="myosuite", wrist_object_weight=1.0, demo_weight=0.0)
    return TrackingConfig().with_fields(**{"rewards": myodex_rewards, "object_target": "reference_position",
                                           "arm_action": "absolute", **overrides})


def task_rewards(config: TrackingConfig) -> RewardConfig:
    """The reward constants in effect under ``config`` (the prior's turn the object terms off)."""
    weights = config.rewards
    if config.mode == "prior":
        return dataclasses.replace(weights, object_weight=0.0, wrist_object_weight=0.0, contact_bonus_weight=0.0,
                                   lift_bonus_weight=0.0, termination_weight=0.0)
    return weights
