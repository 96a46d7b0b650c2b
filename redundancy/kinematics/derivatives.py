"""Derivatives with respect to q of the quantities a step uses: J_e, J_e+, N, and per pair the
collidable point x_k, its Jacobian J_k, the clearance and the normal.

They make the exact sensitivities of a rollout (``shooting.sensitivities: exact``). For a chain
of 1-DOF joints with world twists S_j (the columns of Pinocchio's WORLD Jacobian ``data.J``):

* ``dS_j/dq_i = [S_i, S_j]`` (the Lie bracket) when joint i is a strict ancestor of joint j, else 0;
* a point p fixed on body b has ``J_p = (V - skew(p) W) M_b`` (V, W: linear and angular rows of S,
  M_b: the columns that move b), and ``dJ_p/dq_i = (dV_i - skew(p) dW_i) M_b - skew(J_p[:, i]) W M_b``;
* with M = J J^T: ``dJ+ = N dJ^T M^-1 - J+ dJ J+`` and ``dN = -(X + X^T)``, ``X = N dJ^T M^-1 J``
  (the damping mu^2, when on, is held constant).

Collidable points slide along their link as q changes: for capsule and sphere links against
sphere obstacles the slide has a closed form (closest point on a segment); for other shapes
(boxes, meshes, a decomposed mesh's nearest piece, octrees) it comes from central differences
of the coal query under the link's rigid motion exp(h S_i).
Self pairs (link a, link b) have their own module (:mod:`.self_pair_derivatives`). All of it
is checked against finite differences in tests/test_derivatives.py and
tests/test_self_collision.py.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from ..compat import distance_checked, octree_distance_swapped
from ..errors import ModelError
from .linalg import PseudoInverse
from .self_pair_derivatives import self_pair_derivatives

__all__ = ["KinematicDerivatives", "PairDerivatives", "pseudo_inverse_derivatives", "pair_derivatives"]


#: cross products row by row: (a x b)[r] = a[_R1[r]] b[_R2[r]] - a[_R2[r]] b[_R1[r]]
_R1, _R2 = np.array([1, 2, 0]), np.array([2, 0, 1])
#: the same rows among the angular rows 3-5 of a twist
_W1, _W2 = _R1 + 3, _R2 + 3


def _skew(x) -> np.ndarray:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def _linear_maps():
    """Constant maps from vectors to the matrices built of them, as one matmul each:
    twist (6) -> ad (6 x 6), point p (3) -> [0 | -skew(p)] (3 x 6), vector (3) -> -skew (3 x 3)."""
    ad = np.zeros((6, 6, 6))
    offset = np.zeros((3, 3, 6))
    minus_skew = np.zeros((3, 3, 3))
    for k, e in enumerate(np.eye(6)):
        ad[k, :3, :3] = ad[k, 3:, 3:] = _skew(e[3:])
        ad[k, :3, 3:] = _skew(e[:3])
    for k, e in enumerate(np.eye(3)):
        offset[k, :, 3:] = minus_skew[k] = -_skew(e)
    return ad.reshape(6, 36), offset.reshape(3, 18), minus_skew.reshape(3, 9)


#: twist -> ad(twist) = [[skew(w), skew(v)], [0, skew(w)]] (the motion cross product), flat;
#: point -> the angular part of [I | -skew(p)] (flat 3 x 6); vector -> -skew(vector) (flat 3 x 3)
_AD, _POINT, _MINUS_SKEW = _linear_maps()
#: the linear part of [I | -skew(p)], flat
_POINT_BASE = np.hstack([np.eye(3), np.zeros((3, 3))]).ravel()


class KinematicDerivatives:
    """Precomputed joint-tree structure of a model, for derivatives of its Jacobians."""

    def __init__(self, model: pin.Model) -> None:
        for j in range(1, model.njoints):
            if model.nvs[j] != 1 or model.nqs[j] != 1:
                raise ModelError(
                    f"exact sensitivities need 1-DOF joints; joint "
                    f"{model.names[j]!r} has nq={model.nqs[j]}, nv={model.nvs[j]}",
                    field="scheme.shooting.sensitivities",
                )
        self.model = model
        n = model.nv
        self.column_joint = np.array(
            [next(j for j in range(1, model.njoints) if model.idx_vs[j] == c) for c in range(n)]
        )
        ancestors = np.zeros((n, n), dtype=bool)
        for i in range(n):
            for j in range(n):
                ancestors[i, j] = self._strict_ancestor(int(self.column_joint[i]), int(self.column_joint[j]))
        self.ancestors = ancestors
        self._ancestor_mask = ancestors[:, None, :].astype(float)  # (i, 1, j)
        self._support: dict[int, np.ndarray] = {}
        self._supports: dict[tuple[int, ...], np.ndarray] = {}

    def _strict_ancestor(self, a: int, b: int) -> bool:
        while b > 0:
            b = int(self.model.parents[b])
            if b == a:
                return True
        return False

    def support(self, joint: int) -> np.ndarray:
        """Columns (bool, nv) whose joints move the body of ``joint``."""
        mask = self._support.get(joint)
        if mask is None:
            supports = {int(s) for s in self.model.supports[joint]}
            mask = np.array([int(c) in supports for c in self.column_joint])
            self._support[joint] = mask
        return mask

    def supports(self, joints) -> np.ndarray:
        """(P, nv) 0/1: the :meth:`support` of each joint of ``joints``, as floats."""
        key = tuple(int(j) for j in joints)
        masks = self._supports.get(key)
        if masks is None:
            masks = np.array([self.support(j) for j in key], dtype=float).reshape(len(key), -1)
            masks.setflags(write=False)
            self._supports[key] = masks
        return masks

    def twist_derivatives(self, S: np.ndarray) -> np.ndarray:
        """dS[i] = dS/dq_i, shape (nv, 6, nv), from the world twists S (6 x nv): the bracket
        [S_i, S_j] = ad(S_i) S_j where joint i is a strict ancestor of joint j."""
        n = S.shape[1]
        ad = (S.T @ _AD).reshape(n * 6, 6)  # rows (i, a)
        return (ad @ S).reshape(n, 6, n) * self._ancestor_mask

    def point_jacobian(self, S: np.ndarray, joint: int, point: np.ndarray) -> np.ndarray:
        """J_p (3 x nv) of the point fixed on the body of ``joint`` now at ``point``."""
        return self.point_jacobians(S, self.supports([joint]), np.reshape(point, (1, 3)))[0]

    def point_jacobians(self, S: np.ndarray, masks: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(P, 3, nv): J_p = V + W x p of body-fixed points ``points`` (P, 3) on the bodies
        whose :meth:`supports` are ``masks`` (P, nv)."""
        return (
            S[:3]
            + (
                S.take(_W1, axis=0) * points.take(_R2, axis=1)[:, :, None]
                - S.take(_W2, axis=0) * points.take(_R1, axis=1)[:, :, None]
            )
        ) * masks[:, None, :]

    def point_jacobian_derivative(
        self, S: np.ndarray, dS: np.ndarray, joint: int, point: np.ndarray, Jp: np.ndarray
    ) -> np.ndarray:
        """d J_p / dq_i for the body-fixed point, shape (nv, 3, nv)."""
        return self.point_jacobian_derivatives(S, dS, self.supports([joint]), np.reshape(point, (1, 3)), Jp[None])[0]

    def point_jacobian_derivatives(
        self, S: np.ndarray, dS: np.ndarray, masks: np.ndarray, points: np.ndarray, velocities: np.ndarray
    ) -> np.ndarray:
        """(P, nv, 3, nv): d/dq_i of the Jacobians of the points ``points`` (P, 3) on the bodies
        of ``masks`` (P, nv), whose velocities per column are ``velocities`` (P, 3, nv): J_p for a
        body-fixed point, dx/dq for a point that slides on its body. Column c, joint i:
        ``([I | -skew(p)] dS_i)_c - skew(velocities_i) W_c`` on the columns c that move the body."""
        P, n = points.shape[0], S.shape[1]
        offset = (_POINT_BASE + points @ _POINT).reshape(P * 3, 6)  # [I | -skew(p)], rows (P, r)
        body = (offset @ dS.transpose(1, 0, 2).reshape(6, n * n)).reshape(P, 3, n, n)  # (P, r, i, c)
        W = S[3:] * masks[:, None, :]  # (P, 3, c)
        turn = (velocities.transpose(0, 2, 1) @ _MINUS_SKEW).reshape(P, n * 3, 3)  # rows (i, r)
        moving = (turn @ W).reshape(P, n, 3, n)
        return body.transpose(0, 2, 1, 3) * masks[:, None, None, :] + moving

    def angular_derivative(self, dS: np.ndarray, joint: int) -> np.ndarray:
        """d W_b / dq_i, shape (nv, 3, nv): the angular rows of the body's Jacobian."""
        return dS[:, 3:, :] * self.support(joint)


def pseudo_inverse_derivatives(J: np.ndarray, dJ: np.ndarray, inverse: PseudoInverse) -> tuple[np.ndarray, np.ndarray]:
    """dJ+[i] (nv, n, m) and dN[i] (nv, n, n) from J (m x n) and dJ[i] = dJ/dq_i (nv, m, n)."""
    pinv, N = inverse.pinv, inverse.null_projector
    dJT = dJ.transpose(0, 2, 1)
    if inverse.damping == 0.0:
        # J+ = J^T M^-1 (M = J J^T), so M^-1 = J+^T J+ and M^-1 J = J+^T: B = N dJ^T M^-1 gives
        # dJ+ = B - J+ dJ J+ and X = B J
        B = N @ dJT @ (pinv.T @ pinv)
        dpinv = B - pinv @ (dJ @ pinv)
        X = B @ J
    else:  # the damped J+ = J^T (J J^T + mu^2 I)^-1, mu^2 held constant
        gram = J @ J.T
        M_inv = np.linalg.inv(gram + inverse.damping * np.eye(len(gram)))
        dpinv = dJT @ M_inv - J.T @ M_inv @ (dJ @ J.T + J @ dJT) @ M_inv
        X = N @ dJT @ np.linalg.pinv(gram) @ J
    dN = -(X + X.transpose(0, 2, 1))
    return dpinv, dN


@dataclass(frozen=True, eq=False)
class PairDerivatives:
    """Per pair, derivatives with respect to q (last axis) of the collidable point and its pair."""

    witness: np.ndarray  #: (P, 3, nv) d x_k / dq, sliding included; self pairs: d(x_a - x_b)/dq
    clearance: np.ndarray  #: (P, nv) d clearance / dq
    #: (P, 3, nv) d n/dq, n the unit vector from the obstacle to the robot (self: from b to a)
    away: np.ndarray
    #: (P, nv, 3, nv) d J_k / dq_i, sliding included; self pairs: d(J_a(x_a) - J_b(x_b))/dq_i
    jacobian: np.ndarray


def pair_derivatives(
    proximity,
    snapshot,
    kinematics: KinematicDerivatives,
    S: np.ndarray,
    dS: np.ndarray,
    t: float,
    *,
    step: float = 1e-6,
) -> PairDerivatives:
    """Derivatives of every pair of ``snapshot`` (taken at the current robot data): the
    obstacle pairs here, the self pairs (after them) by
    :func:`redundancy.kinematics.self_pair_derivatives.self_pair_derivatives`."""
    count = proximity.obstacle_count
    obstacle = _obstacle_pair_derivatives(proximity, snapshot, kinematics, S, dS, t, step, count)
    if count == proximity.size:
        return obstacle
    rows = np.arange(count, proximity.size)
    own = self_pair_derivatives(
        proximity,
        snapshot,
        kinematics,
        S,
        dS,
        rows,
        lambda gid: _link_shape(proximity, gid),
        _placements(proximity),
        step=step,
    )
    parts = (obstacle.witness, obstacle.clearance, obstacle.away, obstacle.jacobian)
    return PairDerivatives(*(np.concatenate([a, b]) for a, b in zip(parts, own)))


def _obstacle_pair_derivatives(proximity, snapshot, kinematics, S, dS, t, step, P) -> PairDerivatives:
    """Derivatives of the first ``P`` pairs of ``snapshot``: the robot-obstacle pairs."""
    n = S.shape[1]
    d_witness = np.empty((P, 3, n))
    d_clear = np.empty((P, n))
    d_away = np.empty((P, 3, n))
    if P == 0:
        return PairDerivatives(d_witness, d_clear, d_away, np.empty((0, n, 3, n)))
    masks = kinematics.supports(snapshot.joint[:P])
    shapes = [_link_shape(proximity, int(g)) for g in snapshot.geometry[:P]]
    closed = [
        i
        for i, (shape, pair) in enumerate(zip(shapes, proximity.pairs[:P]))
        if shape[0] is not None and proximity.obstacles[pair.obstacle_index].shape == "sphere"
    ]
    if len(closed) == P:
        d_witness, d_clear, d_away = _capsule_sphere(proximity, kinematics, S, masks, closed, shapes, snapshot, t)
    else:
        if closed:
            dx, dd, dn = _capsule_sphere(proximity, kinematics, S, masks, closed, shapes, snapshot, t)
            d_witness[closed], d_clear[closed], d_away[closed] = dx, dd, dn
        exp6, poses = {}, {}  # exp(+-h S_i) per column and obstacle poses, shared by the pairs
        placements = _placements(proximity)
        request = proximity.request  # the proximity's distance tolerance, not coal's default
        for i, pair in enumerate(proximity.pairs[:P]):
            if i in closed:
                continue
            gid = int(snapshot.geometry[i])
            obstacle = proximity.obstacles[pair.obstacle_index]
            pose = poses.get(pair.obstacle_index)
            if pose is None:
                pose = poses[pair.obstacle_index] = coal.Transform3s(obstacle.rotation, obstacle.center_at(t))
            piece = proximity.geometry_model.geometryObjects[int(snapshot.other_geometry[i])].geometry
            d_witness[i], d_clear[i], d_away[i] = _by_rigid_motion(
                kinematics,
                S,
                int(snapshot.joint[i]),
                placements[gid],
                shapes[i][2],
                obstacle,
                t,
                step,
                exp6=exp6,
                obstacle_pose=pose,
                request=request,
                obstacle_geometry=piece,
            )
    # J_k's columns move with the body and with the slide of x_k along it: the velocity of the
    # point per column is dx_k/dq (J_k + slide)
    d_jac = kinematics.point_jacobian_derivatives(S, dS, masks, snapshot.witness[:P], d_witness)
    return PairDerivatives(d_witness, d_clear, d_away, d_jac)


#: per Proximity: its link geometries by id (:func:`_link_shape`) and placements (:func:`_placements`)
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _link_shape(proximity, gid: int):
    """(half length or None, radius, geometry) of robot geometry ``gid``: a half length for
    capsules (0 for spheres), None for other shapes."""
    cache = _CACHE.get(proximity)
    if cache is None:
        cache = _CACHE[proximity] = {}
    shape = cache.get(gid)
    if shape is None:
        geom = proximity.geometry_model.geometryObjects[gid].geometry
        if isinstance(geom, coal.Capsule):
            shape = (float(geom.halfLength), float(geom.radius), geom)
        elif isinstance(geom, coal.Sphere):
            shape = (0.0, float(geom.radius), geom)
        else:
            shape = (None, None, geom)
        cache[gid] = shape
    return shape


def _capsule_sphere(proximity, kin, S, masks, pairs, shapes, snapshot, t):
    """Closed form for ``pairs`` (capsule or sphere links, sphere obstacles): the closest point
    x = a + s (b - a) of each capsule's segment a-b to the sphere centre c, all pairs at once.
    With t = (c - a).ab / |ab|^2 and s = clip(t, 0, 1), inside the segment
    dt = (u.J_b - (u + ab).J_a) / |ab|^2, u = c - a - 2 t ab."""
    G = len(pairs)
    half = np.array([shapes[i][0] for i in pairs])
    link_radius = np.array([shapes[i][1] for i in pairs])
    placements = _placements(proximity)
    frames = np.array([placements[int(snapshot.geometry[i])].homogeneous for i in pairs])  # (G, 4, 4)
    origin, axis = frames[:, :3, 3], frames[:, :3, 2] * half[:, None]
    a, b = origin - axis, origin + axis
    center = np.array([proximity.obstacles[proximity.pairs[i].obstacle_index].center_at(t) for i in pairs])
    m = masks[pairs]
    ends = np.concatenate([a, b], axis=1).reshape(2 * G, 3)  # a_0, b_0, a_1, b_1, ...
    Jab = kin.point_jacobians(S, m.repeat(2, axis=0), ends).reshape(G, 6, -1)  # rows J_a, J_b
    Ja = Jab[:, :3]
    ab = b - a
    ca = center - a
    L2 = (ab * ab).sum(axis=1)
    segments = all(shapes[i][0] > 0.0 for i in pairs)  # spheres: a = b, no slide
    L2s = L2 if segments else np.where(L2 > 0.0, L2, 1.0)
    tt = (ca * ab).sum(axis=1) / L2s
    if not segments:
        tt = np.where(L2 > 0.0, tt, 0.0)
    s = np.minimum(np.maximum(tt, 0.0), 1.0)
    u = ca - 2.0 * tt[:, None] * ab
    coefficients = np.concatenate([-(u + ab), u], axis=1)[:, None, :]  # (G, 1, 6)
    inside = (tt > 0.0) & (tt < 1.0)
    ds = (coefficients @ Jab)[:, 0] / L2s[:, None] * inside[:, None]  # (G, n), 0 at the ends
    dx_seg = Ja + s[:, None, None] * (Jab[:, 3:] - Ja) + ab[:, :, None] * ds[:, None, :]
    offset = a + s[:, None] * ab - center
    rho = np.sqrt((offset * offset).sum(axis=1))
    away = offset / rho[:, None]
    along = (away[:, None, :] @ dx_seg)[:, 0]  # away . dx_seg, (G, n)
    d_away = (dx_seg - away[:, :, None] * along[:, None, :]) / rho[:, None, None]
    return dx_seg - link_radius[:, None, None] * d_away, along, d_away


def _placements(proximity) -> list:
    """The geometry placements oMg of ``proximity``'s data, as views (updated in place)."""
    cache = _CACHE.get(proximity)
    if cache is None:
        cache = _CACHE[proximity] = {}
    views = cache.get("placements")
    if views is None or views[0] is not proximity.geometry_data:
        views = cache["placements"] = (proximity.geometry_data, list(proximity.geometry_data.oMg))
    return views[1]


def _by_rigid_motion(
    kin, S, joint, oMg, geom, obstacle, t, h, *, request, exp6=None, obstacle_pose=None, obstacle_geometry=None
):
    """Central differences of the coal query (``request``: its tolerances) with the link moved
    rigidly by exp(+-h S_i); ``exp6`` caches the motions per column across calls,
    ``obstacle_pose`` is the obstacle's placement at t, ``obstacle_geometry`` the piece queried
    (default ``obstacle.geometry``)."""
    other = obstacle.geometry if obstacle_geometry is None else obstacle_geometry
    swapped = isinstance(other, coal.OcTree) and octree_distance_swapped()  # octree's point first
    n = S.shape[1]
    mask = kin.support(joint)
    T_obstacle = coal.Transform3s(obstacle.rotation, obstacle.center_at(t)) if obstacle_pose is None else obstacle_pose
    columns = np.flatnonzero(mask)
    exp6 = {} if exp6 is None else exp6
    points = np.empty((2, len(columns), 3))
    distances = np.empty((2, len(columns)))
    normals = np.empty((2, len(columns), 3))
    for c, i in enumerate(columns):
        motions = exp6.get(i)
        if motions is None:
            motions = exp6[i] = [pin.exp6(pin.Motion(sign * h * S[:, i])) for sign in (1.0, -1.0)]
        for side, E in enumerate(motions):
            M = E * oMg
            result = coal.DistanceResult()
            placement = coal.Transform3s(M.rotation, M.translation)
            distance = coal.distance(geom, placement, other, T_obstacle, request, result)
            if distance < 0.0:  # coal's EPA may have failed (redundancy.compat)
                distance_checked(geom, placement, other, T_obstacle, request, result, distance=distance)
            points[side, c] = result.getNearestPoint2() if swapped else result.getNearestPoint1()
            distances[side, c] = result.min_distance
            normals[side, c] = -result.normal if swapped else result.normal
    dx, dd, dn = np.zeros((3, n)), np.zeros(n), np.zeros((3, n))
    dx[:, columns] = ((points[0] - points[1]) / (2 * h)).T
    dd[columns] = (distances[0] - distances[1]) / (2 * h)
    dn[:, columns] = ((-normals[0]) - (-normals[1])).T / (2 * h)
    return dx, dd, dn
