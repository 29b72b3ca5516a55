"""Short videos of an episode, rendered offscreen with MuJoCo and encoded as WebM (VP8).

Every frame shows the whole MyoHand (all geom groups: skin and bones, not only the tendons), framed on
the wrist and the object by a camera that follows them, with the reference object pose drawn as a
translucent green ghost.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import mujoco
import numpy as np

from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import Policy
from exoglove.sim.render import add_ghost, all_groups_option, hand_and_object_camera, renderable
from exoglove.sim.scene import subtree_geoms


class EpisodeRenderer:
    """Renders the state of a :class:`TrackingEnv` (hand, object, reference ghost) at ``width`` × ``height``,
    with or without shadows (software rendering, osmesa: a frame with them takes 1.2–2 s here, 0.33 s without).

    The environment's model is not changed (a copy renders when its offscreen buffer is too small).
    """

    def __init__(self, env: TrackingEnv, width: int = 640, height: int = 480, shadows: bool = True):
        self.env = env
        self.model = renderable(env.model, width, height)
        self.renderer = mujoco.Renderer(self.model, height=height, width=width)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        self.option = all_groups_option()
        self.ghost = mujoco.MjData(env.model)
        self.object_geoms = subtree_geoms(env.model, env.reference.object_name)

    def _scene(self, **camera: float) -> None:
        env = self.env
        mujoco.mj_forward(env.model, env.data)
        self.ghost.qpos[:] = env.reference_qpos()
        mujoco.mj_kinematics(env.model, self.ghost)
        view = hand_and_object_camera(env.model, env.data, env.reference.object_name, **camera)
        self.renderer.update_scene(env.data, camera=view, scene_option=self.option)
        add_ghost(self.renderer.scene, env.model, self.ghost, self.object_geoms)

    def frame(self, **camera: float) -> np.ndarray:
        """(height, width, 3) uint8 image of the current state; ``camera``: settings of
        :func:`~exoglove.sim.render.hand_and_object_camera` other than its defaults (e.g. ``azimuth_deg``)."""
        self._scene(**camera)
        return self.renderer.render().copy()

    def segmentation(self) -> np.ndarray:
        """(height, width) geom id per pixel of the current state (−1: background or a decoration)."""
        self._scene()
        self.renderer.enable_segmentation_rendering()
        try:
            ids = self.renderer.render()
        finally:
            self.renderer.disable_segmentation_rendering()
        return np.where(ids[..., 1] == mujoco.mjtObj.mjOBJ_GEOM, ids[..., 0], -1)

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()


def record_episode(env: gym.Env, policy: Policy, path: str | Path, seed: int = 0, seconds: float = 3.0,
                   fps: int = 10, width: int = 640, height: int = 480, shadows: bool = False) -> Path:
    """Play one episode from ``seed`` and write the first ``seconds`` as a WebM video at ``fps`` (without shadows
    unless ``shadows``: they make a software-rendered frame 3.5–6× slower)."""
    tracking = env.unwrapped
    every = max(int(round(1.0 / (fps * tracking.dt))), 1)
    frames_left = max(int(seconds * fps), 1)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.stem + ".part" + path.suffix)
    observation, _ = env.reset(seed=seed)
    renderer = EpisodeRenderer(tracking, width, height, shadows)
    try:
        with imageio.get_writer(partial, format="FFMPEG", fps=fps, codec="libvpx", macro_block_size=16,
                                output_params=["-b:v", "1200k"]) as writer:
            step, done = 0, False
            while not done and frames_left > 0:
                if step % every == 0:
                    writer.append_data(renderer.frame())
                    frames_left -= 1
                observation, _, terminated, truncated, _ = env.step(policy(observation))
                done, step = terminated or truncated, step + 1
    finally:
        renderer.close()
    partial.replace(path)
    return path
