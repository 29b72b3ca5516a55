"""Seconds of a glove run's condition evaluation (healthy, impaired, assisted, each with its floors) in one process
and spread over two spawned workers (``envs.trials.play``), and whether both give the same trials.

    .venv/bin/python benchmarks/speed/bench_evaluation_workers.py [GLOVE_RUN] [TRIALS]

Writes into copies of the run (``evaluate_conditions`` writes ``conditions.json`` beside the policy). Found (session
16, idle 2-vCPU EPYC, the demo's glove run, 10 trials; BENCHMARKS.md "Session 16"): 53.5 s vs 42.3 s (0.79x), the
same trials, floors and series.
"""
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from exoglove.evaluation.conditions import SERIES_FILE, evaluate_conditions

if __name__ == "__main__":  # the workers are spawned: they import this file
    run = Path(sys.argv[1] if len(sys.argv) > 1 else "models/glove/005_tomato_soup_can/005_tomato_soup_can-20200709_142853")
    trials = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    scratch = Path(tempfile.mkdtemp(prefix="bench-eval-"))
    results, seconds = {}, {}
    for workers in (1, 2):
        copy = scratch / f"workers-{workers}"
        shutil.copytree(run, copy)
        start = time.perf_counter()
        results[workers] = evaluate_conditions(copy, trials, workers=workers)
        seconds[workers] = time.perf_counter() - start
    one, two = (np.load(scratch / f"workers-{w}" / SERIES_FILE) for w in (1, 2))
    same = (json.dumps(results[1], sort_keys=True) == json.dumps(results[2], sort_keys=True)
            and all(np.array_equal(one[k], two[k]) for k in one.files))
    print(f"one process {seconds[1]:.1f} s, two workers {seconds[2]:.1f} s ({seconds[2] / seconds[1]:.2f}x); same trials: {same}")
    shutil.rmtree(scratch)
