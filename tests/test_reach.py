"""The synthesised reach (``exoglove.references.reach``): where it starts, where it ends, how it opens and closes."""

import numpy as np
import pytest

from exoglove.references.grasp_config import GraspConfig
from exoglove.references.reach import minimum_jerk, reach_direction, synthesized_reach
from exoglove.errors import UserError


def test_minimum_jerk_rises_from_rest_to_rest():
    s = np.linspace(-0.5, 1.5, 201)
    profile = minimum_jerk(s)
    assert profile[s <= 0].max() == 0.0 and profile[s >= 1].min() == 1.0
    assert np.all(np.diff(profile) >= 0)
    assert minimum_jerk(np.array([0.5]))[0] == pytest.approx(0.5)
    slope = np.gradient(profile, s)
    assert abs(slope[np.searchsorted(s, 0.0)]) < 1e-3 and abs(slope[np.searchsorted(s, 1.0)]) < 1e-2


def test_the_hand_never_arrives_from_below():
    assert np.allclose(reach_direction([0.1, 0.0, -0.05], [0.0, 0.0, 0.0]), [1.0, 0.0, 0.0])
    assert np.allclose(reach_direction([0.0, 0.03, 0.04], [0.0, 0.0, 0.0]), [0.0, 0.6, 0.8])
    assert np.allclose(reach_direction([0.0, 0.0, -0.1], [0.0, 0.0, 0.0]), [0.0, 0.0, 1.0])


def test_the_reach_starts_away_and_open_and_ends_exactly_at_the_pregrasp_posture():
    rng = np.random.default_rng(0)
    pregrasp, opening = rng.normal(size=29), np.zeros(29)
    opening[9:] = -0.15  # every hand joint opened (the test's stand-in for the closing joints)
    away = np.array([0.0, 0.6, 0.8])
    out = synthesized_reach(pregrasp, 20, away, opening, distance_m=0.06, closing_frames=6)
    assert out.shape == (20, 29)
    np.testing.assert_array_equal(out[-1], pregrasp)
    np.testing.assert_allclose(out[0, :3] - pregrasp[:3], 0.06 * away)
    np.testing.assert_allclose(out[0, 3:] - pregrasp[3:], opening[3:])  # only the slides move the hand there
    distance = np.linalg.norm(out[:, :3] - pregrasp[:3], axis=1)
    assert np.all(np.diff(distance) <= 1e-12) and distance[13:].max() == 0.0  # arrived before the closing
    aperture = out[:, 9] - pregrasp[9]
    np.testing.assert_allclose(aperture[:14], -0.15)  # open all the way, then closing over the last six frames
    assert np.all(np.diff(aperture[13:]) > 0) and aperture[-1] == 0.0
    np.testing.assert_array_equal(synthesized_reach(pregrasp, 1, away, opening, 0.06, 6), pregrasp[None, :])


def test_reach_settings_out_of_range_are_refused_in_one_line():
    for field, value in (("reach_distance_m", -0.01), ("reach_aperture_rad", 2.0), ("reach_closing_frames", 0)):
        with pytest.raises(UserError, match="reach"):
            GraspConfig(**{field: value}).check()
