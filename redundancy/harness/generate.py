"""Random benchmark problems that are feasible by construction.

Each problem is a YAML scene: a random start inside the joint limits, a straight end-effector
path and one sphere. It is built in this order:

1. draw a start q0 (uniform inside the joint limits, 10 % of each range as margin; joints with
   a range above 2 pi in [-pi, pi]) and a straight path (a random direction; the arms 0.3 m in
   100 segments and 2 s, the planar arm 4.5 model units in 18 segments and 2 s);
2. solve it with least norm (the library's ``least-norm`` scheme, no obstacle) and draw a
   *witness*: least norm plus a smooth null-space motion (three sine modes of a random
   joint-space direction, projected onto the null space of J_e at every step), put back onto
   every path point by Newton (task error <= 1e-12 reach), inside the joint limits (0.01 rad
   margin); both motions must keep J_e's smallest singular value >= 0.01 reach;
3. place one sphere where least norm drives a collidable link into it by 1-4 cm, its deepest
   point within 15-85 % of the path, while the witness keeps at least the clearance target
   from it with every link that has geometry.

Rules every problem meets (arm units; the planar arm's are 15 times larger, ``RobotSpec.scale``:
links of 6 against about 0.4 m): the start is >= 3 cm from the sphere with every link; the
hand's path is >= 10 cm from the sphere's surface; least norm's minimum clearance (its
collidable links) is in [-4, -1] cm and its links that are not collidable keep the clearance
target; least norm stays inside the joint limits (0.01 rad margin); the witness keeps the
clearance target with every link; the sphere's radius is 4-8 cm. For the arms the hand's path
also stays >= 0.1 m above the base plane and the sphere above it (z - r >= 0). A candidate that
fails any rule is redrawn, up to ``max_attempts`` starts per problem; then generation stops
with an error (SolveError, exit code 3) that counts the starts each rule rejected.

Problem i of seed S draws from ``numpy.random.default_rng([S, i])``: the same seed gives
byte-identical files, and the first problems do not depend on ``count``. Besides each
``<name>.yaml`` the witness joint trajectory is saved as ``<name>.witness.npy`` ((N+1) x nq,
rad); ``index.json`` lists the problems with their metadata. Link geometry is measured
exactly as capsules and spheres (the three robots' collision geometry).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import ConfigError, ExitCode, SolveError
from ..io.build import load
from ..schemes import make_scheme
from ..solver.checks import check_motion
from .robots import (
    DEPTH_DRAW,
    DEPTH_RANGE,
    FLOOR_HEIGHT,
    INTERIOR,
    LIMIT_MARGIN,
    MODES,
    NULL_AMPLITUDE,
    PATH_CLEARANCE,
    Q0_MARGIN,
    RADIUS_RANGE,
    ROBOTS,
    SIGMA_MIN,
    SPHERE_TRIES,
    START_CLEARANCE,
    WITNESS_SHRINK,
    WITNESS_SHRINKS,
    WITNESS_TRIES,
    RobotSpec,
)
from .scene_text import _line_block, _num, _repo_root, _robot_block, _scene_text, _sphere_entry, _urdf_entry
from .witness import _min_singular_value, link_capsules, segment_distance, witness_motion

__all__ = ["ROBOTS", "RobotSpec", "GeneratedProblem", "witness_motion", "segment_distance", "link_capsules"]


#: the kinds of scene a generated set's problems have: one sphere on a line, or clutter
SCENE_KINDS = ("sphere", "clutter")


@dataclass(frozen=True)
class GeneratedProblem:
    """One problem written: its files and its metadata (the YAML's ``meta:``)."""

    name: str
    yaml_path: Path
    witness_path: Path
    meta: dict[str, Any]


def _draw_start(spec: RobotSpec, model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    lower, upper = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    q = np.empty(model.nq)
    for j in range(model.nq):
        lo, hi = float(lower[j]), float(upper[j])
        if hi - lo > 2 * math.pi:  # continuous (or nearly): one turn covers it
            lo, hi = -math.pi, math.pi
        m = Q0_MARGIN * (hi - lo)
        q[j] = rng.uniform(lo + m, hi - m)
    return np.round(q, 6)


def _draw_step(spec: RobotSpec, rng: np.random.Generator) -> np.ndarray:
    d = rng.normal(size=3)
    if spec.planar:
        d[2] = 0.0
    d /= np.linalg.norm(d)
    return np.round(d * spec.path_length / spec.segments, 9)


def _ee_point(model: pin.Model, frame: int, q: np.ndarray) -> np.ndarray:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[frame].translation.copy()


def _executable_witness(problem, q0, amplitudes, direction):
    """(witness, J_e's smallest singular value along it) within every limit of the problem's
    verdict (redundancy.solver.checks: joint limits, speed, acceleration, step, self clearance,
    on the obstacle-free candidate), the amplitudes shrunk by WITNESS_SHRINK where a speed,
    acceleration or step limit is left; (None, inf) if none is."""
    for _ in range(WITNESS_SHRINKS + 1):
        q_w, sigma = witness_motion(problem, q0=q0, amplitudes=amplitudes, direction=direction)
        if q_w is None:
            return None, sigma
        failed = {c.name for c in check_motion(problem, q_w).failed()}
        if not failed:
            return q_w, sigma
        if not failed <= {"speed", "acceleration", "step"}:
            return None, sigma
        amplitudes = amplitudes * WITNESS_SHRINK
    return None, math.inf


@dataclass(frozen=True)
class DrawnPath:
    """A drawn hand path: its kind, its YAML ``path:`` block and its corner points (world)."""

    kind: str  #: line, polyline or arc
    lines: list[str]
    points: np.ndarray  #: (M, 3) world: the one-sphere line's two ends, a clutter path's points
    step: np.ndarray | None = None  #: a line's step per segment


class _Generator:
    """Builds the problems of one set (one robot and task) into ``out``."""

    def __init__(
        self, spec: RobotSpec, task: str, *, seed: int, target: float, out: Path, max_attempts: int, scratch: Path
    ) -> None:
        self.spec, self.task, self.seed, self.target, self.out = spec, task, seed, target, out
        self.max_attempts, self.scratch = max_attempts, scratch
        self.urdf_out = _urdf_entry(spec, out)
        self.urdf_abs = (
            (_repo_root() / "urdf" / spec.urdf).resolve().as_posix() if spec.urdf is not None else None
        )  # for the scratch files
        base = self._load(None, _line_block(spec, np.array([-1e-3 * spec.scale, 0.0, 0.0])), name="base")
        self.model = base.robot.model
        self.frame = base.robot.ee_frame_id
        self.reach = base.robot.reach
        self.geometry = base.proximity.geometry_model  # the robot's geometry only: no obstacle
        _, _, self.radii, self.links = link_capsules(self.model, self.geometry, [pin.neutral(self.model)])
        unknown = [link for link in spec.collidable_links if link not in set(self.links)]
        if unknown:
            raise ConfigError(f"collidable links without geometry: {', '.join(unknown)}", field="--robot")
        self.collidable = np.isin(self.links, spec.collidable_links)

    def _load(self, q0: np.ndarray | None, path: list[str], *, name: str):
        """The obstacle-free least-norm problem of q0 and the ``path:`` block's lines through a
        scratch YAML; q0 None: a start known to be valid (the ready poses of configs/, zeros
        for the planar arm)."""
        spec = self.spec
        if q0 is None:
            nq = 3 if spec.planar else 7
            q0 = {
                "panda": np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]),
                "kinova": np.radians([0, 15, 180, -130, 0, 55, 90]),
            }.get(spec.name, np.zeros(nq))
        text = _scene_text(
            lines_robot=_robot_block(spec, self.task, q0, self.urdf_abs),
            spec=spec,
            name=name,
            path=path,
            obstacles=[],
            target=self.target,
            header=[],
            scheme="least-norm",
            meta=None,
            description=None,
        )
        path = self.scratch / f"{name}.yaml"
        path.write_text(text)
        return load(path)

    # the rules of one sphere
    def _clearances(self, c: np.ndarray, radius: float, caps) -> np.ndarray:
        a, b = caps
        return segment_distance(c, a, b) - self.radii - radius

    def _try_sphere(self, rng, ln_caps, w_caps, path_ends) -> dict | None:
        spec, s = self.spec, self.spec.scale
        a_ln, b_ln = ln_caps
        a_w, b_w = w_caps
        mid_ln, mid_w = (a_ln + b_ln) / 2, (a_w + b_w) / 2
        gap = np.linalg.norm(mid_ln - mid_w, axis=-1)[:, self.collidable]  # (K, Gc)
        K = len(gap)
        steps = np.arange(K)
        gap[(steps < INTERIOR[0] * (K - 1)) | (steps > INTERIOR[1] * (K - 1))] = 0.0
        weights = (gap**2).ravel()
        if not weights.sum() > 0:
            return None
        cols = np.flatnonzero(self.collidable)
        pick = rng.choice(weights.size, p=weights / weights.sum())
        k, g = divmod(int(pick), len(cols))
        g = int(cols[g])
        t = rng.uniform()
        p = a_ln[k, g] + t * (b_ln[k, g] - a_ln[k, g])
        pw = a_w[k, g] + t * (b_w[k, g] - a_w[k, g])
        d = p - pw
        d = d / max(np.linalg.norm(d), 1e-12) + 0.5 * rng.normal(size=3) / math.sqrt(3)
        axis = b_ln[k, g] - a_ln[k, g]
        if np.linalg.norm(axis) > 0:
            axis = axis / np.linalg.norm(axis)
            d = d - (d @ axis) * axis
        if spec.planar:
            d[2] = 0.0
        if not np.linalg.norm(d) > 1e-9:
            return None
        d /= np.linalg.norm(d)
        radius = round(float(rng.uniform(*RADIUS_RANGE)) * s, 4)
        depth = float(rng.uniform(*DEPTH_DRAW)) * s
        c = np.round(p + d * (self.radii[g] + radius - depth), 4)
        if spec.planar:
            c[2] = 0.0
        ln = self._clearances(c, radius, ln_caps)
        ln_collidable = float(ln[:, self.collidable].min())
        if not (-DEPTH_RANGE[1] * s <= ln_collidable <= -DEPTH_RANGE[0] * s):
            return None
        if (~self.collidable).any() and ln[:, ~self.collidable].min() < self.target:
            return None
        w = self._clearances(c, radius, w_caps)
        if w.min() < self.target or w[0].min() < START_CLEARANCE * s:
            return None
        path_clear = float(segment_distance(c, path_ends[0], path_ends[1])) - radius
        if path_clear < PATH_CLEARANCE * s:
            return None
        if not spec.planar and c[2] - radius < 0.0:
            return None
        worst = np.unravel_index(np.argmin(np.where(self.collidable, ln, np.inf)), ln.shape)
        if not INTERIOR[0] * (K - 1) <= worst[0] <= INTERIOR[1] * (K - 1):
            return None
        return {
            "center": c,
            "radius": radius,
            "least_norm_link": str(self.links[worst[1]]),
            "least_norm_step": int(worst[0]),
            "least_norm_clearance": ln_collidable,
            "witness_clearance": float(w.min()),
            "start_clearance": float(w[0].min()),
            "path_clearance": path_clear,
        }

    #: why a start was rejected, counted in the error when none is left
    REJECTIONS = (
        "hand path below z = 0.1",
        "path out of reach or start in self-collision",
        "least norm off the path, its limits or singular",
        "witness off its limits or singular",
        "no sphere met the rules",
    )
    PLACEMENTS = SPHERE_TRIES  #: obstacle placements tried per witness
    OBSTACLES = "sphere"  #: what is placed, for messages
    WITNESSES = WITNESS_TRIES  #: witnesses drawn per start

    def _name(self, index: int) -> str:
        return f"{self.spec.name}_{self.task}_{index:03d}"

    def _draw_path(self, rng: np.random.Generator, q0: np.ndarray) -> DrawnPath | None:
        """A straight path from the hand at q0; None if it passes below FLOOR_HEIGHT."""
        spec = self.spec
        step = _draw_step(spec, rng)
        p0 = _ee_point(self.model, self.frame, q0)
        p1 = p0 + spec.segments * step
        if not spec.planar and min(p0[2], p1[2]) < FLOOR_HEIGHT:
            return None
        return DrawnPath("line", _line_block(spec, step), np.array([p0, p1]), step)

    def _rejections(self) -> str:
        """More on why, for the error when no problem is found."""
        return ""

    def _draw_amplitudes(self, rng: np.random.Generator) -> np.ndarray:
        """The witness's sine-mode amplitudes, rad."""
        return rng.uniform(-NULL_AMPLITUDE, NULL_AMPLITUDE, size=MODES)

    def _motion(self, q: np.ndarray):
        """What the placement reads of a joint trajectory: the link capsules' end points."""
        return link_capsules(self.model, self.geometry, q)[:2]

    def _place(self, rng, ln_motion, w_motion, path: DrawnPath, q_w: np.ndarray) -> dict | None:
        return self._try_sphere(rng, ln_motion, w_motion, tuple(path.points))

    def _least_norm(self, problem) -> np.ndarray | None:
        """Least norm's joint trajectory, None unless it follows the path within the limits
        (LIMIT_MARGIN), away from singularities (SIGMA_MIN)."""
        reach = self.reach
        ln = make_scheme(problem, "least-norm").solve(problem).trajectory
        q_ln = np.asarray(ln.q)
        lower = problem.robot.lower_limits + LIMIT_MARGIN
        upper = problem.robot.upper_limits - LIMIT_MARGIN
        if (
            not np.all(np.isfinite(q_ln))
            or float(np.max(ln.tracking_error)) > 1e-9 * reach
            or np.any(q_ln < lower)
            or np.any(q_ln > upper)
            or _min_singular_value(problem, q_ln) < SIGMA_MIN * reach
        ):
            return None
        return q_ln

    def problem(self, index: int) -> GeneratedProblem:
        """Problem ``index``: draw until every rule holds, write it, check it through the library."""
        spec = self.spec
        rng = np.random.default_rng([self.seed, index])
        name = self._name(index)
        rejected = dict.fromkeys(self.REJECTIONS, 0)
        reasons = list(rejected)
        for attempt in range(1, self.max_attempts + 1):
            q0 = _draw_start(spec, self.model, rng)
            path = self._draw_path(rng, q0)
            if path is None:
                rejected[reasons[0]] += 1
                continue
            try:
                problem = self._load(q0, path.lines, name="candidate")
            except ConfigError:  # a path point beyond the reach, or a start in self-collision
                rejected[reasons[1]] += 1
                continue
            q_ln = self._least_norm(problem)
            if q_ln is None:
                rejected[reasons[2]] += 1
                continue
            ln_motion = self._motion(q_ln)
            witnesses = 0
            for _ in range(self.WITNESSES):
                amplitudes = self._draw_amplitudes(rng)
                direction = rng.normal(size=self.model.nv)
                q_w, sigma = _executable_witness(problem, q0, amplitudes, direction)
                if q_w is None or sigma < SIGMA_MIN * self.reach:
                    continue
                witnesses += 1
                w_motion = self._motion(q_w)
                for _ in range(self.PLACEMENTS):
                    found = self._place(rng, ln_motion, w_motion, path, q_w)
                    if found is None:
                        continue
                    written = self._write(index, name, q0, path, found, q_w, attempt)
                    if written is not None:
                        return written
            rejected[reasons[4] if witnesses else reasons[3]] += 1
        why = ", ".join(f"{n} {r}" for r, n in rejected.items() if n)
        raise SolveError(
            f"problem {index} of seed {self.seed} ({spec.name}, {self.task}): no start, "
            f"witness and {self.OBSTACLES} met every rule in {self.max_attempts} attempts ({why}"
            f"{self._rejections()}); "
            "raise --max-attempts or try another seed",
            exit_code=ExitCode.NOT_CONVERGED,
        )

    def _text(self, index, name, q0, path, found, attempts, least_norm) -> tuple[str, dict]:
        """The YAML text of a problem and its metadata, with least norm's clearance given."""
        spec, s = self.spec, self.spec.scale
        unit = "m" if s == 1.0 else "model units"
        meta = {
            "generator": "redundancy problems generate",
            "robot": spec.name,
            "task": self.task,
            "seed": self.seed,
            "index": index,
            "clearance_target": float(self.target),
            "witness_min_clearance": found["witness_clearance"],
            "least_norm_min_clearance": float(least_norm),
            "least_norm_link": found["least_norm_link"],
            "least_norm_step": found["least_norm_step"],
            "start_clearance": found["start_clearance"],
            "path_clearance": found["path_clearance"],
            "attempts": attempts,
            "witness": f"{name}.witness.npy",
        }
        header = [
            f"Generated by `redundancy problems generate --robot {spec.name} --task {self.task} "
            f"--seed {self.seed} --clearance-target {self.target:g}`: problem {index}.",
            f"A random start inside the joint limits, a straight hand path of {spec.path_length:g} {unit} "
            f"in {spec.segments} segments ({spec.duration:g} s)",
            f"and one sphere: least norm drives {found['least_norm_link']} "
            f"{-least_norm:.4g} {unit} into it, while a witness",
            f"motion (on every path point, inside the joint limits; {name}.witness.npy) keeps "
            f"{found['witness_clearance']:.4g} {unit}",
            f"(>= the target {self.target:g}) from it with every link: feasible by construction.",
        ]
        description = (
            f"random {self.task} problem {index} of seed {self.seed}: the least-norm motion "
            f"hits the sphere, a witness motion clears it by {found['witness_clearance']:.3g}"
        )
        text = _scene_text(
            lines_robot=_robot_block(spec, self.task, q0, self.urdf_out),
            spec=spec,
            name=name,
            path=path.lines,
            obstacles=[_sphere_entry("ball", found["center"], found["radius"])],
            target=self.target,
            header=header,
            scheme="global-costate",
            meta=meta,
            description=description,
        )
        return text, meta

    def _write(self, index, name, q0, path, found, q_w, attempts) -> GeneratedProblem | None:
        """Write the YAML and the witness, then check them through the library: least norm's
        minimum clearance as it measures it (the value written) must agree with ours (1e-6
        scale) and lie in the depth range; None (files removed) if not."""
        s = self.spec.scale
        text, meta = self._text(index, name, q0, path, found, attempts, found["least_norm_clearance"])
        yaml_path, witness_path = self.out / f"{name}.yaml", self.out / f"{name}.witness.npy"
        yaml_path.write_text(text)
        np.save(witness_path, np.ascontiguousarray(q_w, dtype=np.float64))
        problem = load(yaml_path, scheme="least-norm")
        measured = float(np.min(make_scheme(problem).solve(problem).trajectory.clearance))
        if (
            not (-DEPTH_RANGE[1] * s - 1e-9 <= measured <= -DEPTH_RANGE[0] * s + 1e-9)
            or abs(measured - found["least_norm_clearance"]) > 1e-6 * s
        ):
            yaml_path.unlink()
            witness_path.unlink()
            return None
        if _num(measured, 6) != _num(found["least_norm_clearance"], 6):
            text, meta = self._text(index, name, q0, path, found, attempts, measured)
            yaml_path.write_text(text)
        return GeneratedProblem(name, yaml_path, witness_path, meta)
