"""The kinematic state: a configuration q with its own Pinocchio data, updated once.

In the spirit of pink's ``Configuration``: every consumer (the solver, the figures, the 3D view,
the benches, the checks at load) makes its own ``KinematicState`` and so its own ``pin.Data``;
nothing reads kinematics another consumer left behind. :meth:`update` runs forward kinematics,
the joint Jacobians and the frame placements in one pass, so everything read afterwards is at
``q``:

* ``x_e``  the task coordinates of the end-effector (thesis eq. 1): its position rows, then for a
  pose task the rotation vector ``log3(R)`` (rad);
* ``J_e``  their Jacobian (thesis eq. 2): rows of the LOCAL_WORLD_ALIGNED frame Jacobian, so the
  orientation error it closes is the world-frame ``log3(R_des R^T)``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["KinematicState"]


class KinematicState:
    """``q`` and its Pinocchio data for one robot (:class:`redundancy.model.robot.RobotModel`)."""

    def __init__(self, robot, q: np.ndarray | None = None) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.q: np.ndarray | None = None
        self._ee = self.data.oMf[robot.ee_frame_id]  # a view, updated in place with the data
        if q is not None:
            self.update(q)

    def update(self, q: np.ndarray) -> KinematicState:
        """Forward kinematics, joint Jacobians (``data.J``) and frame placements at q."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        self.q = q
        return self

    # --- the end-effector -----------------------------------------------------------------------
    @property
    def ee_placement(self) -> pin.SE3:
        """The end-effector's world placement (a view into the data)."""
        return self._ee

    def task_position(self) -> np.ndarray:
        """x_e, a new array: the position rows, then for a pose task log3(R) (rad)."""
        robot = self.robot
        if not robot.has_orientation:
            return self._ee.translation.take(robot.task_rows)
        return np.concatenate([self._ee.translation[robot.position_rows], pin.log3(self._ee.rotation)])

    def task_error(self, target: np.ndarray, target_rotation: np.ndarray | None = None) -> np.ndarray:
        """x_des - x_e on the position rows and, for a pose task, the world rotation vector
        log3(R_des R^T) (rad) to ``target_rotation``: what J_e maps joint displacements to."""
        robot, ee = self.robot, self._ee
        if not robot.has_orientation:
            return target - ee.translation.take(robot.task_rows)
        n = robot.position_columns.size
        error = np.empty(len(robot.task_rows))
        error[:n] = target[:n] - ee.translation[robot.position_rows]
        error[n:] = pin.log3(target_rotation @ ee.rotation.T)
        return error

    def task_jacobian(self) -> np.ndarray:
        """J_e = d x_e / d q, m x nv (thesis eq. 2)."""
        J = pin.getFrameJacobian(self.model, self.data, self.robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J.take(self.robot.task_rows, axis=0)

    def ee_position(self) -> np.ndarray:
        return self._ee.translation.copy()

    def ee_rotation(self) -> np.ndarray:
        return self._ee.rotation.copy()

    def placement(self, frame: str | None = None) -> pin.SE3:
        """World placement of ``frame`` (default: the end-effector), a copy."""
        frame_id = self.robot.ee_frame_id if frame is None else self.model.getFrameId(frame)
        return pin.SE3(self.data.oMf[frame_id])

    # --- points and the chain ---------------------------------------------------------------------
    def point_jacobian(self, joint: int, point: np.ndarray) -> np.ndarray:
        """3 x nv Jacobian of the point ``point`` (world) fixed on the body of ``joint``:
        ``J_lin + J_ang x (p - o_j)``, i.e. ``J_lin - skew(p - o_j) J_ang``."""
        J = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED)
        r = point - self.data.oMi[joint].translation
        w = J[3:]
        return J[:3] + np.array([w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0]])

    def joint_origins(self) -> np.ndarray:
        """World positions of the joint origins along the chain to the end-effector, then the
        end-effector itself; used to draw the arm."""
        chain = [self.data.oMi[j].translation.copy() for j in self.robot.chain]
        return np.array([*chain, self.ee_position()])


def task_error_jacobian(robot, error: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
    """d(task error)/dq at fixed targets: ``-J_e`` on the position rows; ``-Jlog3(R_err) J_rot``
    on the orientation rows, R_err = exp3(error_rot) = R_des R^T (the error's rotation moves by
    -J_rot dq, through the right Jacobian of log3)."""
    if not robot.has_orientation:
        return -jacobian
    n = robot.position_columns.size
    out = -jacobian
    out[n:] = -pin.Jlog3(pin.exp3(error[n:])) @ jacobian[n:]
    return out
