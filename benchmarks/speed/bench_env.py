"""Environment speed, side by side: raw mj_step, TrackingEnv, MyoSuite's TrackEnv, the batched vec env.

Run: ``.venv/bin/python benchmarks/speed/bench_env.py [--steps N] [--rounds R] [--n-envs E]`` (same as
``exoglove bench env --json``); prints one JSON object. Results go into BENCHMARKS.md.
"""

import dataclasses
import json

import tyro

from exoglove.envs.speed import benchmark_env


@dataclasses.dataclass(frozen=True)
class Args:
    steps: int = 600
    """Control steps per measurement."""
    rounds: int = 3
    """Rounds (medians over them)."""
    n_envs: int = 16
    """Environments of the vec env."""


def main(args: Args) -> None:
    print(json.dumps(benchmark_env(args.steps, args.rounds, args.n_envs), indent=2))


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
