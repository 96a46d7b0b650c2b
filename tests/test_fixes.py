"""The correctness findings of the architecture review (issue 11, point 9), one test each; every
one failed on the code before its fix."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import redundancy
from redundancy.cli import main
from redundancy.errors import ExitCode, SolveError
from redundancy.kinematics import derivatives
from redundancy.kinematics.derivatives import KinematicDerivatives, pair_derivatives
from redundancy.model.obstacles import box
from redundancy.model.proximity import Proximity
from redundancy.model.urdf import load_robot
from redundancy.solver.limits import JointLimitGuard
from redundancy.tolerances import TOLERANCES

from helpers import planar_config, state_of


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning", "ignore:invalid value:RuntimeWarning")
def test_a_first_rollout_that_goes_non_finite_exits_5_with_its_reason(scene_file, capsys):
    """Before: _continuation_entry read the clearance of the missing trajectory (AttributeError,
    exit 1 with a traceback). Now: exit 5, one line saying the rollout went non-finite."""
    data = planar_config(scheme={"clearance_target": 0.1, "shooting": {"method": "newton", "lambda0": [1e308, -1e308]}})
    code = main(["run", str(scene_file(data)), "--out", str(scene_file(data).parent / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == ExitCode.PATH_NOT_FOLLOWED, err
    assert len(err.strip().splitlines()) == 1 and "no finite rollout" in err
    assert "non-finite on the way to path point 1" in err  # the rollout's own reason, kept
    assert "Traceback" not in err


def test_a_solve_error_other_than_non_finite_is_not_turned_into_an_infinite_residual(monkeypatch):
    """Before: every SolveError inside a shooting rollout became an infinite residual (and the
    line search backed off with its message lost). Now only a non-finite rollout does."""
    problem = redundancy.load("thesis_vertical")
    from redundancy.schemes.costate import scheme

    def failing(*args, **kwargs):
        raise SolveError("path point 3 not reached", exit_code=ExitCode.PATH_NOT_FOLLOWED)

    monkeypatch.setattr(scheme, "rollout", failing)
    with pytest.raises(SolveError, match="path point 3 not reached") as info:
        redundancy.solve(problem)
    assert info.value.exit_code == ExitCode.PATH_NOT_FOLLOWED


class _RecordingCoal:
    """coal, with the tolerances of every distance request seen."""

    def __init__(self, real):
        self._real, self.tolerances = real, []

    def __getattr__(self, name):
        return getattr(self._real, name)

    def distance(self, g1, T1, g2, T2, request, result):
        self.tolerances.append((request.gjk_tolerance, request.epa_tolerance))
        return self._real.distance(g1, T1, g2, T2, request, result)


def test_rigid_motion_derivatives_use_the_proximity_distance_tolerance_and_match_on_a_box(monkeypatch):
    """Before: the rigid-motion finite differences asked coal at its default 1e-6 (Proximity
    asks 1e-9), and no derivative test had a box obstacle. Panda capsules against a turned box:
    the derivatives match central differences of the whole query, and every query of the
    derivatives runs at TOLERANCES.distance."""
    robot = load_robot(
        example_robot_data="panda_collision",
        end_effector="panda_hand",
        task=["x", "y", "z"],
        locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
    )
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    obstacle = box("shelf", [0.45, 0.25, 0.45], [0.1, 0.12, 0.08], rotation=pin.rpy.rpyToMatrix(0.3, 0.2, 0.1))
    prox = Proximity(robot, [obstacle], links=["panda_link5", "panda_link6", "panda_link7"], self_pairs=())
    kin, state = KinematicDerivatives(robot.model), state_of(robot)
    recording = _RecordingCoal(derivatives.coal)
    monkeypatch.setattr(derivatives, "coal", recording)

    def snap(x):
        return prox.compute(state.update(x), 0.0)

    s = snap(q)
    S = state.data.J.copy()
    der = pair_derivatives(prox, s, kin, S, kin.twist_derivatives(S), 0.0)
    assert recording.tolerances and set(recording.tolerances) == {(TOLERANCES.distance, TOLERANCES.distance)}
    h = 1e-6
    for name, fd_of in (("clearance", lambda x: snap(x).clearance), ("witness", lambda x: snap(x).witness)):
        fd = np.stack([(fd_of(q + h * e) - fd_of(q - h * e)) / (2 * h) for e in np.eye(len(q))], axis=-1)
        np.testing.assert_allclose(getattr(der, name), fd, atol=1e-7, err_msg=name)


def test_the_joint_limit_correction_rechecks_the_joints_it_moves():
    """Before: one pass, so the correction of joint 0 pushed joint 1 out of its band. The null
    space (normal n = (1, -1, 1)/sqrt 3) couples them: bringing joint 0 down by 0.2 moves joint
    1 down by 0.1, past its lower limit; a second pass holds both at their bounds."""
    n = np.array([1.0, -1.0, 1.0]) / np.sqrt(3.0)
    N = np.eye(3) - np.outer(n, n)
    guard = JointLimitGuard(lower=np.array([-1.0, -1.0, -1.0]), upper=np.array([1.0, 1.0, 1.0]), margin=0.0)
    q = np.array([0.9, -0.95, 0.0])
    dq = np.array([0.3, 0.0, 0.0])  # joint 0 to 1.2 (above); joint 1 stays at -0.95 (inside)
    one_pass = dq - N[:, [0]] @ (np.linalg.pinv(N[[0]][:, [0]]) @ [0.2])
    assert (q + one_pass)[1] < -1.0  # what the one-pass correction did
    corrected = guard.correct(q, dq, N, 0.01)  # no speed bound: h does not matter
    after = q + corrected
    assert np.all(after <= guard.upper + 1e-12) and np.all(after >= guard.lower - 1e-12), after
    np.testing.assert_allclose(after[:2], [1.0, -1.0], atol=1e-12)
    # only null-space motion was added
    np.testing.assert_allclose(corrected - dq, N @ (corrected - dq), atol=1e-12)


PRISMATIC_URDF = """<robot name="slider">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <link name="l3"><collision><geometry><cylinder radius="0" length="1"/></geometry>
    <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/></collision></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="1 0 0"/></joint>
</robot>"""


def test_reach_counts_prismatic_travel(tmp_path, scene_file):
    """Before: the reach was the chain's length at the neutral pose (2.5 here, the slider at 0),
    and a path the slider makes reachable was rejected. Now it adds each prismatic joint's
    travel (4.0), computed once at load; the path runs and is followed exactly."""
    urdf = tmp_path / "slider.urdf"
    urdf.write_text(PRISMATIC_URDF)
    robot = load_robot(urdf=urdf, end_effector="tip", task=["x", "y"])
    assert robot.reach == pytest.approx(4.0)
    data = {
        "robot": {"urdf": str(urdf), "end_effector": "tip", "task": ["x", "y"], "q0": [0.3, 0.2, 0.4]},
        "path": {"type": "line", "end": [3.3, 0.6, 0.0], "segments": 20, "dt": 0.05},
        "scheme": {"name": "least-norm"},
    }
    problem = redundancy.load(scene_file(data))
    assert np.linalg.norm(problem.path.targets[-1]) > 3.0  # beyond the neutral chain length
    result = redundancy.solve(problem)
    assert result.status().ok and result.max_tracking_error < 1e-9
    data["path"]["end"] = [4.2, 0.0, 0.0]  # beyond any extension: still an error, naming the path
    with pytest.raises(redundancy.ConfigError, match="beyond the arm's reach"):
        redundancy.load(scene_file(data))
