"""How fast does the glove task's vec env step, batched (one frozen-hand evaluation per chunk, the task half
batched) against the per-environment path it had before (each environment's own ``step``, the hand policy
called once per environment)?

    .venv/bin/python benchmarks/speed/bench_glove.py [--hand models/manipulation/005_tomato_soup_can/005_tomato_soup_can-20200709_142853]
        [--n-envs 16] [--steps 200] [--repeats 3] [--json]

Both paths step the same environments (the hand run's reference and task, sarcopenia, the hand's task's glove)
with the same random glove actions, alternating, ``repeats`` times each; prints env steps/s of each and their
ratio (median over repeats). Found (session 12, BENCHMARKS.md "Glove task batched"): see there.
"""

from __future__ import annotations

import dataclasses
import json
import statistics
import time
from pathlib import Path

import numpy as np
import torch
import tyro

from exoglove.envs.glove import GloveEnv
from exoglove.envs.vector import BatchedTrackingVecEnv
from exoglove.references.motion import ReferenceMotion
from exoglove.sim.impairment import load_impairment
from exoglove.training.policies import load_run_policy
from exoglove.training.runs import RunFolder
from exoglove.training.tasks import GloveTask, glove_run_settings


@dataclasses.dataclass(frozen=True)
class Args:
    hand: Path = Path("models/manipulation/005_tomato_soup_can/005_tomato_soup_can-20200709_142853")
    """Manipulation run whose policy drives the hand."""
    n_envs: int = 16
    """Environments of the vec env."""
    steps: int = 200
    """Vec steps per measurement."""
    repeats: int = 3
    """Measurements per path (alternating)."""
    json: bool = False
    """Print one JSON object."""


class _PerEnvironmentGlove(GloveEnv):
    """The glove task as it stepped before batching: its own ``step`` per environment."""

    batchable_step = False


def _rate(vec: BatchedTrackingVecEnv, actions: np.ndarray) -> float:
    vec.seed(0)
    vec.reset()
    start = time.perf_counter()
    for action in actions:
        vec.step(action)
    return len(actions) * vec.num_envs / (time.perf_counter() - start)


def main(args: Args) -> None:
    torch.set_num_threads(GloveTask().settings.ppo.torch_threads)  # as training runs (PPOConfig.torch_threads)
    hand = RunFolder(args.hand).load_config()
    policy, _, _ = load_run_policy(args.hand)
    glove = glove_run_settings(hand.task, GloveTask())
    reference = ReferenceMotion.load(hand.references[0])
    tracking, impairment = glove.tracking(hand.tracking), load_impairment("sarcopenia")
    per_env_policy = lambda observation: policy(observation)  # noqa: E731  (no batch(): one call per environment)
    vecs = {"batched": BatchedTrackingVecEnv([lambda: GloveEnv(reference, tracking, policy, impairment, glove.glove)] * args.n_envs),
            "per_environment": BatchedTrackingVecEnv(
                [lambda: _PerEnvironmentGlove(reference, tracking, per_env_policy, impairment, glove.glove)] * args.n_envs)}
    actions = np.random.default_rng(0).uniform(-1, 1, (args.steps, args.n_envs, 3 + len(glove.glove.extra_cables))).astype(np.float32)
    rates = {name: [] for name in vecs}
    for _ in range(args.repeats):
        for name, vec in vecs.items():
            rates[name].append(_rate(vec, actions))
    result = {name: statistics.median(values) for name, values in rates.items()}
    result.update(ratio=result["batched"] / result["per_environment"], batched_path=vecs["batched"].batched,
                  n_envs=args.n_envs, steps=args.steps, repeats=args.repeats, threads=vecs["batched"].n_threads)
    for vec in vecs.values():
        vec.close()
    print(json.dumps(result) if args.json else
          f"glove vec env, {args.n_envs} envs: batched {result['batched']:.0f} env steps/s, per environment "
          f"{result['per_environment']:.0f} env steps/s, ratio {result['ratio']:.2f}")


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
