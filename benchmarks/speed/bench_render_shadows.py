"""Seconds per software-rendered (osmesa) video frame with and without shadows, on a committed glove's healthy episode.

    MUJOCO_GL=osmesa .venv/bin/python benchmarks/speed/bench_render_shadows.py [GLOVE_RUN]

Found (session 15, BENCHMARKS.md "A demo that lifts"): 1.2–2.0 s a 640×480 frame with shadows, 0.33–0.35 s without — the
demo report's 112 s were its three videos, which now render without shadows.
"""
import sys
import time

import numpy as np

from exoglove.evaluation.conditions import load_glove_run
from exoglove.evaluation.videos import EpisodeRenderer

run = sys.argv[1] if len(sys.argv) > 1 else "models/glove/005_tomato_soup_can/005_tomato_soup_can-20200709_142853"
env, _ = load_glove_run(run).setups["healthy"]()
env.reset(seed=0)
for shadows in (True, False):
    renderer = EpisodeRenderer(env.unwrapped, shadows=shadows)
    times = []
    for _ in range(3):
        start = time.perf_counter()
        renderer.frame()
        times.append(time.perf_counter() - start)
    renderer.close()
    print(f"shadows={shadows}: {np.median(times):.3f} s per frame (3 frames: {np.round(times, 3).tolist()})")
