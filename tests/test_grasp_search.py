"""The automatic grasp search (``exoglove.envs.grasp_search``) and recordings that cannot be used: refused
with their reason, never an internal error, a batch going on past them."""

import dataclasses
import json
import time

import numpy as np
import pytest

from cli_runner import exoglove
from exoglove.envs.grasp_search import (CANDIDATES, CandidateScore, GraspSearchConfig, Perturbation,
                                        method_task, perturbations, search_grasp)
from exoglove.envs.perturbations import jittered, perturbed_model
from exoglove.references.grasp import GraspRefused, grasp_frame
from exoglove.references.grasp_config import METHOD_GRASP
from exoglove.references.importing import import_references, import_summary, settings_stage
from exoglove.references.motion import ReferenceMotion
from exoglove.references.penetration import MAX_PENETRATION_M
from exoglove.references.thumb_torque import unmet_share_at_grasp
from exoglove.tasks.schedule import schedule_reference

pytestmark = pytest.mark.slow  # searches grasps (many builds and oracle runs)


@pytest.fixture(scope="module")
def plain_tomato(searched_tomato):
    return searched_tomato[0].reference


def test_perturbed_model_scales_the_objects_mass_and_every_friction(plain_tomato):
    from exoglove.tasks.config import task_scene

    task = method_task()
    shared = task_scene(plain_tomato.object_name, task)
    root = shared.body(plain_tomato.object_name).id
    mass, friction = float(shared.body_subtreemass[root]), shared.geom_friction[:, 0].copy()
    heavy = perturbed_model(plain_tomato.object_name, task, 1.2, 0.8)
    subtree = [b for b in range(shared.nbody) if shared.body_rootid[b] == shared.body_rootid[root] and b >= root]
    assert sum(heavy.body_mass[b] for b in subtree) == pytest.approx(1.2 * mass) and mass > 0.3  # the YCB can, 0.349 kg
    np.testing.assert_allclose(heavy.geom_friction[:, 0], 0.8 * friction)
    hand = shared.body("lunate").id
    assert heavy.body_mass[hand] == shared.body_mass[hand]  # only the object is heavier
    assert float(shared.body_subtreemass[root]) == mass and sum(shared.body_mass[b] for b in subtree) == pytest.approx(mass)


def test_jitter_is_seeded_and_of_the_size_asked(plain_tomato):
    a, b = jittered(plain_tomato, 0, 1e-5), jittered(plain_tomato, 0, 1e-5)
    np.testing.assert_array_equal(a.keypoints_m, b.keypoints_m)
    change = a.keypoints_m - plain_tomato.keypoints_m
    assert 0.5e-5 < change.std() < 2e-5 and np.abs(a.hand_qpos - plain_tomato.hand_qpos).max() < 1e-4
    assert not np.array_equal(jittered(plain_tomato, 1, 1e-5).keypoints_m, a.keypoints_m)


def _run(penetration_m=0.002, replay=1.0, torque_pd=1.0, cmc=0.0):
    return {"penetration_m": penetration_m, "replay": replay, "torque_pd": torque_pd, "cmc": cmc}


def test_a_candidate_is_accepted_only_when_every_perturbed_run_passes_and_the_margin_is_the_worst_run():
    search = GraspSearchConfig(jitter_replicas=1)
    checks = [p.name for p in perturbations(search)]
    assert checks == ["jitter-0", "mass-20%", "mass+20%", "friction-20%", "friction+20%"]
    good = CandidateScore(0, {}, _run(cmc=0.3), {name: _run() for name in checks})
    assert good.accepted(search) and good.margin(search) == pytest.approx(0.1) and good.score(search) == pytest.approx(0.4)
    edge = CandidateScore(1, {}, _run(), {**{name: _run() for name in checks}, "mass+20%": _run(torque_pd=0.82)})
    assert edge.accepted(search) and edge.margin(search) == pytest.approx(0.02)
    slips = CandidateScore(2, {}, _run(), {**{name: _run() for name in checks}, "friction-20%": _run(replay=0.5)})
    assert not slips.accepted(search) and slips.margin(search) == pytest.approx(-0.4)
    deep = CandidateScore(3, {}, _run(), {**{name: _run() for name in checks}, "jitter-0": _run(penetration_m=0.004)})
    assert not deep.accepted(search) and deep.margin(search) == pytest.approx(-1 / 3)
    shallow = CandidateScore(5, {}, _run(penetration_m=0.0029), {name: _run() for name in checks})
    assert shallow.accepted(search) and shallow.margin(search) == pytest.approx(0.1 / 3)  # 0.1 mm under the bound
    unchecked = CandidateScore(4, {}, _run())  # passed nominally, never perturbed: not accepted
    assert unchecked.passes(unchecked.nominal, search) and not unchecked.accepted(search)


def test_a_last_control_step_a_rounding_error_past_the_last_frame_is_scheduled(plain_tomato):
    """Sugar 20200813_145951 (70 frames at 30 fps): 115 steps of 20 ms end at 2.3000000000000003 s > 2.3 s,
    which scipy's slerp refused (`reference check` raised an internal error). The first 58 frames of the
    tomato can (1.9 s) end the same way."""
    frames = 58
    reference = dataclasses.replace(plain_tomato, time_s=np.arange(frames) / 30.0,
                                    **{f: getattr(plain_tomato, f)[:frames] for f in
                                       ("keypoints_m", "object_pos_m", "object_quat_wxyz", "hand_qpos", "retarget_error_m")})
    assert reference.time_s[0] + 0.02 * 95 > reference.time_s[-1]
    schedule = schedule_reference(reference, 0.02)
    assert schedule.steps == 96 and np.all(np.isfinite(schedule.object_quat_wxyz))
    np.testing.assert_allclose(np.abs(schedule.object_quat_wxyz[-1] @ reference.object_quat_wxyz[-1]), 1.0, atol=1e-9)


def _moved(reference: ReferenceMotion, shift_m: np.ndarray | None = None, still: bool = False) -> ReferenceMotion:
    """``reference`` with its keypoints shifted (the hand away from the object) or its object never moving."""
    changes = {}
    if shift_m is not None:
        changes["keypoints_m"] = reference.keypoints_m + shift_m
    if still:
        changes.update(object_pos_m=np.repeat(reference.object_pos_m[:1], reference.frames, axis=0),
                       object_quat_wxyz=np.repeat(reference.object_quat_wxyz[:1], reference.frames, axis=0))
    return dataclasses.replace(reference, **changes)


def test_recordings_without_a_grasp_are_refused_with_their_reason_and_the_batch_goes_on(plain_tomato, paper_sequences, tmp_path):
    """Chef 20200820_135323 and tomato 20200903_104428 crashed the import (`least_squares`: residuals not
    finite, from the mean of an empty contact set); a hand that never reaches the object, or an object that
    never moves, is now refused in one line naming the file and the reason."""
    with pytest.raises(GraspRefused, match="object never lifted"):
        grasp_frame(_moved(plain_tomato, still=True))
    far = tmp_path / "far" / f"{plain_tomato.name}.npz"
    _moved(plain_tomato, np.array([0.0, 0.4, 0.0])).save(far)
    still = tmp_path / "still" / f"{plain_tomato.name}.npz"
    _moved(plain_tomato, still=True).save(still)
    [source] = [p for p in paper_sequences if "20200709_142853" in p.name]
    results, refused = import_references([far, still, source], tmp_path / "out", progress=False,
                                         grasp=settings_stage(METHOD_GRASP))
    assert [r.path.name for r in results] == [f"{plain_tomato.name}.npz"]
    assert [r.source for r in refused] == [far, still]
    assert "no contact with the object" in refused[0].reason and "object never lifted" in refused[1].reason
    assert import_summary(results, refused).startswith("1 imported, 0 executable, 2 refused: ")
    # the command line: the batch ends with the summary; --strict stops at the first refusal, exit 2, one line
    batch = exoglove("reference", "import", str(still), str(far), "--out", str(tmp_path / "cli"), "--no-search", "--json")
    assert batch.returncode == 2 and "0 imported, 0 executable, 2 refused" in batch.stderr and "Traceback" not in batch.stderr
    strict = exoglove("reference", "import", str(still), "--out", str(tmp_path / "strict"), "--no-search", "--strict", "--json")
    assert strict.returncode == 2 and "object never lifted" in strict.stderr and len(strict.stderr.strip().splitlines()) == 1


def test_only_candidates_that_pass_nominally_fail_a_perturbation_and_tried_several_starts_are_pinned():
    from types import SimpleNamespace

    from exoglove.envs.grasp_search import _pinned

    search = GraspSearchConfig(jitter_replicas=1)
    checks = [p.name for p in perturbations(search)]
    start = {"grasp_starts": [0.7], "grasp_start_lifts_m": [0.0], "grasp_start_reach": [1.0]}

    def candidate(index, settings, nominal, perturbed):
        nominal = {**nominal, "reference": SimpleNamespace(provenance={"executable_grasp": {"grasp_start": start}})}
        return CandidateScore(index, settings, nominal, perturbed)

    flips = {**{name: _run() for name in checks}, "jitter-0": _run(replay=0.0)}
    scores = [candidate(0, {}, _run(), flips),  # three starts (the default), flips on a re-solve: pinned
              candidate(1, {"grasp_starts": [0.0]}, _run(), flips),  # one start: nothing to pin
              candidate(2, {"squeeze_m": 0.002}, _run(), {name: _run() for name in checks}),  # accepted
              candidate(3, {"human_contact_m": 0.1}, _run(replay=0.2), {}),  # fails nominally
              candidate(4, {"contact_weight": 40.0}, _run(), {}),  # never perturbed
              candidate(5, {}, _run(), flips)]  # the same pinned settings as candidate 0: listed once
    assert _pinned(scores, METHOD_GRASP, search) == [start]
    assert _pinned([candidate(6, {"grasp_start_reach": [0.0, 1.0]}, _run(), flips)], METHOD_GRASP, search) == [
        {"grasp_start_reach": [1.0], "grasp_starts": [0.7], "grasp_start_lifts_m": [0.0]}]


def test_a_grasp_built_from_its_recorded_start_alone_is_the_same_grasp(searched_tomato):
    """What pinning relies on: the start a build's grasp came from (provenance ``grasp_start``), as the only start,
    gives the same reference on the same machine (the other starts' solves do not touch it)."""
    from exoglove.config import from_dict
    from exoglove.references.grasp import GraspConfig, make_executable

    plain, executable, _ = searched_tomato
    settings = executable.reference.provenance["grasp_search"]["settings"]
    record = executable.reference.provenance["executable_grasp"]
    assert len(record["grasp_starts"]) * len(record["grasp_start_lifts_m"]) * len(record["grasp_start_reach"]) > 1
    start = record["grasp_start"]
    assert start["grasp_starts"][0] in record["grasp_starts"] and len(start["grasp_starts"]) == 1
    pinned = make_executable(plain.reference, from_dict(GraspConfig, {**settings, **start}, "pinned", base=METHOD_GRASP))
    np.testing.assert_array_equal(pinned.hand_qpos, executable.reference.hand_qpos)
    assert pinned.provenance["executable_grasp"]["grasp_start"] == start


def test_the_search_keeps_a_grasp_that_passes_every_perturbation_and_records_every_candidate(searched_tomato, tmp_path):
    """Tomato 142853 with two candidates: the chosen grasp passes penetration, replay and torque PD in its
    nominal build, re-solved from keypoints jittered by 10 µm, and with the can's mass and the friction ±20%
    (on the developers' machine the default grasp's torque PD flipped 100% -> 0% under a 1e-6 m jitter). A
    second search is read from the cache and gives the same reference."""
    plain, executable, search = searched_tomato
    start = time.perf_counter()
    result = search_grasp(plain.reference, METHOD_GRASP, search, CANDIDATES[:2])
    elapsed = time.perf_counter() - start
    assert elapsed < 10  # from the cache the session's first search filled
    # the search's own time (provenance, `reference import`'s table): the call's, not the process's age
    assert 0 <= result.seconds <= elapsed and result.reference.provenance["grasp_search"]["seconds"] <= elapsed + 0.1
    np.testing.assert_array_equal(result.reference.hand_qpos, executable.reference.hand_qpos)
    assert result.executable and result.chosen.accepted(search) and result.chosen.margin(search) >= 0
    record = result.reference.provenance["grasp_search"]
    assert [c["index"] for c in record["candidates"]] == [0, 1, 2, 3] and record["chosen"] == result.chosen.index
    # the best of the two candidates built again with the thumb's holding torque asked of the solve, at each weight
    first = max((c for c in result.candidates[:2] if c.accepted(search)), key=lambda c: (c.score(search), -c.index))
    assert [c.settings for c in result.candidates[2:]] == [{**first.settings, "thumb_torque_weight": w}
                                                           for w in search.thumb_torque_weights]
    accepted = [c for c in result.candidates if c.accepted(search)]
    assert all("cmc" in c.nominal for c in accepted)
    assert result.chosen.score(search) == max(c.score(search) for c in accepted)
    # asked of the solve, the thumb's holding torque is more of what its muscles make (tomato 142853: 0.81 -> 0.35)
    assert unmet_share_at_grasp(result.candidates[2].nominal["reference"]) < unmet_share_at_grasp(first.nominal["reference"]) - 0.1
    assert set(result.chosen.perturbed) == {p.name for p in perturbations(search)}
    assert all(run["replay"] >= 0.9 and run["torque_pd"] >= 0.8 and run["penetration_m"] <= MAX_PENETRATION_M
               for run in [result.chosen.nominal, *result.chosen.perturbed.values()])
    assert result.reference.provenance["executable_grasp"]["mount_reach"] == "actuators"
    # `reference check` prints the search (and checks on the residual task's scene by default)
    path = result.reference.save(tmp_path / "searched.npz")
    out = exoglove("reference", "check", str(path), check=True).stdout
    assert "grasp search" in out and "accepted" in out and len(out.strip().splitlines()) == 7  # check, search, header, 4 rows
    checked = json.loads(exoglove("reference", "check", str(path), "--json", check=True).stdout)
    assert checked["task"] == {"mount": "positioner", "mount_reach": "actuators", "contact": "grip", "collision": "mujoco"}
    assert checked["oracles"]["replay"]["lift_success_rate"] >= 0.9
    assert checked["thumb_torque_unmet_share"] == pytest.approx(unmet_share_at_grasp(result.reference))
    assert f"thumb holding torque unmet {checked['thumb_torque_unmet_share']:.2f}" in out.splitlines()[0]


def test_only_the_best_nominal_candidates_are_re_checked_and_the_cache_serves_any_number_of_them(searched_tomato):
    """With ``max_checked=1`` the nominally passing candidate with the largest margin is perturbed first, and
    the next only if it does not hold; the results come from the cache the session's search filled (how many are
    checked changes no single result)."""
    plain, _, search = searched_tomato
    start = time.perf_counter()
    result = search_grasp(plain.reference, METHOD_GRASP, dataclasses.replace(search, max_checked=1), CANDIDATES[:2])
    assert time.perf_counter() - start < 10
    candidates = result.candidates[:2]  # the thumb-torque refinements of the chosen one follow them
    passing = [c for c in candidates if c.passes(c.nominal, search)]
    nominal_margin = lambda c: CandidateScore(c.index, c.settings, c.nominal).margin(search)  # noqa: E731
    checked = sorted((c for c in candidates if c.perturbed), key=lambda c: -nominal_margin(c))
    assert checked and all(nominal_margin(checked[0]) >= nominal_margin(c) for c in passing)
    assert [c.accepted(search) for c in checked] == [False] * (len(checked) - 1) + [True]  # stopped at the first that holds
    assert result.executable and result.chosen in [checked[-1], *result.candidates[2:]] and "cmc" in result.chosen.nominal
    assert result.candidates[2].settings == {**checked[-1].settings, "thumb_torque_weight": search.thumb_torque_weights[0]}


def test_a_perturbation_is_named_by_what_it_changes():
    assert Perturbation("mass+20%", mass_scale=1.2).jitter_seed is None
    assert [p.jitter_seed for p in perturbations(GraspSearchConfig())][:2] == [0, 1]
