"""J_e and J_k against finite differences; the collidable point against the thesis' closed form
(the foot of the perpendicular, eqs. 64-65); the clearance gradient against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import redundancy

from helpers import forward, state_of

L1 = 6.0
CENTER = np.array([6.0, 5.5])
RADIUS = 1.5


@pytest.fixture(scope="module")
def problem():
    return redundancy.load("thesis_horizontal")


def configurations(n=12, seed=0):
    rng = np.random.default_rng(seed)
    return [np.radians([35, 325, 68]), *rng.uniform(-np.pi, np.pi, size=(n, 3))]


@pytest.mark.parametrize("q", configurations(), ids=lambda q: np.array2string(q, precision=2))
def test_task_jacobian_matches_finite_differences(problem, q):
    robot = problem.robot
    state_of(robot).update(q)
    J = state_of(robot).task_jacobian().copy()
    h = 1e-6
    fd = np.column_stack([(forward(robot, q + h * e) - forward(robot, q - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(J, fd, atol=1e-7)


def test_task_jacobian_matches_thesis_eq_52(problem):
    q = np.radians([35, 325, 68])
    state_of(problem.robot).update(q)
    s1, s12, s123 = np.sin(q[0]), np.sin(q[0] + q[1]), np.sin(q.sum())
    c1, c12, c123 = np.cos(q[0]), np.cos(q[0] + q[1]), np.cos(q.sum())
    eq52 = 6.0 * np.array([[-s1 - s12 - s123, -s12 - s123, -s123], [c1 + c12 + c123, c12 + c123, c123]])
    np.testing.assert_allclose(state_of(problem.robot).task_jacobian(), eq52, atol=1e-12)


def body_point_position(robot, q, joint, local):
    state_of(robot).update(q)
    return state_of(robot).data.oMi[joint].act(local)


@pytest.mark.parametrize("q", configurations(), ids=lambda q: np.array2string(q, precision=2))
def test_collidable_point_jacobian_matches_finite_differences(problem, q):
    """J_k is the Jacobian of the body-fixed point of link 2 at the witness point x_k."""
    robot, prox = problem.robot, problem.proximity
    state_of(robot).update(q)
    snap = prox.compute(state_of(prox.robot), 0.0)
    joint = int(snap.joint[0])
    local = state_of(robot).data.oMi[joint].actInv(snap.witness[0])
    h = 1e-6
    fd = np.column_stack(
        [
            (body_point_position(robot, q + h * e, joint, local) - body_point_position(robot, q - h * e, joint, local))
            / (2 * h)
            for e in np.eye(3)
        ]
    )
    np.testing.assert_allclose(snap.jacobian[0], fd, atol=1e-7)


def thesis_collidable_point(q):
    """Eqs. 64-65 as the thesis' program evaluates them (appendix C, lines 331-341)."""
    t1, t2 = q[0], q[1]
    S12, C12, S2 = np.sin(t1 + t2), np.cos(t1 + t2), np.sin(t2)
    A, B = CENTER
    xk = A * C12**2 + B * C12 * S12 + L1 * S2 * S12
    yk = A * C12 * S12 + B * S12**2 + (L1 * S2 * S12**2 - L1 * S2) / C12
    lk = np.hypot(L1 * np.cos(t1) - xk, L1 * np.sin(t1) - yk)
    return np.array([xk, yk]), lk


def feet_inside_link2(n=40, seed=1):
    """Configurations whose foot of the perpendicular falls inside link 2, away from its ends."""
    rng = np.random.default_rng(seed)
    out = [np.radians([35, 325, 68])]
    while len(out) < n:
        q = rng.uniform(-np.pi, np.pi, size=3)
        (xk, yk), lk = thesis_collidable_point(q)
        F = L1 * np.array([np.cos(q[0]), np.sin(q[0])])
        u = np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1])])
        along = (np.array([xk, yk]) - F) @ u
        dist = np.hypot(xk - CENTER[0], yk - CENTER[1])
        if 0.2 < along < 5.8 and dist > RADIUS + 0.05 and abs(np.cos(q[0] + q[1])) > 0.05:
            out.append(q)
    return out


@pytest.mark.parametrize("q", feet_inside_link2(), ids=lambda q: np.array2string(q, precision=2))
def test_collidable_point_is_the_foot_of_the_perpendicular(problem, q):
    state_of(problem.robot).update(q)
    snap = problem.proximity.compute(state_of(problem.proximity.robot), 0.0)
    foot, lk = thesis_collidable_point(q)
    np.testing.assert_allclose(snap.witness[0, :2], foot, atol=1e-9)
    assert abs(snap.witness[0, 2]) < 1e-12
    joint = int(snap.joint[0])
    joint_origin = state_of(problem.robot).data.oMi[joint].translation
    assert np.linalg.norm(snap.witness[0] - joint_origin) == pytest.approx(lk, abs=1e-9)
    # thesis eq. 49: J_k with l_k
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    eq49 = np.array([[-L1 * s1 - lk * s12, -lk * s12, 0.0], [L1 * c1 + lk * c12, lk * c12, 0.0]])
    np.testing.assert_allclose(snap.jacobian[0, :2], eq49, atol=1e-9)
    # G (eq. 16) and the clearance
    G = RADIUS**2 - np.sum((foot - CENTER) ** 2)
    assert G == pytest.approx(RADIUS**2 - (snap.clearance[0] + RADIUS) ** 2, abs=1e-9)
    assert (G < 0) == (snap.clearance[0] > 0)


@pytest.mark.parametrize("q", feet_inside_link2(12, seed=5), ids=lambda q: np.array2string(q, precision=2))
def test_clearance_gradient_matches_finite_differences(problem, q):
    """d clearance / dq = -normal^T J_k (normal from the robot to the obstacle)."""
    robot, prox = problem.robot, problem.proximity

    def clearance(qq):
        state_of(robot).update(qq)
        return prox.compute(state_of(prox.robot), 0.0).clearance[0]

    state_of(robot).update(q)
    snap = prox.compute(state_of(prox.robot), 0.0)
    gradient = -snap.normal[0] @ snap.jacobian[0]
    h = 1e-6
    fd = np.array([(clearance(q + h * e) - clearance(q - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(gradient, fd, atol=1e-6)


def test_point_jacobian_agrees_with_a_frame_placed_at_the_point(problem):
    """Our shift of the joint Jacobian equals Pinocchio's Jacobian of a frame added at the point."""
    robot = problem.robot
    q = np.radians([20, 300, 80])
    model = pin.Model(robot.model)
    joint = model.getJointId("joint2")
    local = pin.SE3(np.eye(3), np.array([2.3, 0.0, 0.0]))
    frame = model.addFrame(pin.Frame("probe", joint, model.getFrameId("link2"), local, pin.OP_FRAME))
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    expected = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
    state_of(robot).update(q)
    ours = state_of(robot).point_jacobian(joint, data.oMf[frame].translation)
    np.testing.assert_allclose(ours, expected, atol=1e-12)


def test_one_local_step_from_a_planner(problem):
    """redundancy.step_state + scheme.step: the least-norm displacement J_e+ (x_target - x_e(q))."""
    q = np.radians([35, 325, 68])
    target = forward(problem.robot, q) + np.array([-0.5, 0.0])
    dq, costate = redundancy.schemes.LeastNorm().step(redundancy.step_state(problem, q=q, target=target), None)
    state_of(problem.robot).update(q)
    J = state_of(problem.robot).task_jacobian()
    np.testing.assert_allclose(dq, np.linalg.pinv(J) @ np.array([-0.5, 0.0]), atol=1e-12)
    assert costate is None
    np.testing.assert_allclose(forward(problem.robot, q + dq), target, atol=0.05)  # first order
