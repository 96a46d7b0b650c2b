"""CppFlow's success criteria (Morgan, Millard and Sukhatme, ICRA 2024; jstmn/cppflow at 2b6ad30),
checked on a Result of ``configs/cppflow/panda__1cube.yaml`` or ``panda__2cubes.yaml``:

* position error of the hand at every waypoint < 1e-4 m;
* rotation error at every waypoint < 0.1 deg;
* change of any revolute joint between consecutive waypoints < 7 deg;
* no collision with the obstacles at any waypoint (clearance > 0 on every pair);
* joint limits respected (no excursion beyond a position limit).

Self-collision, which CppFlow also checks, is not: our models carry no self-collision pairs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["CppFlowCheck", "cppflow_check", "MAX_POSITION_ERROR_M", "MAX_ROTATION_ERROR_DEG", "MAX_JOINT_STEP_DEG"]

MAX_POSITION_ERROR_M = 1e-4
MAX_ROTATION_ERROR_DEG = 0.1
MAX_JOINT_STEP_DEG = 7.0


@dataclass(frozen=True)
class CppFlowCheck:
    """Each criterion's worst value along the path, and whether all hold."""

    max_position_error_m: float
    max_rotation_error_deg: float
    max_joint_step_deg: float
    min_clearance_m: float
    joint_limit_violation_rad: float

    @property
    def passed(self) -> bool:
        return (
            self.max_position_error_m < MAX_POSITION_ERROR_M
            and self.max_rotation_error_deg < MAX_ROTATION_ERROR_DEG
            and self.max_joint_step_deg < MAX_JOINT_STEP_DEG
            and self.min_clearance_m > 0.0
            and self.joint_limit_violation_rad == 0.0
        )

    def record(self) -> dict:
        return {**asdict(self), "passed": self.passed}


def cppflow_check(result) -> CppFlowCheck:
    """The criteria on ``result``'s path points (the waypoints)."""
    tr = result.trajectory
    rotation = tr.orientation_error
    return CppFlowCheck(
        max_position_error_m=float(tr.tracking_error.max()),
        max_rotation_error_deg=float(np.degrees(rotation.max())) if rotation is not None else 0.0,
        max_joint_step_deg=float(np.degrees(np.abs(np.diff(tr.q, axis=0))).max()),
        min_clearance_m=result.min_clearance,
        joint_limit_violation_rad=result.joint_limit_violation,
    )
