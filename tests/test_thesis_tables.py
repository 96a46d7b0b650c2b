"""All 80 rows of the thesis' tables 1-6, reproduced by the generic pipeline (config -> Pinocchio
+ coal -> scheme -> shooting), row by row; and its reported lambda(t0)."""

from __future__ import annotations

import numpy as np
import pytest

import redundancy
from redundancy import reproduction as thesis

TABLES = {
    number: (config, scheme)
    for _, config, ln, gc in thesis.CASES
    for number, scheme in ((ln, "least-norm"), (gc, "global-costate"))
}
ROWS = [(n, k) for n in TABLES for k in range(len(thesis.reference_table(n)))]


@pytest.fixture(scope="module")
def solved():
    """Each thesis config solved once per scheme (global-costate with the thesis' shooting)."""
    out = {}
    for number, (config, scheme) in TABLES.items():
        problem = redundancy.load(config)
        out[number] = redundancy.solve(problem, scheme=scheme)
    return out


def test_the_tables_have_80_rows():
    assert len(ROWS) == 80


@pytest.mark.parametrize("number,row", ROWS, ids=[f"table{n}-row{k}" for n, k in ROWS])
def test_row(solved, number, row):
    ours = thesis.thesis_rows(solved[number])[row]
    ref = thesis.reference_table(number)[row]
    x, y, t1, t2, t3, G = ours
    assert abs(x - ref[0]) <= 1e-3 and abs(y - ref[1]) <= 1e-3, (x, y, ref[:2])
    assert np.max(np.abs(np.array([t1, t2, t3]) - ref[2:5])) <= 2e-3, (t1, t2, t3, ref[2:5])
    assert abs(G - ref[5]) <= 1e-3, (G, ref[5])


@pytest.mark.parametrize("number", [2, 4, 6])
def test_converged_lambda0_matches_the_reported_one(solved, number):
    result = solved[number]
    path = next(p for p, _, _, gc in thesis.CASES if gc == number)
    reported = thesis.reported_runs()[path]["lambda0"]
    assert result.converged
    assert result.shooting.terminal_costate_norm <= 1e-10
    np.testing.assert_allclose(result.shooting.lambda0, reported, rtol=1e-3)


@pytest.mark.parametrize("number", [1, 3, 5])
def test_least_norm_goes_through_the_obstacle_and_the_global_scheme_does_not(solved, number):
    """The thesis' claim, figures 9-14: least norm enters the safety zone (G > 0), the global
    scheme stays out of it along the whole path."""
    assert solved[number].min_clearance < 0
    assert solved[number + 1].min_clearance > 0
