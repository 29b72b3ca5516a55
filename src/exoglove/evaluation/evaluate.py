"""``exoglove evaluate``: the paper's Table I for a trained run (30 deterministic trials per reference)."""

from __future__ import annotations

import json
from pathlib import Path

from exoglove.envs.tracking import TrackingEnv
from exoglove.evaluation.trials import evaluation_config, load_run_policy, run_trials, summarize
from exoglove.references.motion import ReferenceMotion
from exoglove.training.runs import RunFolder


def evaluate_run(run_dir: str | Path, trials: int = 30, first_seed: int = 0) -> dict:
    """Success rate (mean, std, per trial) of the run's policy on each of its references.

    The result is also written to ``RUN_DIR/evaluation.json``. With one reference the object's
    summary is the top level; with several, they are listed under ``references``.
    """
    folder = RunFolder(run_dir)
    config = folder.load_config()
    policy, env_steps = load_run_policy(folder.path)
    summaries = []
    for path in config.references:
        reference = ReferenceMotion.load(path)
        env = TrackingEnv(reference, evaluation_config(config.tracking))
        summary = summarize(run_trials(env, policy, trials, first_seed))
        summaries.append({"object": reference.object_name, "reference": reference.name, **summary,
                          "env_steps": env_steps})
    result = summaries[0] if len(summaries) == 1 else {"references": summaries, "env_steps": env_steps}
    (folder.path / "evaluation.json").write_text(json.dumps(result, indent=2))
    return result
