"""pink (pin-pink) on a built-in Panda scene: the peer's differential-IK step, timed like ours.

pink follows the scene's path with a frame task on the end-effector (position cost 1,
orientation cost 0: our task is the position) and a posture task (cost 1e-3, at q0), solved
by daqp (else quadprog) with pink's default limits (configuration and velocity), one
``Configuration.update`` + ``solve_ik`` + ``integrate`` per path point, dt = the path's. With
the barrier, pink's ``SelfCollisionBarrier`` holds the scene's pairs (the collidable links'
geometries against the same obstacle, d_min = 0.02 m). A benchmark-only dependency: the
``bench`` extra.
"""

from __future__ import annotations

import importlib.util

import numpy as np

__all__ = ["available", "solver", "PinkFollower", "followers", "rows"]


def available() -> bool:
    """Whether pink and a QP solver it can use are installed."""
    if importlib.util.find_spec("pink") is None:
        return False
    try:
        solver()
    except RuntimeError:
        return False
    return True


def solver() -> str:
    """The QP solver pink uses here: daqp, else quadprog."""
    import qpsolvers

    for name in ("daqp", "quadprog"):
        if name in qpsolvers.available_solvers:
            return name
    raise RuntimeError("pink needs daqp or quadprog (pip install daqp)")


class PinkFollower:
    """pink tracking ``problem``'s path, optionally with its collision barrier."""

    def __init__(self, problem, *, barrier: bool, limits: bool = True) -> None:
        import pink
        import pinocchio as pin
        from pink.barriers import SelfCollisionBarrier

        self.problem = problem
        robot = problem.robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.collision_model = _pair_geometry(problem) if barrier else None
        self.collision_data = pin.GeometryData(self.collision_model) if barrier else None
        self.frame = robot.end_effector
        self.tasks = [pink.FrameTask(self.frame, position_cost=1.0, orientation_cost=0.0), pink.PostureTask(cost=1e-3)]
        self.barriers = (
            [SelfCollisionBarrier(n_collision_pairs=len(self.collision_model.collisionPairs), d_min=0.02)]
            if barrier
            else []
        )
        self.limits = None if limits else []
        self.solver = solver()
        self.dt = float(problem.path.dt)
        self._pink, self._pin = pink, pin

    def follow(self) -> np.ndarray:
        """Run the path once from q0; the configurations reached, (N+1, nq)."""
        pink, pin = self._pink, self._pin
        problem = self.problem
        configuration = pink.Configuration(
            self.model,
            self.data,
            problem.q0.copy(),
            collision_model=self.collision_model,
            collision_data=self.collision_data,
        )
        frame_task, posture = self.tasks
        posture.set_target(problem.q0)
        start = configuration.get_transform_frame_to_world(self.frame)
        rows = problem.robot.task_rows
        targets = problem.path.targets
        out = np.empty((len(targets), self.model.nq))
        out[0] = configuration.q
        for k in range(1, len(targets)):
            position = start.translation.copy()
            position[rows] = targets[k]
            frame_task.set_target(pin.SE3(start.rotation, position))
            velocity = pink.solve_ik(
                configuration,
                self.tasks,
                self.dt,
                solver=self.solver,
                limits=self.limits,
                barriers=self.barriers,
                safety_break=False,
            )
            configuration.integrate_inplace(velocity, self.dt)  # also updates the kinematics
            out[k] = configuration.q
        return out


def followers(problem) -> dict[str, PinkFollower]:
    """The pink variants measured: default limits, no limits, default limits + barrier."""
    return {
        "plain": PinkFollower(problem, barrier=False),
        "unlimited": PinkFollower(problem, barrier=False, limits=False),
        "barrier": PinkFollower(problem, barrier=True),
    }


def rows(name: str, problem, followers: dict, best: dict, *, least_norm_us: float, costate_us: float) -> list:
    """pink's rows from the timings ``best`` (s per path, by ``"pink " + key``); ratios are
    ours / pink's: our least-norm and costate (one-step) steps, us, measured in the same rounds."""
    from .row import Row

    segments = problem.path.targets.shape[0] - 1
    us = {key: best[f"pink {key}"] * 1e6 / segments for key in followers}
    ln, cs = least_norm_us, costate_us
    guarded = followers["barrier"]
    clearance = _min_clearance(problem, guarded.follow())
    solver_name = guarded.solver
    return [
        Row(
            name,
            "pink step (frame + posture)",
            us["plain"],
            "us",
            ln / us["plain"],
            "ours: least-norm step / pink",
            {"solver": solver_name, "limits": "default"},
        ),
        Row(
            name,
            "pink step, no limits",
            us["unlimited"],
            "us",
            ln / us["unlimited"],
            "ours: least-norm step / pink",
            {"solver": solver_name, "limits": "none"},
        ),
        Row(
            name,
            "pink step + collision barrier",
            us["barrier"],
            "us",
            cs / us["barrier"],
            "ours: costate step, one-step / pink",
            {
                "solver": solver_name,
                "pairs": len(guarded.collision_model.collisionPairs),
                "min_clearance_m": round(clearance, 4),
            },
        ),
    ]


def _pair_geometry(problem):
    """A geometry model holding only the scene's pairs: the collidable links' geometries and the
    obstacles (pink evaluates every geometry and pair of its model)."""
    import pinocchio as pin

    source = problem.proximity.geometry_model
    used = sorted({i for cp in source.collisionPairs for i in (cp.first, cp.second)})
    gm = pin.GeometryModel()
    new = {old: gm.addGeometryObject(source.geometryObjects[old].copy()) for old in used}
    for cp in source.collisionPairs:
        gm.addCollisionPair(pin.CollisionPair(new[cp.first], new[cp.second]))
    return gm


def _min_clearance(problem, qs: np.ndarray) -> float:
    """The smallest clearance of the scene's pairs along configurations ``qs``."""
    from ..kinematics.state import KinematicState

    state, proximity = KinematicState(problem.robot), problem.proximity
    worst = float("inf")
    for k, q in enumerate(qs):
        snapshot = proximity.compute(state.update(q), k * problem.path.dt)
        if snapshot.clearance.size:
            worst = min(worst, float(snapshot.clearance.min()))
    return worst
