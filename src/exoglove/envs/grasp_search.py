"""Executable grasps found automatically: the grasp settings searched per recording, oracles in the loop,
and a grasp accepted only where it survives what another machine does to it.

The least-squares grasp solve (:mod:`exoglove.references.grasp`) stops after a fixed number of residual
evaluations, so a floating-point difference in its inputs (another CPU's rounding) can give another grasp:
jittering tomato 142853's keypoints by 1e-6 m flips its torque-PD oracle between 0% and 100%. A single
setting that passes on one machine is no evidence it passes on the next. This stage therefore:

1. builds the executable reference of every candidate in :data:`CANDIDATES` (twelve) (settings laid over
   the method's :data:`METHOD_GRASP`), in parallel processes, and scores each with the hand–object
   penetration and the kinematic-replay and torque-PD oracles of the method's scene
   (:func:`method_task`), and the muscle-level oracle (computed muscle control, the residual policy's
   feed-forward);
2. re-checks the candidates that pass under perturbations, :attr:`GraspSearchConfig.max_checked` at a time with
   the largest nominal margin first, until one holds (:func:`perturbations`): re-solved from
   keypoints and IK postures jittered by :attr:`GraspSearchConfig.keypoint_jitter_m` (as another CPU's
   rounding does), replayed with the object's mass and every contact's friction changed by ±20%;
3. keeps the candidate that passes every perturbation with the largest score: its *margin* (the
   smallest slack over all its runs — lift-phase success above its bound, penetration below its bound as
   a share of it: :meth:`CandidateScore.margin`)
   plus the healthy hand's CMC lift-phase success (postures whose holding torques the muscles make);
4. where none is accepted, builds each candidate that passed nominally but failed a perturbation again from the one
   grasp start its nominal grasp came from (:attr:`GraspSearchConfig.pin_grasp_starts`: a jittered re-solve can
   end in another start's minimum) and checks those as in 2;
5. builds the chosen candidate again with the thumb's holding torque asked of the grasp solve, at each of
   :attr:`GraspSearchConfig.thumb_torque_weights` (:mod:`exoglove.references.thumb_torque`), checks those
   that pass as in 2, and keeps one where it is accepted with a larger score (the CMC oracle's lift phase).

Each result is cached on disk by the digest of its inputs. The chosen settings and every candidate's
scores go into the reference's provenance (``grasp_search``), which ``exoglove reference check`` prints.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import json
import multiprocessing
import os
import time
from pathlib import Path

import mujoco
import numpy as np

from exoglove.config import from_dict
from exoglove.envs.oracles import cmc, replay, torque_pd
from exoglove.envs.perturbations import jittered, perturbed_model
from exoglove.files import atomic_path, digest
from exoglove.references.grasp import GraspConfig, grasp_frame, make_executable
from exoglove.references.grasp_config import GRASP_SEARCH_VERSION, METHOD_GRASP, GraspSearchConfig
from exoglove.references.motion import ReferenceMotion
from exoglove.references.penetration import measure_penetration
from exoglove.tasks.config import RESIDUAL_SCENE, TrackingConfig

#: The candidates (GraspConfig fields over the base), in the order they are listed: the default wrap; a power
#: wrap (contacts' centroid on the centre of mass, fingers started straight: the sugar boxes); a deeper squeeze
#: with heavier contacts (tomato 142926); the straddle of a lying can (started raised: chef 141841); every
#: phalanx a contact, started from the hand moved around the object (recordings whose retargeted hand sits
#: beside the object: sugar 20200903_104228); and their neighbours (a pinch-like start, every phalanx a
#: contact from where the human's hand was). Then the grasp frame that waits for the recorded hand with the
#: fingertips held to the human's (chef 20200820_135323, tomato 20200903_104428 pass only so; the power-wrap
#: variant, sugar 20200903_104157), and the object at rest where the simulator holds it until the grasp (8 of
#: the 22 development sequences start from a recorded pose that tips or rolls 7–56 mm in a second; sugar
#: 20200813_145951 passes only so). Two more were measured and dropped for adding no sequence (BENCHMARKS.md).
CANDIDATES: tuple[dict, ...] = (
    {},
    {"enclosure": "centroid", "grasp_starts": [0.0]},
    {"squeeze_m": 0.002, "contact_weight": 40.0},
    {"grasp_starts": [0.0], "grasp_start_lifts_m": [0.025], "squeeze_m": 0.0015, "contact_weight": 40.0},
    {"grasp_start_reach": [0.0, 0.5, 1.0], "human_contact_m": 0.1, "max_evaluations": 200, "contact_weight": 40.0},
    {"enclosure": "centroid", "grasp_starts": [0.0], "squeeze_m": 0.002, "contact_weight": 40.0},
    {"grasp_starts": [0.0, 0.35], "grasp_start_lifts_m": [0.0, 0.05], "contact_weight": 40.0},
    {"human_contact_m": 0.03, "squeeze_m": 0.0015},
    {"human_contact_m": 0.1, "max_evaluations": 200, "contact_weight": 40.0},
    {"grasp_waits_for_hand": True, "fingertip_weight": 2.0},
    {"grasp_waits_for_hand": True, "fingertip_weight": 2.0, "enclosure": "centroid", "grasp_starts": [0.0]},
    {"object_rests_until_grasp": True},
)


def method_task(mount_reach: str = METHOD_GRASP.mount_reach) -> TrackingConfig:
    """The scene the residual policies train on (:data:`~exoglove.tasks.config.RESIDUAL_SCENE`) with the
    grasp's mount reach: what the search scores a grasp on."""
    return TrackingConfig(scene=dataclasses.replace(RESIDUAL_SCENE, mount_reach=mount_reach))


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """One perturbed check of a candidate: a re-solve from jittered inputs, or a replay on changed physics."""

    name: str
    jitter_seed: int | None = None
    mass_scale: float = 1.0
    friction_scale: float = 1.0


#: Not a perturbation: the muscle-level oracle (CMC's lift phase) of a nominal build, run only for the candidates
#: that are accepted (it ranks them) or chosen (it is reported), the costliest of the checks.
CMC_CHECK = Perturbation("cmc")


def perturbations(config: GraspSearchConfig) -> list[Perturbation]:
    """The checks an accepted grasp passes: jittered re-solves, then the object's mass and the friction ±."""
    out = [Perturbation(f"jitter-{i}", jitter_seed=i) for i in range(config.jitter_replicas)]
    for sign in (-1, 1):
        out.append(Perturbation(f"mass{sign * config.mass_change:+.0%}", mass_scale=1 + sign * config.mass_change))
    for sign in (-1, 1):
        out.append(Perturbation(f"friction{sign * config.friction_change:+.0%}", friction_scale=1 + sign * config.friction_change))
    return out


def _lift(result: dict) -> float:
    lift = result["lift_success_rate"]
    return 0.0 if lift is None else float(lift)


def _oracles(reference: ReferenceMotion, task: TrackingConfig, model: mujoco.MjModel | None = None) -> dict:
    return {"replay": _lift(replay(reference, task, model=model)),
            "torque_pd": _lift(torque_pd(reference, config=task, model=model))}


def _evaluate(plain: ReferenceMotion, settings: dict, base: GraspConfig, search: GraspSearchConfig,
              check: Perturbation | None, nominal: ReferenceMotion | None = None) -> dict:
    """One candidate's nominal build (``check`` None), a re-solve from jittered inputs, or a replay of its
    ``nominal`` build on perturbed physics (run in a worker process); a JSON-able result (the nominal build's
    reference under ``reference``)."""
    start = time.perf_counter()
    grasp = from_dict(GraspConfig, settings, "candidate", base=base)
    task = method_task(grasp.mount_reach)
    if check is None or check.jitter_seed is not None:
        source = plain if check is None else jittered(plain, check.jitter_seed, search.keypoint_jitter_m)
        reference = make_executable(source, grasp)
        result = {"penetration_m": measure_penetration(reference).max_m, **_oracles(reference, task),
                  "keypoint_error_median_m": float(np.median(reference.retarget_error_m))}
        if check is None:
            result["reference"] = reference
    elif check == CMC_CHECK:
        result = {"cmc": _lift(cmc(nominal, task=task))}
    else:
        model = perturbed_model(nominal.object_name, task, check.mass_scale, check.friction_scale)
        result = {"penetration_m": measure_penetration(nominal).max_m, **_oracles(nominal, task, model)}
    return {**result, "seconds": round(time.perf_counter() - start, 2)}


@dataclasses.dataclass
class CandidateScore:
    """A candidate's settings and its nominal and perturbed results."""

    index: int
    settings: dict
    nominal: dict
    perturbed: dict[str, dict] = dataclasses.field(default_factory=dict)

    def passes(self, result: dict, search: GraspSearchConfig) -> bool:
        return (result["penetration_m"] <= search.max_penetration_m and result["replay"] >= search.min_replay_lift
                and result["torque_pd"] >= search.min_torque_pd_lift)

    def margin(self, search: GraspSearchConfig) -> float:
        """The smallest slack over the nominal and every perturbed run: each oracle's lift-phase success above
        its bound (replay, torque PD), and the penetration below its bound as a share of it; negative where
        a run fails."""
        return min(min(run["replay"] - search.min_replay_lift, run["torque_pd"] - search.min_torque_pd_lift,
                       (search.max_penetration_m - run["penetration_m"]) / search.max_penetration_m)
                   for run in [self.nominal, *self.perturbed.values()])

    def accepted(self, search: GraspSearchConfig) -> bool:
        """Passes nominally and under every perturbation."""
        return len(self.perturbed) == len(perturbations(search)) and self.margin(search) >= 0

    def score(self, search: GraspSearchConfig) -> float:
        """What the search maximises among accepted candidates: the margin plus the CMC oracle's lift phase."""
        return self.margin(search) + self.nominal.get("cmc", 0.0)

    def record(self, search: GraspSearchConfig) -> dict:
        nominal = {k: v for k, v in self.nominal.items() if k != "reference"}
        return {"index": self.index, "settings": self.settings, "nominal": nominal, "perturbed": self.perturbed,
                "margin": self.margin(search), "accepted": self.accepted(search)}


def _cache_folder(search: GraspSearchConfig) -> Path:
    if search.cache is not None:
        return Path(search.cache)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "exoglove" / "grasp-search"


def _plain_digest(plain: ReferenceMotion) -> str:
    hashed = hashlib.sha256()
    for array in (plain.keypoints_m, plain.hand_qpos, plain.object_pos_m, plain.object_quat_wxyz, plain.time_s):
        hashed.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
    return hashed.hexdigest()[:16]


class _Cache:
    """Candidate results on disk, keyed by the plain reference, the settings, the search's bounds and the check."""

    def __init__(self, search: GraspSearchConfig, plain: ReferenceMotion, base: GraspConfig):
        self.folder, self.plain, self.search, self.base = _cache_folder(search), _plain_digest(plain), search, base

    def key(self, settings: dict, check: Perturbation | None) -> str:
        fields = dataclasses.asdict(self.search)
        for name in ("workers", "cache", "max_checked", "thumb_torque_weights", "pin_grasp_starts"):  # none changes a result
            fields.pop(name)
        return digest(GRASP_SEARCH_VERSION, self.plain, dataclasses.asdict(self.base), settings, fields,
                      dataclasses.asdict(check) if check else None)

    def get(self, settings: dict, check: Perturbation | None) -> dict | None:
        key = self.key(settings, check)
        path = self.folder / f"{key}.json"
        if not path.is_file():
            return None
        try:
            result = json.loads(path.read_text())
            if check is None:
                result["reference"] = ReferenceMotion.load(self.folder / f"{key}.npz")
        except (OSError, ValueError):
            return None
        return result

    def put(self, settings: dict, check: Perturbation | None, result: dict) -> None:
        key = self.key(settings, check)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            if check is None:
                result["reference"].save(self.folder / f"{key}.npz")
            with atomic_path(self.folder / f"{key}.json") as tmp:
                Path(tmp).write_text(json.dumps({k: v for k, v in result.items() if k != "reference"}))
        except OSError:
            pass  # a cache that cannot be written only costs time


def _run_all(jobs: list[tuple], cache: _Cache,
             workers: int) -> list[dict]:
    """Results of ``jobs`` (cached ones read, the rest computed in ``workers`` processes), in order."""
    results: list[dict | None] = [cache.get(job[1], job[4]) for job in jobs]
    todo = [i for i, result in enumerate(results) if result is None]
    if workers <= 1 or len(todo) <= 1:
        for i in todo:
            results[i] = _evaluate(*jobs[i])
    else:
        with concurrent.futures.ProcessPoolExecutor(min(workers, len(todo)), mp_context=multiprocessing.get_context("fork")) as pool:
            for i, result in zip(todo, pool.map(_evaluate_job, [jobs[i] for i in todo])):
                results[i] = result
    for i in todo:
        cache.put(jobs[i][1], jobs[i][4], results[i])
    return results


def _evaluate_job(job: tuple) -> dict:
    return _evaluate(*job)


@dataclasses.dataclass(frozen=True)
class SearchResult:
    """The chosen executable reference (its provenance records the search) and the candidates' scores."""

    reference: ReferenceMotion
    candidates: list[CandidateScore]
    chosen: CandidateScore
    executable: bool
    seconds: float


def _scored(plain: ReferenceMotion, settings: list[dict], base: GraspConfig, search: GraspSearchConfig, cache: _Cache,
            first_index: int = 0) -> list[CandidateScore]:
    """The nominal builds of ``settings``, scored (their indices from ``first_index``)."""
    nominal = _run_all([(plain, s, base, search, None) for s in settings], cache, search.workers)
    return [CandidateScore(first_index + i, s, r) for i, (s, r) in enumerate(zip(settings, nominal))]


def _perturb(plain: ReferenceMotion, batch: list[CandidateScore], base: GraspConfig, search: GraspSearchConfig,
             cache: _Cache) -> None:
    """Every perturbed check of each candidate in ``batch``, in parallel."""
    pairs = [(c, check) for c in batch for check in perturbations(search)]
    jobs = [(plain, c.settings, base, search, check, c.nominal["reference"]) for c, check in pairs]
    for (candidate, check), result in zip(pairs, _run_all(jobs, cache, search.workers)):
        candidate.perturbed[check.name] = result


def _pinned(scores: list[CandidateScore], base: GraspConfig, search: GraspSearchConfig) -> list[dict]:
    """The settings of each candidate that passed nominally but not every perturbation and tried several grasp starts,
    with the start its nominal grasp came from as its only one (:attr:`GraspSearchConfig.pin_grasp_starts`)."""
    out = []
    for c in scores:
        starts = len(from_dict(GraspConfig, c.settings, "candidate", base=base).grasp_start_combinations)
        if starts > 1 and c.perturbed and not c.accepted(search) and c.passes(c.nominal, search):
            pinned = {**c.settings, **c.nominal["reference"].provenance["executable_grasp"]["grasp_start"]}
            out += [pinned] if pinned not in out else []
    return out


def _checked(plain: ReferenceMotion, settings: list[dict], base: GraspConfig, search: GraspSearchConfig, cache: _Cache,
             first_index: int) -> list[CandidateScore]:
    """The nominal builds of ``settings``, scored, and the perturbed checks of those that pass nominally."""
    scores = _scored(plain, settings, base, search, cache, first_index)
    _perturb(plain, [c for c in scores if c.passes(c.nominal, search)], base, search, cache)
    return scores


def _choose(plain: ReferenceMotion, scores: list[CandidateScore], base: GraspConfig, search: GraspSearchConfig,
            cache: _Cache) -> CandidateScore:
    """The accepted candidate with the largest score (the muscle-level oracle run for those that lack it) or, where
    none is accepted, the fallback: the checked candidate with the largest margin."""
    accepted = [c for c in scores if c.accepted(search)]
    checked = [c for c in scores if c.perturbed] or scores  # a candidate never perturbed is no fallback beside one that was
    fallback = max(checked, key=lambda c: (c.passes(c.nominal, search), c.margin(search), -c.nominal["penetration_m"], -c.index))
    muscle = [c for c in accepted or [fallback] if "cmc" not in c.nominal]
    jobs = [(plain, c.settings, base, search, CMC_CHECK, c.nominal["reference"]) for c in muscle]
    for candidate, result in zip(muscle, _run_all(jobs, cache, search.workers)):
        candidate.nominal["cmc"] = result["cmc"]
    return max(accepted, key=lambda c: (c.score(search), -c.index)) if accepted else fallback


def search_grasp(plain: ReferenceMotion, base: GraspConfig = METHOD_GRASP, search: GraspSearchConfig = GraspSearchConfig(),
                 candidates: tuple[dict, ...] = CANDIDATES) -> SearchResult:
    """Search ``plain``'s (a keypoint-IK reference's) executable grasp over ``candidates`` laid over ``base``
    (see the module docstring). Where no candidate passes every perturbation, the one with the largest margin is returned
    with ``executable`` false (its provenance says so). A recording without a grasp to build raises
    :class:`~exoglove.references.grasp.GraspRefused`."""
    start = time.perf_counter()
    cache = _Cache(search, plain, base)
    settings = [dict(c) for c in candidates]
    # A recording that cannot be grasped is refused by the first build, before the processes start.
    grasp_frame(plain, from_dict(GraspConfig, settings[0], "candidate", base=base))
    scores = _scored(plain, settings, base, search, cache)
    passing = sorted((c for c in scores if c.passes(c.nominal, search)), key=lambda c: -c.margin(search))
    for first in range(0, len(passing), search.max_checked):  # the best first, the next ones only if none holds
        batch = passing[first:first + search.max_checked]
        _perturb(plain, batch, base, search, cache)
        if any(c.accepted(search) for c in batch):
            break
    if search.pin_grasp_starts and not any(c.accepted(search) for c in scores):
        scores += _checked(plain, _pinned(scores, base, search), base, search, cache, first_index=len(scores))
    chosen = _choose(plain, scores, base, search, cache)
    # The chosen grasp again with the thumb's holding torque asked of the solve: built so, CMC carries grasps it drops
    # as they are (BENCHMARKS.md, session 20: tomato 142853 0 -> 100%, sugar 20200813_150024 0 -> 88% at weight 0.3).
    scores += _checked(plain, [{**chosen.settings, "thumb_torque_weight": w} for w in search.thumb_torque_weights],
                       base, search, cache, first_index=len(scores))
    chosen = _choose(plain, scores, base, search, cache)
    accepted = [c for c in scores if c.accepted(search)]
    seconds = time.perf_counter() - start
    reference = chosen.nominal["reference"]
    record = {"chosen": chosen.index, "settings": chosen.settings, "executable": bool(accepted), "seconds": round(seconds, 1),
              "bounds": {"max_penetration_m": search.max_penetration_m, "min_replay_lift": search.min_replay_lift,
                         "min_torque_pd_lift": search.min_torque_pd_lift},
              "perturbations": [dataclasses.asdict(p) | {"keypoint_jitter_m": search.keypoint_jitter_m}
                                if p.jitter_seed is not None else dataclasses.asdict(p) for p in perturbations(search)],
              "candidates": [c.record(search) for c in scores]}
    reference = dataclasses.replace(reference, provenance={**reference.provenance, "grasp_search": record})
    return SearchResult(reference, scores, chosen, bool(accepted), seconds)


def search_stage(base: GraspConfig = METHOD_GRASP, search: GraspSearchConfig = GraspSearchConfig(),
                 candidates: tuple[dict, ...] = CANDIDATES):
    """The grasp stage of an import that searches (:func:`search_grasp`; the fixed-settings one is
    :func:`exoglove.references.importing.settings_stage`): a function from a retargeted reference to the chosen
    executable one."""
    return lambda reference: search_grasp(reference, base, search, candidates).reference
