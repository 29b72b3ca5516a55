"""Short videos of an episode, rendered offscreen with MuJoCo and encoded as WebM (VP8)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import mujoco

from exoglove.evaluation.trials import Policy
from exoglove.sim.scene import OBJECT_CAMERA


def record_episode(env: gym.Env, policy: Policy, path: str | Path, seed: int = 0, seconds: float = 3.0,
                   fps: int = 10, width: int = 320, height: int = 240) -> Path:
    """Play one episode from ``seed`` and write the first ``seconds`` as a WebM video at ``fps``."""
    tracking = env.unwrapped
    model = tracking.model
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    every = max(int(round(1.0 / (fps * tracking.dt))), 1)
    frames_left = max(int(seconds * fps), 1)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    observation, _ = env.reset(seed=seed)
    with mujoco.Renderer(model, height=height, width=width) as renderer, \
            imageio.get_writer(path, format="FFMPEG", fps=fps, codec="libvpx", macro_block_size=16,
                               output_params=["-b:v", "600k"]) as writer:
        step, done = 0, False
        while not done and frames_left > 0:
            if step % every == 0:
                mujoco.mj_forward(model, tracking.data)
                renderer.update_scene(tracking.data, camera=OBJECT_CAMERA)
                writer.append_data(renderer.render())
                frames_left -= 1
            observation, _, terminated, truncated, _ = env.step(policy(observation))
            done, step = terminated or truncated, step + 1
    return path
