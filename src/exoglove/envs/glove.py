"""``GloveEnv``: the glove controller learns while a frozen hand policy drives the impaired hand.

The glove policy sees the tracking observation and earns the tracking reward (the paper aligns both
agents' objectives this way). Its 3 actions in [−1, 1] become the commands [0, 1] of the contraction,
extension and thumb actuators as ``clip(a, 0, 1)``: action 0 (and any negative action) is "no pull",
so an untrained or zero glove policy leaves the impaired hand as it is; the hand's 45 actions come
from the frozen manipulation policy on the same observation.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import gymnasium as gym
import mujoco
import numpy as np

from exoglove.envs.tracking import TrackingEnv
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.glove import GloveConfig, glove_actuators
from exoglove.sim.impairment import Impairment
from exoglove.tasks.config import TrackingConfig, task_scene
from exoglove.tasks.curriculum import CurriculumConfig

HandPolicy = Callable[[np.ndarray], np.ndarray]


class GloveEnv(TrackingEnv):
    """Tracking task on the impaired hand with the exoglove; the action is the glove's.

    ``info`` adds ``glove_force_n`` (summed cable pull), ``<actuator>_force_n`` per cable
    (``glove_contraction``, ``glove_extension``, ``glove_thumb``), ``glove_power_w`` (mechanical power
    the cables deliver, positive when they shorten under load) and ``reward_glove_effort`` (the
    effort term, ``RewardConfig.glove_effort_weight`` × summed force, included in the reward).

    Args:
        reference: The motion to follow.
        config: Task settings (those the hand policy was trained with).
        hand_policy: The frozen hand policy: observation -> 45 normalised hand actions.
        impairment: The muscle weakness.
        glove: The glove design.
    """

    def __init__(self, reference: ReferenceMotion, config: TrackingConfig, hand_policy: HandPolicy,
                 impairment: Impairment, glove: GloveConfig = GloveConfig(), model: mujoco.MjModel | None = None):
        model = model if model is not None else task_scene(reference.object_name, config, impairment, glove)
        # the hand policy's training curriculum is over: the glove is trained without object assist
        super().__init__(reference, dataclasses.replace(config, curriculum=CurriculumConfig()), model=model,
                         impairment=impairment)
        self._actuator_names = glove_actuators(glove)
        if [self.model.actuator(i).name for i in self._index.glove] != list(self._actuator_names):
            raise ValueError(f"GloveEnv needs a scene with the glove's actuators {', '.join(self._actuator_names)}")
        self.hand_policy = hand_policy
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(self._actuator_names),), np.float32)
        self._tendons = self.model.actuator_trnid[self._index.glove, 0]
        self._last_observation: np.ndarray | None = None

    def at_rest(self) -> None:
        """No hand-at-rest floor: the glove's zero action (no pull) is its floor, the hand policy running."""
        return None

    def _observation(self) -> np.ndarray:
        self._last_observation = super()._observation()
        return self._last_observation

    @property
    def last_observation(self) -> np.ndarray:
        """The observation the hand policy acts on next (the one the last step or reset returned)."""
        return self._last_observation

    def apply_action(self, action: np.ndarray, hand_action: np.ndarray | None = None) -> None:
        """Hand actions from the frozen policy (``hand_action``: already computed for the last observation,
        as a vec env does for all its environments at once), glove commands ``clip(action, 0, 1)`` (0: no pull)."""
        super().apply_action(self.hand_policy(self._last_observation) if hand_action is None else hand_action)
        self.data.ctrl[self._index.glove] = np.clip(action, 0.0, 1.0)

    @classmethod
    def prepare_chunk_actions(cls, envs: list[GloveEnv], actions: np.ndarray) -> list[tuple]:
        """Each environment's glove action with its frozen hand's action, computed for all ``envs`` in one call (one
        network evaluation for the chunk) when they share one hand policy with a ``batch`` method; otherwise each
        environment calls its own policy."""
        policy = envs[0].hand_policy
        if not hasattr(policy, "batch") or any(env.hand_policy is not policy for env in envs):
            return super().prepare_chunk_actions(envs, actions)
        hands = policy.batch(np.stack([env.last_observation for env in envs]))
        return list(zip(actions, hands))

    def finish_step(self, observation: np.ndarray, reward: float, info: dict) -> float:
        """Keep the observation for the hand policy; the cables' forces and power, and the effort term."""
        self._last_observation = observation
        forces = self.data.actuator_force[self._index.glove]
        info["glove_force_n"] = float(-forces.sum())
        info["glove_power_w"] = float(forces @ self.data.ten_velocity[self._tendons])
        for name, force in zip(self._actuator_names, forces):
            info[f"{name}_force_n"] = float(-force)
        effort = self.reward_weights.glove_effort_weight * info["glove_force_n"]
        info["reward_glove_effort"] = effort
        return reward + effort if not info["physics_diverged"] else reward
