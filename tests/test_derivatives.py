"""Every derivative behind the exact sensitivities, against central finite differences:
world twists, point Jacobians, J_e, J_e+, N, collidable points (sliding included), costate
rates, one step of the scheme, and whole rollouts (d lambda(t1) / d lambda0)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import redundancy
from redundancy.kinematics.derivatives import KinematicDerivatives, pair_derivatives, pseudo_inverse_derivatives
from redundancy.kinematics.linalg import pseudo_inverse
from redundancy.model.obstacles import sphere
from redundancy.model.proximity import Proximity
from redundancy.model.urdf import load_robot
from redundancy.schemes import GlobalCostate, make_scheme
from redundancy.solver.costs import BoundedCost, QuadraticCost
from redundancy.solver.evaluate import Evaluator
from redundancy.solver.limits import SPEED_MARGIN
from redundancy.solver.rollout import rollout

from helpers import planar_problem, state_of

H = 1e-6


def central(f, q, h=H):
    """Columns d f / d q_i by central differences (f returns an array)."""
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(len(q))], axis=-1)


@pytest.fixture(scope="module")
def panda():
    robot = load_robot(example_robot_data="panda", end_effector="panda_hand", task=["x", "y", "z"])
    q = pin.neutral(robot.model)
    q[[1, 3, 5]] = [0.3, -1.8, 1.6]
    return robot, q


@pytest.fixture(scope="module")
def planar():
    robot = load_robot(
        urdf=redundancy.io.build._builtin_root() / "urdf" / "planar_3r.urdf", end_effector="tip", task=["x", "y"]
    )
    return robot, np.radians([35.0, 325.0, 68.0])


@pytest.mark.parametrize("which", ["planar", "panda"])
def test_twist_and_point_jacobian_derivatives(which, request):
    robot, q = request.getfixturevalue(which)
    kin = KinematicDerivatives(robot.model)
    joint = robot.model.njoints - 1
    local = np.array([0.05, -0.02, 0.1])

    def twists(qq):
        pin.computeJointJacobians(robot.model, state_of(robot).data, qq)
        return state_of(robot).data.J.copy()

    def point_jacobian(qq):
        S = twists(qq)
        return kin.point_jacobian(S, joint, state_of(robot).data.oMi[joint].act(local))

    S = twists(q)
    dS = kin.twist_derivatives(S)
    np.testing.assert_allclose(dS.transpose(1, 2, 0), central(twists, q), atol=1e-6)
    p = state_of(robot).data.oMi[joint].act(local)
    Jp = kin.point_jacobian(S, joint, p)
    dJp = kin.point_jacobian_derivative(S, dS, joint, p, Jp)
    np.testing.assert_allclose(dJp.transpose(1, 2, 0), central(point_jacobian, q), atol=1e-6)


@pytest.mark.parametrize("which", ["planar", "panda"])
def test_task_jacobian_pseudo_inverse_and_null_projector_derivatives(which, request):
    robot, q = request.getfixturevalue(which)
    problem = type("P", (), {"robot": robot, "proximity": None, "singular_threshold": 1e-9, "max_damping": 1e-9})()
    evaluator = Evaluator(problem, derivatives=True)

    def parts(qq):
        J = evaluator.state.update(qq).task_jacobian()
        inv = pseudo_inverse(J, singular_threshold=1e-9, max_damping=1e-9)
        return J, inv

    J, inv = parts(q)
    dJ = evaluator._task_jacobian_derivative()
    dpinv, dN = pseudo_inverse_derivatives(J, dJ, inv)
    np.testing.assert_allclose(dJ.transpose(1, 2, 0), central(lambda x: parts(x)[0], q), atol=1e-8)
    np.testing.assert_allclose(dpinv.transpose(1, 2, 0), central(lambda x: parts(x)[1].pinv, q), atol=1e-7)
    np.testing.assert_allclose(dN.transpose(1, 2, 0), central(lambda x: parts(x)[1].null_projector, q), atol=1e-7)


def pair_case(which, request):
    robot, q = request.getfixturevalue(which)
    if which == "planar":
        obstacles = [sphere("ball", np.array([6.0, 5.5, 0.3]), 1.5), sphere("far", np.array([-3.0, 4.0, 0.0]), 1.0)]
        links = None  # every link: radius-0 capsules, closed form
    else:
        obstacles = [sphere("ball", np.array([0.45, 0.25, 0.45]), 0.08)]
        links = ["panda_link4", "panda_link5", "panda_link6"]  # meshes: rigid-motion differences
    return robot, q, Proximity(robot, obstacles, links=links, self_pairs=())


@pytest.mark.parametrize("which", ["planar", "panda"])
def test_collidable_point_derivatives_include_the_slide(which, request):
    robot, q, prox = pair_case(which, request)
    kin = KinematicDerivatives(robot.model)

    def snap(qq):
        state_of(robot).update(qq)
        return prox.compute(state_of(prox.robot), 0.0)

    s = snap(q)
    S = state_of(robot).data.J.copy()
    der = pair_derivatives(prox, s, kin, S, kin.twist_derivatives(S), 0.0)
    np.testing.assert_allclose(der.witness, central(lambda x: snap(x).witness, q), atol=1e-7)
    np.testing.assert_allclose(der.clearance, central(lambda x: snap(x).clearance, q), atol=1e-7)
    np.testing.assert_allclose(der.away, central(lambda x: -snap(x).normal, q), atol=1e-7)
    np.testing.assert_allclose(der.jacobian.transpose(0, 2, 3, 1), central(lambda x: snap(x).jacobian, q), atol=1e-7)
    # the slide is real: x_k moves differently from the body-fixed point
    assert np.abs(der.witness - s.jacobian).max() > 1e-3


@pytest.mark.parametrize("cost", [QuadraticCost(), BoundedCost(influence_distance=2.0)], ids=["thesis", "bounded"])
def test_costate_rate_derivatives(cost, planar, request):
    robot, q, prox = pair_case("planar", request)
    kin = KinematicDerivatives(robot.model)
    rows, Q = robot.point_rows, np.array([650.0, 400.0])

    def rate(qq):
        state_of(robot).update(qq)
        return cost.rate(prox.compute(state_of(prox.robot), 0.0), rows, Q)

    state_of(robot).update(q)
    s = prox.compute(state_of(prox.robot), 0.0)
    S = state_of(robot).data.J.copy()
    der = pair_derivatives(prox, s, kin, S, kin.twist_derivatives(S), 0.0)
    analytic = cost.rate_derivative(s, der, rows, Q)
    np.testing.assert_allclose(analytic, central(rate, q), atol=1e-5 * np.abs(analytic).max())
    if isinstance(cost, BoundedCost):  # pairs beyond the influence distance do not push
        far = s.clearance >= cost.influence_distance
        assert far.any() and np.all(cost.rate(s, rows, Q)[far] == 0.0)


def step_map(problem, scheme, state_at):
    """q, lambda -> (q + dq, lambda') of one scheme step at path segment 0."""

    def f(vec):
        n = problem.robot.nv
        q, lam = vec[:n], vec[n:]
        dq, nxt = scheme.step(state_at(q), lam)
        return np.concatenate([q + dq, nxt])

    return f


@pytest.mark.parametrize("limits", ["free", "limit-active", "speed-active", "brake-active"])
def test_one_step_jacobian(limits):
    """d(q+, lambda+)/d(q, lambda) of one step against central differences: free, with a
    position limit held, with a speed bound held (the saturation's bound moves with q), and
    with the braking bound near a limit held (its bound moves with q by 1 - a h / v)."""
    robot_extra = {"limits": {"joint3": [0.5, 1.3]}} if limits == "limit-active" else {}
    motion = {"margin": 0.01, "speed": False, "max_joint_step_deg": False} if limits == "limit-active" else False
    lam = np.array([12.0, -30.0])
    if limits == "brake-active":  # the joint freest in the null space braking at half its free step
        free = planar_problem()
        state = Evaluator(free, derivatives=False)(0, 0.0, free.path.dt, free.q0, free.path.targets[1])
        raw, _ = make_scheme(free).dynamics(free).step(state, lam)
        top = int(np.argmax(np.abs(np.diag(state.inverse.null_projector))))
        a, h = (1.0 - SPEED_MARGIN) * 5000.0, free.path.dt
        brake = 0.5 * abs(raw[top])
        distance = brake**2 / (2 * a * h * h)  # sqrt(2 a d) h = brake, and d > brake: braking binds
        bound = free.q0[top] + np.sign(raw[top]) * distance
        lower, upper = (free.q0[top] - 1.0, bound) if raw[top] > 0 else (bound, free.q0[top] + 1.0)
        robot_extra = {"limits": {f"joint{top + 1}": [float(lower), float(upper)]}}
        motion = {"margin": 0.0, "speed": False, "max_joint_step_deg": False, "acceleration": [5000.0] * 3}
    if limits == "speed-active":  # the fastest joint bounded at 0.9 x its free step
        free = planar_problem()
        evaluate = Evaluator(free, derivatives=False)
        dq, _ = (
            make_scheme(free).dynamics(free).step(evaluate(0, 0.0, free.path.dt, free.q0, free.path.targets[1]), lam)
        )
        bound, top = 0.9 * np.abs(dq).max(), int(np.argmax(np.abs(dq)))
        velocity = np.full(3, np.inf)
        velocity[top] = bound / (free.path.dt * (1.0 - SPEED_MARGIN))
        motion = {"max_joint_step_deg": False, "margin": 0.0}
    problem = planar_problem(motion_limits=motion, **robot_extra)
    if limits == "speed-active":
        problem = dataclasses.replace(problem, limits=dataclasses.replace(problem.limits, velocity=velocity))
    scheme = make_scheme(problem).dynamics(problem)
    evaluate = Evaluator(problem, derivatives=True)
    target = problem.path.targets[1]
    q0 = problem.q0 + np.array([0.0, 0.0, 0.0])

    def state_at(q):
        return evaluate(0, 0.0, problem.path.dt, q, target)

    f = step_map(problem, scheme, state_at)
    x0 = np.concatenate([q0, lam])
    dq, _ = scheme.step(state_at(q0), lam)
    if limits == "limit-active":
        assert (q0 + dq)[2] == pytest.approx(1.3 - 0.01)  # the correction is active here
    if limits == "brake-active":  # held at the braking speed sqrt(2 a d), short of the limit
        assert abs(dq[top]) == pytest.approx(brake, rel=1e-6) and brake < distance
    if limits == "speed-active":
        assert abs(dq[top]) == pytest.approx(bound, rel=1e-9)  # held at its speed bound
    Fqq, Fql, Flq, Fqp = scheme.step_jacobian(state_at(q0), lam)
    assert Fqp is None  # no step before this one: no bound from it
    analytic = np.block([[Fqq, Fql], [Flq, np.eye(2)]])
    np.testing.assert_allclose(analytic, central(f, x0), atol=1e-6 * max(1.0, np.abs(analytic).max()))


def test_one_step_jacobian_with_the_acceleration_bound_from_the_previous_step():
    """With an acceleration limit a step stays within q + dq- +- a h^2 of the previous step
    dq-: held there, d(q+, lambda+)/d(q, lambda) and d q+ / d dq- against central differences
    (the bound moves with q and with dq- by 1)."""
    free = planar_problem()
    lam, h = np.array([12.0, -30.0]), free.path.dt
    state = Evaluator(free, derivatives=False)(0, 0.0, h, free.q0, free.path.targets[1])
    raw, _ = make_scheme(free).dynamics(free).step(state, lam)
    top = int(np.argmax(np.abs(np.diag(state.inverse.null_projector))))
    previous = 0.3 * raw
    change = 0.2 * abs(raw[top])  # the step may differ from the previous by this: 0.5 raw, not raw
    acceleration = [1e9] * 3
    acceleration[top] = change / ((1.0 - SPEED_MARGIN) * h * h)
    problem = planar_problem(
        motion_limits={"margin": 0.0, "speed": False, "max_joint_step_deg": False, "acceleration": acceleration}
    )
    scheme = make_scheme(problem).dynamics(problem)
    evaluate = Evaluator(problem, derivatives=True)

    def state_at(q, before=previous):
        return evaluate(0, 0.0, h, q, problem.path.targets[1], previous=before)

    dq, _ = scheme.step(state_at(problem.q0), lam)
    assert dq[top] == pytest.approx(previous[top] + np.sign(raw[top]) * change, rel=1e-9)
    Fqq, Fql, Flq, Fqp = scheme.step_jacobian(state_at(problem.q0), lam)
    f = step_map(problem, scheme, state_at)
    analytic = np.block([[Fqq, Fql], [Flq, np.eye(2)]])
    scale = max(1.0, np.abs(analytic).max())
    np.testing.assert_allclose(analytic, central(f, np.concatenate([problem.q0, lam])), atol=1e-6 * scale)
    to_previous = central(lambda before: problem.q0 + scheme.step(state_at(problem.q0, before), lam)[0], previous)
    assert np.abs(to_previous).max() > 0.1  # the step moves with the previous one
    np.testing.assert_allclose(Fqp, to_previous, atol=1e-6)


ROLLOUT_CASES = {
    "one-step integrator": dict(scheme={"integrator": "one-step"}),
    "exact integrator": dict(scheme={"integrator": "exact", "substeps": 3}),
    "bounded cost": dict(scheme={"cost": "bounded", "influence_distance": 1.0, "Q": [20000, 20000]}),
    "terminal weight": dict(
        center=(5.0, 5.8, 0.0),
        scheme={"cost": "bounded", "influence_distance": 0.5, "Q": [20000, 20000], "terminal_weight": 0.002},
    ),
    "two pairs": dict(links=("link2", "link3"), scheme={"Q": [300, 300]}),
    # the second joint (the freest in the null space) held at its acceleration bound on the
    # first steps: each step depends on the one before
    "acceleration bound": dict(
        motion_limits={"margin": 0.0, "speed": False, "max_joint_step_deg": False, "acceleration": [1e9, 6000.0, 1e9]},
        scheme={"substeps": 3},
    ),
}


@pytest.mark.parametrize("case", list(ROLLOUT_CASES))
def test_rollout_sensitivities_match_finite_differences_of_whole_rollouts(case):
    """d residual / d lambda0 from the variational equations vs finite differences, to 1e-6."""
    problem = planar_problem(**ROLLOUT_CASES[case])
    settings = problem.settings
    dynamics = make_scheme(problem).dynamics(problem)
    lam0 = np.tile([12.0, -30.0], problem.proximity.size) / problem.proximity.size

    def residual(lam, jacobian=False):
        out = rollout(
            problem,
            dynamics,
            integrator=settings.integrator,
            substeps=settings.steps_per_segment,
            costate0=lam,
            sensitivities=jacobian,
        )
        lam_f, d_lam_f = dynamics.terminal(out.final_state, settings.terminal_weight, lam.size)
        r = out.trajectory.costate[-1] - lam_f
        if not jacobian:
            return r
        J = out.sensitivity.costate - (d_lam_f @ out.sensitivity.q if d_lam_f is not None else 0.0)
        return r, J

    _, exact = residual(lam0, True)
    fd = central(residual, lam0, h=1e-5)
    assert np.abs(exact - fd).max() <= 1e-8 * np.abs(fd).max(), np.abs(exact - fd).max() / np.abs(fd).max()


@pytest.mark.parametrize("config", ["thesis_horizontal", "thesis_vertical", "thesis_diagonal"])
def test_exact_newton_converges_in_at_most_5_iterations(config):
    problem = redundancy.load(config)
    base = make_scheme(problem).settings
    settings = dataclasses.replace(
        base, shooting=dataclasses.replace(base.shooting, method="newton", sensitivities="exact")
    )
    report = GlobalCostate(settings).solve(problem).shooting
    thesis = make_scheme(problem).solve(problem).shooting  # the config's method: influence
    print(
        f"{config}: exact newton {report.iterations} iterations, {report.rollouts} rollouts; "
        f"thesis {thesis.iterations} iterations"
    )
    assert report.converged and report.terminal_costate_norm < 1e-10
    assert report.iterations <= 5
    np.testing.assert_allclose(report.lambda0, thesis.lambda0, rtol=1e-8)


def test_rollout_sensitivities_of_a_pose_task_on_the_panda():
    """Pose task (x, y, z, rx, ry, rz) turning the hand by 60 degrees in 10 steps (thesis
    integrator: the per-step orientation error stays large): the orientation rows of the task
    error move with -Jlog3(R_err) J_rot; with that the exact d lambda(t1) / d lambda0 matches
    finite differences of whole rollouts to 1e-8 (with -J_rot alone it is off by 1e-5)."""
    scene, path = redundancy.io.build.load_config("panda_line_sphere")
    data = scene.model_dump(exclude_none=True)
    data["robot"]["task"] = ["x", "y", "z", "rx", "ry", "rz"]
    data["robot"]["collidable_links"] = ["panda_link6"]
    data["path"].update(segments=10, rotation_deg=[0.0, 0.0, 60.0])
    data["scheme"]["integrator"] = "one-step"
    problem = redundancy.io.build.build_problem(
        redundancy.io.schema.SceneConfig.model_validate(data), base_dir=path.parent
    )
    dynamics = make_scheme(problem).dynamics(problem)
    lam0 = np.array([0.3, -0.2, 0.1])

    def residual(lam, jacobian=False):
        out = rollout(problem, dynamics, integrator="one-step", costate0=lam, sensitivities=jacobian)
        return (out.trajectory.costate[-1], out.sensitivity.costate) if jacobian else out.trajectory.costate[-1]

    _, exact = residual(lam0, True)
    fd = central(residual, lam0, h=1e-5)
    assert np.abs(exact - fd).max() <= 1e-8 * np.abs(fd).max(), np.abs(exact - fd).max() / np.abs(fd).max()


@pytest.mark.parametrize("case", ["bounded cost", "terminal weight", "two pairs"])
def test_the_continuation_tangent_data_match_finite_differences(case):
    """What the tangent continuation steps with, from one rollout with sensitivities at the
    weights s Q: d residual / d log s (lambda_f moving with the weights included) and
    d min clearance / d (lambda0, log s), against finite differences of whole rollouts."""
    kwargs = {**ROLLOUT_CASES[case]}
    kwargs["scheme"] = {**kwargs["scheme"], "clearance_target": 0.1}
    problem = planar_problem(**kwargs)
    scheme = make_scheme(problem)
    lam0 = np.tile([12.0, -30.0], problem.proximity.size) / problem.proximity.size
    log_scale = 0.3
    extra = scheme.residual_map(problem, scale=np.exp(log_scale))(lam0, True).jacobian_extra

    def residual_and_clearance(x):
        outcome = scheme.residual_map(problem, scale=np.exp(x[-1]))(x[:-1], False)
        return np.append(outcome.residual, outcome.payload.clearance.min())

    fd = central(residual_and_clearance, np.append(lam0, log_scale), h=1e-6)
    d_residual, d_clearance = fd[:-1, -1], fd[-1]
    assert np.abs(extra["d_residual"] - d_residual).max() <= 1e-6 * np.abs(d_residual).max()
    assert np.abs(extra["d_clearance"] - d_clearance).max() <= 1e-6 * np.abs(d_clearance).max()
