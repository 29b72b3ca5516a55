"""``exoglove evaluate --robustness``: a policy's success under a fixed set of perturbations a real grasp meets.

Each perturbation changes one thing and plays the run's usual deterministic trials (seeds 0..trials-1). The
physical ones and the jitter are the grasp search's own (:func:`exoglove.envs.grasp_search.perturbations` at
the :class:`~exoglove.references.grasp_config.GraspSearchConfig` defaults), so a policy is checked against what
its reference was accepted under:

- ``mass-20%`` / ``mass+20%``: the object's mass and inertia;
- ``friction-20%`` / ``friction+20%``: every contact's friction;
- ``observation-noise``: Gaussian noise of 3% (the prior's) on every observation;
- ``reference-jitter``: the reference re-imported as another machine would make it — the keypoint IK solved
  again and the grasp rebuilt with the settings it records, from keypoints jittered by the search's 10 µm
  (references without an executable grasp are jittered only).

Nothing changes the reference the policy is scored against except ``reference-jitter``, which scores it against
the rebuilt reference (that is the point: the grasp a policy meets on another machine).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from exoglove.envs.grasp_search import perturbations
from exoglove.envs.perturbations import perturbed_model
from exoglove.envs.tracking import TrackingEnv
from exoglove.envs.trials import RATES, evaluation_config, in_processes, run_trials, summarize
from exoglove.envs.variants import KEYPOINT_JITTER_M, rebuilt_reference
from exoglove.files import write_json
from exoglove.references.grasp_config import GraspSearchConfig
from exoglove.references.motion import ReferenceMotion
from exoglove.tasks.config import PRIOR_TASK
from exoglove.training.policies import load_run_policy
from exoglove.training.runs import RunFolder

#: The search's physical perturbations (object mass, friction), by name.
PHYSICAL = {p.name: p for p in perturbations(GraspSearchConfig(jitter_replicas=0))}
#: Observation noise (relative standard deviation), the behaviour prior's.
OBSERVATION_NOISE = PRIOR_TASK["obs_noise_std"]
#: The perturbations, in the order they are reported.
PERTURBATIONS = (*PHYSICAL, "observation-noise", "reference-jitter")


def _environment(reference: ReferenceMotion, config, perturbation: str) -> TrackingEnv:
    task = evaluation_config(config.tracking)
    if perturbation in PHYSICAL:
        change = PHYSICAL[perturbation]
        return TrackingEnv(reference, task, model=perturbed_model(reference.object_name, task, change.mass_scale,
                                                                  change.friction_scale))
    if perturbation == "observation-noise":
        return TrackingEnv(reference, task.with_fields(obs_noise_std=OBSERVATION_NOISE))
    return TrackingEnv(rebuilt_reference(reference), task)


def _perturbed_row(run_dir: str, which: str, path: str, perturbation: str, trials: int) -> dict:
    """The run's policy on one reference under one perturbation (what :func:`in_processes`' workers call)."""
    config = RunFolder(run_dir).load_config()
    policy = load_run_policy(run_dir, which)[0]
    summary = summarize(run_trials(_environment(ReferenceMotion.load(path), config, perturbation), policy, trials))
    return {key: summary[key] for key in RATES} | {"physics_diverged": summary["physics_diverged"]}


def evaluate_robustness(run_dir: str | Path, trials: int = 30, which: str = "final") -> dict:
    """Success and lift-phase success (2.5 cm and 1 cm) of the run's policy on each of its references under each
    of :data:`PERTURBATIONS`, one (reference, perturbation) per worker process at a time (``in_processes``: each
    row's trials are its seeds', so the result does not depend on the split); written to ``RUN_DIR/robustness.json``."""
    folder = RunFolder(run_dir)
    config = folder.load_config()
    _, env_steps, model = load_run_policy(folder.path, which)
    calls = [(str(folder.path), which, path, perturbation, trials) for path in config.references for perturbation in PERTURBATIONS]
    rows = iter(in_processes(_perturbed_row, calls))
    references = []
    for path in config.references:
        reference = ReferenceMotion.load(path)
        references.append({"object": reference.object_name, "reference": reference.name,
                           "perturbations": {perturbation: next(rows) for perturbation in PERTURBATIONS}})
    result = {"model": model, "env_steps": env_steps, "trials": trials, "references": references,
              "settings": {"physical": {name: dataclasses.asdict(p) for name, p in PHYSICAL.items()},
                           "observation_noise": OBSERVATION_NOISE, "keypoint_jitter_m": KEYPOINT_JITTER_M}}
    write_json(folder.path / "robustness.json", result)
    return result


def describe_robustness(result: dict) -> list[str]:
    """Lines for a person: per reference and perturbation, success and lift-phase success at 2.5 cm and 1 cm."""
    from exoglove.evaluation.recovery import percent

    lines = [f"policy: {result['model']}, {result['env_steps']} env steps, {result['trials']} trials per perturbation"]
    for reference in result["references"]:
        for name, rates in reference["perturbations"].items():
            lines.append(f"{reference['reference']} {name}: success {percent(rates['success_rate']['mean'])}, lift-phase "
                         f"{percent(rates['lift_success_rate']['mean'])}; at 1 cm {percent(rates['success_rate_1cm']['mean'])} / "
                         f"{percent(rates['lift_success_rate_1cm']['mean'])}")
    return lines
