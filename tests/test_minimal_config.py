"""``scheme: {name: global-costate, clearance_target: d}`` is a whole config: the weights, cost and
influence distance are chosen from the problem's scales (redundancy.schemes.defaults)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import redundancy
from redundancy.schemes import defaults, make_scheme

SHIPPED = Path(__file__).resolve().parent.parent / "configs" / "problems"


def test_the_rules_scale_with_reach_and_duration():
    """Q = 100 / (L^2 T^2), d_i = max(3 target, 0.08 L), target 1 % of L: halving the path's
    duration quadruples Q; the thesis arm (L = 18) and the Panda get their own scales."""
    planar = redundancy.load("thesis_horizontal")
    bare = dataclasses.replace(planar.settings, Q=None, cost=None, clearance_target=None, influence_distance=None)
    settings, chosen = defaults.complete(bare, planar)
    L, T = planar.reach, planar.path.duration
    assert L == pytest.approx(18.0) and chosen == ["Q", "clearance_target", "cost", "influence_distance"]
    assert settings.Q == pytest.approx((100 / (L**2 * T**2),) * 2)
    assert settings.clearance_target == pytest.approx(0.18) and settings.influence_distance == pytest.approx(1.44)
    faster = dataclasses.replace(planar, path=dataclasses.replace(planar.path, dt=planar.path.dt / 2))
    assert defaults.complete(bare, faster)[0].Q[0] == pytest.approx(4 * settings.Q[0])
    given = dataclasses.replace(bare, clearance_target=1.0, cost="quadratic")
    kept, chosen = defaults.complete(given, planar)
    assert kept.clearance_target == 1.0 and kept.cost == "quadratic" and chosen == ["Q"]
    # a config that gives Q is taken as written (the thesis' scenes): only the cost is filled
    assert make_scheme(planar).settings.Q == (650.0, 650.0) and make_scheme(planar).settings.cost == "quadratic"


@pytest.mark.parametrize("name", ["panda_position/panda_position_003", "panda_position/panda_position_005"])
def test_the_minimal_config_meets_its_target_on_shipped_problems(name):
    problem = redundancy.load(SHIPPED / f"{name}.yaml")
    target = problem.settings.clearance_target
    result = redundancy.solve(problem)
    assert result.status().ok, result.status().message
    assert result.min_clearance >= target and result.max_tracking_error < 1e-9
    assert result.settings["cost"] == "bounded" and "Q" in result.settings["chosen"]
    least_norm = redundancy.solve(problem, scheme="least-norm")
    assert least_norm.min_clearance < 0  # the problem needed avoiding
    print(f"{name}: min clearance {result.min_clearance:.4f} m (least norm {least_norm.min_clearance:.4f}), "
          f"weight scale {result.extra['weight_scale']:.3g}, {result.wall_time_s:.1f} s")


def test_a_missed_target_is_tried_once_more_with_a_wider_influence_distance(monkeypatch):
    """When the continuation misses the target and the influence distance was chosen, the
    scheme tries again with it doubled and keeps the attempt that meets the target; with an
    influence distance given, it does not (every explicit key overrides)."""
    from redundancy.schemes.global_costate import INFLUENCE_WIDENING, GlobalCostate

    problem = redundancy.load("thesis_vertical")
    bare = dataclasses.replace(problem.settings, Q=None, cost=None, influence_distance=None, clearance_target=0.5)
    problem = dataclasses.replace(problem, settings=bare)
    seen = []
    real = GlobalCostate._continuation

    def continuation(self, problem, progress):
        result = real(self, problem, progress)
        seen.append(self.settings.influence_distance)
        result.extra["clearance_target_met"] = len(seen) > 1  # the first attempt "misses"
        return result

    monkeypatch.setattr(GlobalCostate, "_continuation", continuation)
    result = redundancy.solve(problem)
    assert seen == [pytest.approx(seen[0]), pytest.approx(INFLUENCE_WIDENING * seen[0])]
    assert [a["clearance_target_met"] for a in result.extra["attempts"]] == [False, True]
    assert result.settings["influence_distance"] == pytest.approx(seen[1])
    seen.clear()
    given = dataclasses.replace(problem, settings=dataclasses.replace(bare, influence_distance=2.0))
    assert "attempts" not in redundancy.solve(given).extra and seen == [2.0]
