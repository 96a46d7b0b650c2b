"""Derivatives with respect to q of the self pairs (link a, link b) of a proximity snapshot.

A self pair's quantities are relative: its witness x_a - x_b, its clearance d = n . (x_b - x_a)
and n the unit normal from a to b; both witness points slide on their links as q changes. Per
pair this gives d(x_a - x_b)/dq, dd/dq, d(-n)/dq and d(J_a(x_a) - J_b(x_b))/dq_i, the last
with the slide of each point (``point_jacobian_derivatives`` once for a and once for b).

Capsule and sphere links (every shipped arm: panda_collision, the Kinova, the planar arm) take
a closed form, exact and vectorised over the pairs: the closest points c_a = a0 + s u and
c_b = b0 + t v of the two segments (Ericson's clamped solution, a sphere being a segment of
length 0), differentiated through the stationarity conditions u.(c_a - c_b) = 0 and
v.(c_a - c_b) = 0 of the parameters strictly inside their segment (the clamped ones stay at
their end); then x_a = c_a + r_a n, x_b = c_b - r_b n with n = (c_b - c_a)/|c_b - c_a|. Other
shapes (convex hulls, boxes) have no such form: their slides and normals come from central
differences of the coal query with both geometries moved rigidly by exp(+-h S_i) where column
i moves them. Parallel segments have no unique closest points; there the derivatives are those
of the clamped branch chosen.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from ..compat import distance_checked

__all__ = ["self_pair_derivatives"]


def self_pair_derivatives(proximity, snapshot, kin, S, dS, rows, shapes, placements, *, step: float):
    """(d witness (R, 3, nv), d clearance (R, nv), d away (R, 3, nv), d jacobian (R, nv, 3, nv))
    for the self pairs ``rows`` of ``snapshot``; ``shapes(gid)`` gives (half length or None,
    radius, geometry) of a geometry, ``placements`` its world placement by id."""
    n = S.shape[1]
    rows = np.asarray(rows)
    ga, gb = snapshot.geometry[rows], snapshot.other_geometry[rows]
    shape_a = [shapes(int(g)) for g in ga]
    shape_b = [shapes(int(g)) for g in gb]
    masks_a, masks_b = kin.supports(snapshot.joint[rows]), kin.supports(snapshot.other_joint[rows])
    R = len(rows)
    dpa, dpb = np.empty((R, 3, n)), np.empty((R, 3, n))
    dd, dn = np.empty((R, n)), np.empty((R, 3, n))
    closed = np.array([sa[0] is not None and sb[0] is not None for sa, sb in zip(shape_a, shape_b)], dtype=bool)
    if closed.any():
        k = np.flatnonzero(closed)
        ids = np.stack([ga[k], gb[k]], axis=1)  # (G, 2) geometry ids, each placement read once
        unique, where = np.unique(ids, return_inverse=True)
        frames = np.array([placements[int(g)].homogeneous for g in unique])[where.reshape(ids.shape)]
        half = np.array([[shape_a[i][0], shape_b[i][0]] for i in k])
        radius = np.array([[shape_a[i][1], shape_b[i][1]] for i in k])
        dpa[k], dpb[k], dd[k], dn[k] = _capsule_capsule(kin, S, frames, half, radius, masks_a[k], masks_b[k])
    for i in np.flatnonzero(~closed):
        dpa[i], dpb[i], dd[i], dn[i] = _by_rigid_motion(
            S,
            placements[int(ga[i])],
            placements[int(gb[i])],
            shape_a[i][2],
            shape_b[i][2],
            masks_a[i],
            masks_b[i],
            step,
            proximity.request,
        )
    d_jac = kin.point_jacobian_derivatives(
        S, dS, masks_a, snapshot.witness[rows], dpa
    ) - kin.point_jacobian_derivatives(S, dS, masks_b, snapshot.obstacle_witness[rows], dpb)
    return dpa - dpb, dd, -dn, d_jac


def _closest_parameters(gram, segment_a, segment_b):
    """(s, t) of the closest points a0 + s u, b0 + t v of two segments, clamped into [0, 1]
    (Ericson, Real-Time Collision Detection 5.1.9), from the Gram matrices of (u, v, a0 - b0);
    a segment of length 0 keeps 0."""
    uu, vv, uv, c, f = gram[:, 0, 0], gram[:, 1, 1], gram[:, 0, 1], gram[:, 0, 2], gram[:, 1, 2]
    uu_, vv_ = np.where(segment_a, uu, 1.0), np.where(segment_b, vv, 1.0)
    denom = uu * vv - uv * uv
    general = denom > 1e-12 * uu_ * vv_  # not parallel
    s = np.where(general, np.clip((uv * f - c * vv) / np.where(general, denom, 1.0), 0.0, 1.0), 0.0)
    t = (uv * s + f) / vv_
    s = np.where(t < 0.0, np.clip(-c / uu_, 0.0, 1.0), np.where(t > 1.0, np.clip((uv - c) / uu_, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    # a sphere on either side: the point-segment solution
    s = np.where(segment_a & ~segment_b, np.clip(-c / uu_, 0.0, 1.0), s)
    t = np.where(segment_b & ~segment_a, np.clip(f / vv_, 0.0, 1.0), t)
    return np.where(segment_a, s, 0.0), np.where(segment_b, t, 0.0)


def _capsule_capsule(kin, S, frames, half, radius, masks_a, masks_b):
    """(dx_a, dx_b, dd, dn) per pair, (G, 3, nv) and (G, nv): see the module docstring.
    ``frames`` (G, 2, 4, 4) the world placements of geometries a and b, ``half`` and
    ``radius`` (G, 2) their half lengths (0 for a sphere) and radii."""
    G = len(frames)
    axis = frames[:, :, :3, 2] * half[:, :, None]  # (G, side, 3)
    start = frames[:, :, :3, 3] - axis  # a0, b0
    ends = np.concatenate([start, start + 2.0 * axis], axis=1).reshape(4 * G, 3)  # a0, b0, a1, b1
    masks = np.concatenate([masks_a, masks_b, masks_a, masks_b], axis=1).reshape(4 * G, -1)
    J = kin.point_jacobians(S, masks, ends).reshape(G, 2, 2, 3, -1)  # (G, end, side, 3, nv)
    Ja0, Jb0 = J[:, 0, 0], J[:, 0, 1]
    du, dv = J[:, 1, 0] - Ja0, J[:, 1, 1] - Jb0
    u, v = 2.0 * axis[:, 0], 2.0 * axis[:, 1]
    X = np.stack([u, v, start[:, 0] - start[:, 1]], axis=1)  # rows u, v, w = a0 - b0
    gram = X @ X.transpose(0, 2, 1)
    segment_a, segment_b = half[:, 0] > 0.0, half[:, 1] > 0.0
    s, t = _closest_parameters(gram, segment_a, segment_b)
    e = X[:, 2] + s[:, None] * u - t[:, None] * v  # c_a - c_b
    g = Ja0 - Jb0 + s[:, None, None] * du - t[:, None, None] * dv  # d(c_a - c_b) at fixed s, t
    ed = e[:, None, :] @ np.concatenate([du, dv], axis=2)  # (e.du, e.dv)
    uvg = X[:, :2] @ g  # (u.g, v.g)
    n = S.shape[1]
    rs, rt = -(ed[:, 0, :n] + uvg[:, 0]), -(ed[:, 0, n:] + uvg[:, 1])
    ds, dt = _parameter_rates(gram, s, t, segment_a, segment_b, rs, rt)
    dca = Ja0 + s[:, None, None] * du + u[:, :, None] * ds[:, None, :]
    dcb = Jb0 + t[:, None, None] * dv + v[:, :, None] * dt[:, None, :]
    rho = np.sqrt((e * e).sum(axis=1))
    normal = -e / rho[:, None]  # (c_b - c_a) / |c_b - c_a|
    d_delta = dcb - dca
    along = (normal[:, None, :] @ d_delta)[:, 0]
    dn = (d_delta - normal[:, :, None] * along[:, None, :]) / rho[:, None, None]
    return dca + radius[:, 0, None, None] * dn, dcb - radius[:, 1, None, None] * dn, along, dn


def _parameter_rates(gram, s, t, segment_a, segment_b, rs, rt):
    """(ds, dt) per column from  uu ds - uv dt = rs,  uv ds - vv dt = rt  on the free
    parameters (strictly inside their segment); a clamped parameter has rate 0."""
    uu, vv, uv = gram[:, 0, 0, None], gram[:, 1, 1, None], gram[:, 0, 1, None]
    free_s = (segment_a & (s > 0.0) & (s < 1.0))[:, None]
    free_t = (segment_b & (t > 0.0) & (t < 1.0))[:, None]
    both = free_s & free_t
    det = np.where(both, uv * uv - uu * vv, 1.0)
    ds = np.where(both, (uv * rt - vv * rs) / det, rs / np.where(free_s, uu, 1.0)) * free_s
    dt = np.where(both, (uu * rt - uv * rs) / det, -rt / np.where(free_t, vv, 1.0)) * free_t
    return ds, dt


def _by_rigid_motion(S, oMa, oMb, geom_a, geom_b, mask_a, mask_b, h, request):
    """(dx_a, dx_b, dd, dn) of one pair by central differences of the coal query (``request``:
    its tolerances), each geometry moved by exp(+-h S_i) when column i moves its link."""
    n = S.shape[1]
    columns = np.flatnonzero((mask_a > 0) | (mask_b > 0))
    values = np.empty((2, len(columns), 10))  # p_a, p_b, d, normal per side and column
    for c, i in enumerate(columns):
        for side, sign in enumerate((1.0, -1.0)):
            E = pin.exp6(pin.Motion(sign * h * S[:, i]))
            Ma = E * oMa if mask_a[i] else oMa
            Mb = E * oMb if mask_b[i] else oMb
            result = coal.DistanceResult()
            pa, pb = coal.Transform3s(Ma.rotation, Ma.translation), coal.Transform3s(Mb.rotation, Mb.translation)
            distance = coal.distance(geom_a, pa, geom_b, pb, request, result)
            if distance < 0.0:  # coal's EPA may have failed (redundancy.compat)
                distance_checked(geom_a, pa, geom_b, pb, request, result, distance=distance)
            values[side, c] = np.concatenate(
                [result.getNearestPoint1(), result.getNearestPoint2(), [result.min_distance], result.normal]
            )
    rate = np.zeros((10, n))
    rate[:, columns] = ((values[0] - values[1]) / (2 * h)).T
    return rate[0:3], rate[3:6], rate[6], rate[7:10]
