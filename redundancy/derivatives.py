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
sphere obstacles the slide has a closed form (closest point on a segment); for other shapes it
comes from central differences of the coal query under the link's rigid motion exp(h S_i).
All of it is checked against finite differences in tests/test_derivatives.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from .errors import ModelError
from .linalg import PseudoInverse

__all__ = ["KinematicDerivatives", "PairDerivatives", "pseudo_inverse_derivatives", "cross"]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b along the last axis, broadcasting (np.cross is several times slower on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


class KinematicDerivatives:
    """Precomputed joint-tree structure of a model, for derivatives of its Jacobians."""

    def __init__(self, model: pin.Model) -> None:
        for j in range(1, model.njoints):
            if model.nvs[j] != 1 or model.nqs[j] != 1:
                raise ModelError(f"exact sensitivities need 1-DOF joints; joint "
                                 f"{model.names[j]!r} has nq={model.nqs[j]}, nv={model.nvs[j]}",
                                 field="scheme.shooting.sensitivities")
        self.model = model
        n = model.nv
        self.column_joint = np.array([next(j for j in range(1, model.njoints) if model.idx_vs[j] == c)
                                      for c in range(n)])
        ancestors = np.zeros((n, n), dtype=bool)
        for i in range(n):
            for j in range(n):
                ancestors[i, j] = self._strict_ancestor(int(self.column_joint[i]), int(self.column_joint[j]))
        self.ancestors = ancestors
        self._support: dict[int, np.ndarray] = {}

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

    def twist_derivatives(self, S: np.ndarray) -> np.ndarray:
        """dS[i] = dS/dq_i, shape (nv, 6, nv), from the world twists S (6 x nv)."""
        v, w = S[:3].T, S[3:].T  # (n, 3)
        lin = cross(w[:, None, :], v[None, :, :]) - cross(w[None, :, :], v[:, None, :])
        ang = cross(w[:, None, :], w[None, :, :])
        dS = np.concatenate([lin, ang], axis=2)  # [i, j, 6]
        dS *= self.ancestors[:, :, None]
        return dS.transpose(0, 2, 1)

    def point_jacobian(self, S: np.ndarray, joint: int, point: np.ndarray) -> np.ndarray:
        """J_p (3 x nv) of the point fixed on the body of ``joint`` now at ``point``."""
        return (S[:3] - pin.skew(point) @ S[3:]) * self.support(joint)

    def point_jacobian_derivative(self, S: np.ndarray, dS: np.ndarray, joint: int,
                                  point: np.ndarray, Jp: np.ndarray) -> np.ndarray:
        """d J_p / dq_i for the body-fixed point, shape (nv, 3, nv)."""
        mask = self.support(joint)
        body = (dS[:, :3, :] - pin.skew(point) @ dS[:, 3:, :]) * mask
        W = S[3:] * mask
        # - skew(J_p[:, i]) W  ==  cross(W columns, J_p[:, i])
        moving = cross(W.T[None, :, :], Jp.T[:, None, :]).transpose(0, 2, 1)
        return body + moving

    def angular_derivative(self, dS: np.ndarray, joint: int) -> np.ndarray:
        """d W_b / dq_i, shape (nv, 3, nv): the angular rows of the body's Jacobian."""
        return dS[:, 3:, :] * self.support(joint)


def pseudo_inverse_derivatives(J: np.ndarray, dJ: np.ndarray, inverse: PseudoInverse) -> tuple[np.ndarray, np.ndarray]:
    """dJ+[i] (nv, n, m) and dN[i] (nv, n, n) from J (m x n) and dJ[i] = dJ/dq_i (nv, m, n)."""
    gram = J @ J.T
    pinv, N = inverse.pinv, inverse.null_projector
    dJT = dJ.transpose(0, 2, 1)
    if inverse.damping == 0.0:
        dpinv = N @ dJT @ np.linalg.inv(gram) - pinv @ dJ @ pinv
    else:  # the damped J+ = J^T (J J^T + mu^2 I)^-1, mu^2 held constant
        M_inv = np.linalg.inv(gram + inverse.damping * np.eye(len(gram)))
        dpinv = dJT @ M_inv - J.T @ M_inv @ (dJ @ J.T + J @ dJT) @ M_inv
    X = N @ dJT @ np.linalg.pinv(gram) @ J
    dN = -(X + X.transpose(0, 2, 1))
    return dpinv, dN


@dataclass(frozen=True, eq=False)
class PairDerivatives:
    """Per pair, derivatives with respect to q (last axis) of the collidable point and its pair."""

    witness: np.ndarray  #: (P, 3, nv) d x_k / dq, sliding included
    clearance: np.ndarray  #: (P, nv) d clearance / dq
    away: np.ndarray  #: (P, 3, nv) d n/dq, n the unit vector from the obstacle to the robot
    jacobian: np.ndarray  #: (P, nv, 3, nv) d J_k / dq_i, sliding included


def pair_derivatives(proximity, snapshot, kinematics: KinematicDerivatives, S: np.ndarray,
                     dS: np.ndarray, t: float, *, step: float = 1e-6) -> PairDerivatives:
    """Derivatives of every pair of ``snapshot`` (taken at the current robot data)."""
    n = S.shape[1]
    P = proximity.size
    d_witness = np.zeros((P, 3, n))
    d_clear = np.zeros((P, n))
    d_away = np.zeros((P, 3, n))
    d_jac = np.zeros((P, n, 3, n))
    gm, gd = proximity.geometry_model, proximity.geometry_data
    for i, pair in enumerate(proximity.pairs):
        gid = int(snapshot.geometry[i])
        joint = int(snapshot.joint[i])
        geom = gm.geometryObjects[gid].geometry
        obstacle = proximity.obstacles[pair.obstacle_index]
        oMg = gd.oMg[gid]
        if isinstance(geom, (coal.Capsule, coal.Sphere)) and obstacle.shape == "sphere":
            dx, dd, dn = _capsule_sphere(kinematics, S, joint, oMg, geom, obstacle.center_at(t))
        else:
            dx, dd, dn = _by_rigid_motion(kinematics, S, joint, oMg, geom, obstacle, t, step)
        d_witness[i], d_clear[i], d_away[i] = dx, dd, dn
        Jk = snapshot.jacobian[i]
        body = kinematics.point_jacobian_derivative(S, dS, joint, snapshot.witness[i], Jk)
        slide = dx - Jk  # velocity of x_k relative to the body, per column
        W = S[3:] * kinematics.support(joint)
        # d/dp J_point [delta] = -skew(delta) W = cross(W columns, delta)
        d_jac[i] = body + cross(W.T[None, :, :], slide.T[:, None, :]).transpose(0, 2, 1)
    return PairDerivatives(d_witness, d_clear, d_away, d_jac)


def _capsule_sphere(kin, S, joint, oMg, geom, center):
    """Closed form: the closest point of the capsule's segment a-b to the sphere centre c."""
    half = geom.halfLength if isinstance(geom, coal.Capsule) else 0.0
    link_radius = geom.radius
    a = oMg.act(np.array([0.0, 0.0, -half]))
    b = oMg.act(np.array([0.0, 0.0, half]))
    Ja, Jb = kin.point_jacobian(S, joint, a), kin.point_jacobian(S, joint, b)
    ab = b - a
    L2 = float(ab @ ab)
    if L2 > 0.0:
        t = float((center - a) @ ab) / L2
        s = min(max(t, 0.0), 1.0)
        dab = Jb - Ja
        dt = ((center - a) @ dab - ab @ Ja) / L2 - 2.0 * t * (ab @ dab) / L2
        ds = dt if 0.0 < t < 1.0 else np.zeros_like(dt)
    else:
        s, dab, ds = 0.0, np.zeros_like(Ja), np.zeros(Ja.shape[1])
    x_seg = a + s * ab
    dx_seg = Ja + s * dab + np.outer(ab, ds)
    offset = x_seg - center
    rho = float(np.linalg.norm(offset))
    away = offset / rho
    d_away = (np.eye(3) - np.outer(away, away)) @ dx_seg / rho
    return dx_seg - link_radius * d_away, away @ dx_seg, d_away


def _by_rigid_motion(kin, S, joint, oMg, geom, obstacle, t, h):
    """Central differences of the coal query with the link moved rigidly by exp(+-h S_i)."""
    n = S.shape[1]
    mask = kin.support(joint)
    T_obstacle = coal.Transform3s(obstacle.rotation, obstacle.center_at(t))
    dx, dd, dn = np.zeros((3, n)), np.zeros(n), np.zeros((3, n))
    request = coal.DistanceRequest()
    for i in np.flatnonzero(mask):
        sample = []
        for sign in (1.0, -1.0):
            M = pin.exp6(pin.Motion(sign * h * S[:, i])) * oMg
            result = coal.DistanceResult()
            coal.distance(geom, coal.Transform3s(M.rotation, M.translation), obstacle.geometry,
                          T_obstacle, request, result)
            sample.append((result.getNearestPoint1(), result.min_distance, -np.asarray(result.normal)))
        (p1, d1, n1), (p2, d2, n2) = sample
        dx[:, i] = (p1 - p2) / (2 * h)
        dd[i] = (d1 - d2) / (2 * h)
        dn[:, i] = (n1 - n2) / (2 * h)
    return dx, dd, dn
