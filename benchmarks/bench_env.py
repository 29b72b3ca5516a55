"""Environment speed, side by side: raw mj_step, TrackingEnv, MyoSuite's TrackEnv, the batched vec env.

Run: ``.venv/bin/python benchmarks/bench_env.py [--steps N] [--rounds R]`` (same as
``exoglove bench env --json``); prints one JSON object. Results go into BENCHMARKS.md.
"""

import argparse
import json

from exoglove.envs.speed import benchmark_env

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--n-envs", type=int, default=16)
    args = parser.parse_args()
    print(json.dumps(benchmark_env(args.steps, args.rounds, args.n_envs), indent=2))
