"""What a robot can run: joint position, speed and acceleration limits and a joint step bound.

They belong to the problem, not to a scheme: every scheme keeps them (position, speed and the
step bound by a saturation in the null space, redundancy.solver.limits; qp-dampers as bounds of
its QP; dp on its graph's edges) and the verdict checks them all (redundancy.solver.checks).

* **position**: the URDF's ``[lower, upper]`` (``robot.limits`` replaces them), rad or m;
  schemes keep ``margin`` inside them;
* **speed**: the URDF's velocity limits times ``speed_scale`` (a URDF velocity of 0 means none),
  rad/s, on the motion taken as linear between path points: ``|q[k+1] - q[k]| / dt``;
* **acceleration**: URDFs carry none: ``acceleration`` (rad/s^2) from the config, else the
  datasheet values of the robots in ``DATASHEET_ACCELERATION`` (matched by joint name), else
  none; checked on ``|q[k+1] - 2 q[k] + q[k-1]| / dt^2`` at the inner path points;
* **step**: ``max_step`` rad per path point (CppFlow's 7 deg by default): at the path's timing it
  is the speed bound ``max_step / dt``, and is kept as one.

``MotionLimits.off()`` is a problem with none (the thesis' configs, on its pseudo-time): no
scheme keeps any and the verdict checks none. Infinite entries mean "no limit".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError

__all__ = ["MotionLimits", "motion_limits", "DATASHEET_ACCELERATION", "DEFAULT_MAX_STEP_DEG", "DEFAULT_MARGIN"]

DEFAULT_MAX_STEP_DEG = 7.0  #: joint step bound per path point (CppFlow's criterion), degrees
DEFAULT_MARGIN = 0.01  #: rad the schemes keep inside the position limits

#: joint acceleration limits (rad/s^2) by joint name, from the makers' datasheets
DATASHEET_ACCELERATION: dict[str, tuple[str, dict[str, float]]] = {
    # Franka Emika Panda datasheet ("Robot and interface specifications"): 15, 7.5, 10, 12.5, 15, 20, 20
    "panda": (
        "Franka Emika Panda datasheet",
        dict(zip([f"panda_joint{i}" for i in range(1, 8)], (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0))),
    ),
    # Kinova Gen3 user guide (r9.1): 297.94 deg/s^2 on the large actuators (joints 1-4), 572.95 on the small
    "kinova_gen3": (
        "Kinova Gen3 user guide",
        dict(zip([f"joint_{i}" for i in range(1, 8)], (5.2, 5.2, 5.2, 5.2, 10.0, 10.0, 10.0))),
    ),
}


@dataclass(frozen=True, eq=False)
class MotionLimits:
    """The limits of one problem, per joint in q order (rad, rad/s, rad/s^2; m for prismatic)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray  #: rad/s, inf where none
    acceleration: np.ndarray  #: rad/s^2, inf where none
    max_step: float = np.inf  #: rad per path point
    margin: float = DEFAULT_MARGIN  #: rad kept inside [lower, upper] by the schemes
    enforced: bool = True  #: False: ``limits: off``, no scheme keeps them and no check applies
    self_collision: bool = True  #: the robot's self pairs are kept and checked
    #: where each came from, for summary.json
    sources: dict = field(default_factory=dict)

    @classmethod
    def off(cls, nq: int) -> MotionLimits:
        """No limits at all (``limits: off``)."""
        inf = np.full(nq, np.inf)
        return cls(-inf, inf, inf, inf, np.inf, 0.0, enforced=False, self_collision=False, sources={"limits": "off"})

    def step_speed(self, dt: float) -> np.ndarray:
        """The speed bound at a path's timing (rad/s per joint): min(velocity, max_step / dt)."""
        return np.minimum(self.velocity, self.max_step / dt)

    def record(self) -> dict:
        """For summary.json (inf as None)."""

        def listed(values):
            return [float(v) if np.isfinite(v) else None for v in values]

        if not self.enforced:
            return {"enforced": False}
        return {
            "enforced": True,
            "margin": self.margin,
            "lower": listed(self.lower),
            "upper": listed(self.upper),
            "velocity": listed(self.velocity),
            "acceleration": listed(self.acceleration),
            "max_step": float(self.max_step) if np.isfinite(self.max_step) else None,
            "self_collision": self.self_collision,
            "sources": dict(self.sources),
        }


def _per_joint(values, names: Sequence[str], *, field: str) -> np.ndarray:
    """A list (one per joint, in q order) or a mapping joint -> value as an array; inf for joints
    a mapping leaves out."""
    if isinstance(values, Mapping):
        unknown = [k for k in values if k not in names]
        if unknown:
            raise ConfigError(
                f"unknown joint {unknown[0]!r}; joints: {', '.join(names)}", field=f"{field}.{unknown[0]}"
            )
        out = np.array([float(values.get(n, np.inf)) for n in names])
    else:
        out = np.asarray(values, dtype=float).reshape(-1)
        if out.size != len(names):
            raise ConfigError(f"expected {len(names)} values (joints {', '.join(names)}), got {out.size}", field=field)
    if not np.all(out > 0):
        raise ConfigError(f"limits must be > 0, got {out.tolist()}", field=field)
    return out


def motion_limits(
    robot,
    *,
    enforced: bool = True,
    speed_scale: float | None = 1.0,
    acceleration: Sequence[float] | Mapping[str, float] | bool | None = None,
    max_step_deg: float | None = DEFAULT_MAX_STEP_DEG,
    margin: float = DEFAULT_MARGIN,
    self_collision: bool = True,
) -> MotionLimits:
    """The limits of ``robot`` (a RobotModel) by the module docstring's rules. ``speed_scale``
    None: no speed limit; ``acceleration`` None: the datasheet's, where known (False: none); ``max_step_deg``
    None: no step bound. ConfigError (field ``limits.*``) for bad values."""
    if not enforced:
        return MotionLimits.off(robot.nq)
    names = robot.joint_names
    sources = {"position": "robot model (the URDF's, or robot.limits)"}
    if speed_scale is not None and not speed_scale > 0:
        raise ConfigError(f"must be > 0 (got {speed_scale})", field="limits.speed_scale")
    urdf_velocity = np.asarray(robot.model.velocityLimit, dtype=float)
    velocity = np.where((urdf_velocity > 0) & np.isfinite(urdf_velocity), urdf_velocity, np.inf)
    if speed_scale is None:
        velocity, sources["velocity"] = np.full(robot.nv, np.inf), "none"
    else:
        velocity = velocity * speed_scale
        sources["velocity"] = "urdf" + (f" x {speed_scale:g}" if speed_scale != 1.0 else "")
    if acceleration is False:
        accel, sources["acceleration"] = np.full(robot.nv, np.inf), "none (config)"
    elif acceleration is not None and acceleration is not True:
        accel, sources["acceleration"] = _per_joint(acceleration, names, field="limits.acceleration"), "config"
    else:
        accel, sources["acceleration"] = np.full(robot.nv, np.inf), "none"
        for source, table in DATASHEET_ACCELERATION.values():
            if set(names) <= set(table):
                accel, sources["acceleration"] = np.array([table[n] for n in names]), source
                break
    if max_step_deg is not None and not max_step_deg > 0:
        raise ConfigError(f"must be > 0 (got {max_step_deg})", field="limits.max_joint_step_deg")
    if not margin >= 0:
        raise ConfigError(f"must be >= 0 (got {margin})", field="limits.margin")
    max_step = np.inf if max_step_deg is None else float(np.radians(max_step_deg))
    sources["max_step"] = "none" if max_step_deg is None else f"{max_step_deg:g} deg"
    return MotionLimits(
        robot.lower_limits.copy(),
        robot.upper_limits.copy(),
        velocity,
        accel,
        max_step,
        float(margin),
        enforced=True,
        self_collision=bool(self_collision),
        sources=sources,
    )
