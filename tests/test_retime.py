"""redundancy.retime: TOPP-RA retiming of a joint path (real toppra). The limits are checked
independently of toppra's own qdot and qddot: by finite differences of q sampled densely."""

from __future__ import annotations

import csv
import json
import math
import time

import numpy as np
import pytest

from redundancy import retime as retime_module
from redundancy.errors import ConfigError, ExitCode, SolveError
from redundancy.io.output import write_csv, write_json
from redundancy.retime import LIMIT_TOLERANCE, MIN_LENGTH, retime

#: Franka Emika Panda datasheet: joint speed (rad/s) and acceleration (rad/s^2) limits
PANDA_VELOCITY = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
PANDA_ACCELERATION = np.array([15, 7.5, 10, 12.5, 15, 20, 20.0])
DENSE = 2e-4  #: s, the sample period of the finite-difference checks


def panda_path(seed: int = 7, points: int = 101) -> np.ndarray:
    """(points, 7) rad: a random smooth joint path, four harmonics per joint (amplitude about 0.3 rad
    each) about a Panda-like posture, sampled evenly in its own parameter."""
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 1.0, points)[:, None]
    basis = np.hstack([np.sin((k + 1) * np.pi * u + k) for k in range(4)])
    return np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]) + 0.3 * basis @ rng.normal(size=(4, 7))


def finite_difference_fractions(r, velocity, acceleration):
    """The largest |dq/dt| / v and |d2q/dt2| / a over the joints and samples, from q alone."""
    t, q = r.times, r.q
    v = np.diff(q, axis=0) / np.diff(t)[:, None]
    a = 2 * np.diff(v, axis=0) / (t[2:] - t[:-2])[:, None]
    return float(np.max(np.abs(v) / velocity)), float(np.max(np.abs(a) / acceleration))


def bang_bang_time(distance, v, a):
    """Minimum rest-to-rest time over ``distance`` with |qdot| <= v, |qddot| <= a."""
    return 2 * math.sqrt(distance / a) if distance < v * v / a else distance / v + v / a


@pytest.fixture(scope="module")
def panda():
    q = panda_path()
    return q, retime(q, velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION, sample_period=DENSE)


def test_panda_limits_hold_by_finite_differences(panda):
    """Finite differences of the densely sampled q stay within the datasheet limits (to the
    module's tolerance and a little for sampling), and the motion is time-optimal in the sense
    that some limit is reached (not a trivially slow timing)."""
    _, r = panda
    speed, accel = finite_difference_fractions(r, PANDA_VELOCITY, PANDA_ACCELERATION)
    assert speed <= 1 + LIMIT_TOLERANCE + 1e-3, speed
    assert accel <= 1 + LIMIT_TOLERANCE + 1e-3, accel
    assert max(speed, accel) > 0.99
    record = r.record()
    assert record["method"] == "toppra" and record["samples"] == len(r.times)
    assert record["max_speed_fraction"] == pytest.approx(speed, abs=2e-3)
    assert record["max_acceleration_fraction"] == pytest.approx(accel, abs=2e-3)
    assert record["gridpoints"] >= 201
    json.dumps(record, allow_nan=False)


def test_panda_rest_to_rest_and_samples(panda):
    """Starts and ends at rest at the path's ends, sampled every period from 0 to the end."""
    q, r = panda
    assert np.allclose(r.qdot[[0, -1]], 0.0, atol=1e-9)
    assert np.allclose(r.q[[0, -1]], q[[0, -1]], atol=1e-9)
    assert r.times[0] == 0.0 and r.times[-1] == r.duration_s
    assert np.allclose(np.diff(r.times)[:-1], DENSE) and 0 < np.diff(r.times)[-1] <= DENSE * (1 + 1e-9)
    assert r.q.shape == r.qdot.shape == r.qddot.shape == (len(r.times), 7)


def test_a_sample_period_longer_than_the_motion_samples_its_start_and_end():
    q = np.outer(np.linspace(0.0, 1.0, 3), [1.0, -1.0])
    r = retime(q, velocity_limits=[1.0, 1.0], acceleration_limits=[1.0, 1.0], sample_period=100.0)
    assert np.array_equal(r.times, [0.0, r.duration_s]) and np.allclose(r.q, q[[0, -1]])


def test_passes_through_every_path_point():
    """Sampled by default at the path points' new times, the motion is at each path point to
    1e-6 rad; their times increase from 0 to the duration. Repeated points share a time."""
    q = panda_path(seed=3, points=41)
    q = np.insert(q, 20, q[20], axis=0)  # a repeated point
    r = retime(q, velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION)
    assert np.array_equal(r.times, r.path_points_times) and len(r.times) == len(q)
    assert np.max(np.abs(r.q - q)) < 1e-6
    assert r.path_points_times[0] == 0 and r.path_points_times[-1] == pytest.approx(r.duration_s)
    gaps = np.diff(r.path_points_times)
    assert gaps[20] == 0 and np.all(np.delete(gaps, 20) > 0)
    assert r.record()["max_waypoint_error_rad"] < 1e-9
    assert 0 < r.record()["max_deviation_from_waypoints_rad"] < 0.05


@pytest.mark.parametrize(
    "distance, v, a",
    [(1.0, 1.0, 1.0), (0.5, 1.0, 4.0), (3.0, 1.0, 1.0), (0.1, 2.0, 1.0), (2.0, 2.175, 15.0), (1.0, 1.0, 100.0)],
)
@pytest.mark.parametrize("points", [2, 11])
def test_one_joint_time_matches_bang_bang(distance, v, a, points):
    """One joint rest to rest over D with limits v, a: the triangular (D < v^2/a) or trapezoidal
    minimum time, within 1% (TOPP-RA is discretised; measured within 3e-5), never below it by more
    than the limits' tolerance; points spaced unevenly on the line change nothing."""
    q = (distance * np.linspace(0.0, 1.0, points) ** 1.5)[:, None]
    r = retime(q, velocity_limits=[v], acceleration_limits=[a])
    exact = bang_bang_time(distance, v, a)
    assert r.duration_s == pytest.approx(exact, rel=1e-2)
    assert r.duration_s >= exact * (1 - LIMIT_TOLERANCE)


@pytest.mark.parametrize("scale", [1.0, 0.05])  # 3.3 rad: trapezoidal; 0.17 rad: triangular
def test_panda_straight_line_time_matches_bang_bang(scale):
    """All 7 joints along a straight line in joint space (11 points): the path parameter's own
    limits are min_j v_j / |d_j| and min_j a_j / |d_j| (d the unit direction), and the time is
    their bang-bang time, within 1% (measured within 1e-4)."""
    start, end = panda_path()[[0, -1]]
    end = start + scale * (end - start + np.array([0.8, -0.5, 0.6, 0.4, -1.0, 0.9, 1.2]))
    q = start + np.linspace(0.0, 1.0, 11)[:, None] * (end - start)
    r = retime(q, velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION)
    length = np.linalg.norm(end - start)
    d = np.abs(end - start) / length
    exact = bang_bang_time(length, np.min(PANDA_VELOCITY / d), np.min(PANDA_ACCELERATION / d))
    assert r.duration_s == pytest.approx(exact, rel=1e-2)
    assert r.duration_s >= exact * (1 - LIMIT_TOLERANCE)


def test_a_joint_without_limits_does_not_bound_the_motion():
    """Joint 2 moves twice as far as joint 1 on a straight line with no limit (infinite speed
    and acceleration): the time is joint 1's bang-bang time."""
    q = np.outer(np.linspace(0.0, 1.0, 5), [1.0, 2.0])
    r = retime(q, velocity_limits=[1.0, math.inf], acceleration_limits=[2.0, math.inf])
    assert r.duration_s == pytest.approx(bang_bang_time(1.0, 1.0, 2.0), rel=1e-2)


def test_duration_scales_with_the_limits():
    """Speed limits only: halving them doubles the time (to 1e-6: toppra's tolerances are
    absolute). Both: v / 2 and a / 4 is the same motion slowed down twice (t -> 2 t)."""
    q = panda_path(seed=5, points=31)
    fast = retime(q, velocity_limits=PANDA_VELOCITY, acceleration_limits=None)
    slow = retime(q, velocity_limits=PANDA_VELOCITY / 2, acceleration_limits=None)
    assert slow.duration_s == pytest.approx(2 * fast.duration_s, rel=1e-6)
    assert fast.record()["max_acceleration_fraction"] is None
    both = retime(q, velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION)
    slowed = retime(q, velocity_limits=PANDA_VELOCITY / 2, acceleration_limits=PANDA_ACCELERATION / 4)
    assert slowed.duration_s == pytest.approx(2 * both.duration_s, rel=1e-6)
    assert both.duration_s > fast.duration_s  # acceleration limits cost time


def test_a_path_that_does_not_move_takes_no_time():
    q = np.tile([0.1, -0.2, 0.3], (6, 1))
    r = retime(q, velocity_limits=[1.0, 1.0, 1.0], acceleration_limits=[1.0, 1.0, 1.0], sample_period=0.01)
    assert r.duration_s == 0.0 and np.array_equal(r.path_points_times, np.zeros(6))
    assert np.array_equal(r.q, q[:1]) and not r.qdot.any() and not r.qddot.any()
    assert r.record()["duration_s"] == 0.0 and r.record()["samples"] == 1


def test_near_duplicate_points_merge_and_tiny_paths_do_not_move():
    """A point 1e-12 rad from its predecessor (a solver's noise) merges into it: the same motion
    as without it, through every point to 1e-6 rad. A path shorter in all than MIN_LENGTH does not
    move, its record saying how far its points are from the first."""
    q = panda_path(seed=3, points=21)
    noisy = np.insert(q, 10, q[10] + 1e-12, axis=0)
    clean = retime(q, velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION)
    r = retime(noisy, velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION)
    assert r.duration_s == pytest.approx(clean.duration_s, rel=1e-9)
    assert np.max(np.abs(r.q - noisy)) < 1e-6 and r.path_points_times[10] == r.path_points_times[11]
    tiny = q[0] + (q - q[0]) * (0.5 * MIN_LENGTH / np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1)))
    r = retime(tiny, velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION)
    assert r.duration_s == 0.0 and 0 < r.record()["max_waypoint_error_rad"] < MIN_LENGTH


def test_without_refinement_the_limits_are_exceeded_between_grid_points(monkeypatch):
    """On the Panda path TOPP-RA's first grid leaves the acceleration limit exceeded between grid
    points (by about 14%): with the refinement disabled that is a SolveError, not a silent answer."""
    monkeypatch.setattr(retime_module, "REFINEMENTS", 0)
    with pytest.raises(SolveError, match="limits are exceeded by .* after 0 refinements") as caught:
        retime(panda_path(), velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION)
    assert caught.value.exit_code == ExitCode.PATH_NOT_FOLLOWED


GOOD = {
    "q": np.outer(np.linspace(0, 1, 4), [1.0, 0.5]),
    "velocity_limits": [1.0, 1.0],
    "acceleration_limits": [1.0, 1.0],
}


@pytest.mark.parametrize(
    "name, value",
    [
        ("q", [0.0, 1.0]),
        ("q", np.zeros((0, 2))),
        ("q", [[0.0, np.nan], [1.0, 1.0]]),
        ("q", [[0, 1], [1, np.inf]]),
        ("q", "path"),
        ("velocity_limits", [1.0]),
        ("velocity_limits", [1.0, 0.0]),
        ("velocity_limits", [1.0, -2.0]),
        ("velocity_limits", [1.0, np.nan]),
        ("velocity_limits", [[1.0, 1.0]]),
        ("acceleration_limits", [1.0, 1.0, 1.0]),
        ("acceleration_limits", [-np.inf, 1.0]),
        ("sample_period", 0.0),
        ("sample_period", -1.0),
        ("sample_period", math.nan),
        ("sample_period", math.inf),
        ("sample_period", "fast"),
        ("sample_period", True),
        ("sample_period", [0.1]),
    ],
)
def test_bad_input_names_the_argument(name, value):
    with pytest.raises(ConfigError) as caught:
        retime(**{**GOOD, name: value})
    assert caught.value.field == name and str(caught.value).startswith(f"{name}: ")
    assert "\n" not in str(caught.value)


def test_limits_that_bound_nothing_moving_are_an_error():
    with pytest.raises(ConfigError, match="velocity_limits: no joint that moves"):
        retime(GOOD["q"], velocity_limits=[math.inf, math.inf], acceleration_limits=None)
    q = np.column_stack([np.linspace(0, 1, 4), np.zeros(4)])  # joint 2 is limited but still
    with pytest.raises(ConfigError, match="velocity_limits"):
        retime(q, velocity_limits=[math.inf, 1.0], acceleration_limits=[math.inf, 1.0])


def test_limits_too_small_for_floating_point_are_a_solve_error():
    """Speeds of 1e-200 rad/s: TOPP-RA's squared path speed underflows, the motion never ends."""
    with pytest.raises(SolveError) as caught:
        retime(GOOD["q"], velocity_limits=[1e-200, 1e-200], acceleration_limits=None)
    assert caught.value.exit_code == ExitCode.PATH_NOT_FOLLOWED
    assert "TOPP-RA found no motion" in str(caught.value) and "\n" not in str(caught.value)


def test_table_writes_as_csv_and_record_as_json(tmp_path, panda):
    """The columns t, q1..q7, qdot1..q7, qddot1..7 (q named as in trajectory.csv) through write_csv."""
    _, r = panda
    write_csv(tmp_path / "timed.csv", r.table())
    with open(tmp_path / "timed.csv") as handle:
        rows = list(csv.reader(handle))
    names = ["t"] + [f"{kind}{j}" for kind in ("q", "qdot", "qddot") for j in range(1, 8)]
    assert rows[0] == names and len(rows) == len(r.times) + 1
    assert float(rows[-1][0]) == r.duration_s and float(rows[5][8]) == r.qdot[4, 0]
    write_json(tmp_path / "summary.json", {"retime": r.record()})


def test_panda_retime_is_quick(panda):
    """A 7-DOF, 101-point path sampled at 5 kHz within a few seconds (once toppra is imported)."""
    q, _ = panda
    start = time.perf_counter()
    retime(q, velocity_limits=PANDA_VELOCITY, acceleration_limits=PANDA_ACCELERATION)
    assert time.perf_counter() - start < 5.0
