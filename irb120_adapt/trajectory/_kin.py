"""Pinocchio kinematics used along trajectories (private).

Forward kinematics, the tool0 Jacobian in LOCAL_WORLD_ALIGNED (``J qd =
[v; w]`` of the tool0 origin in base axes), the drift ``Jdot qd`` (the
classical acceleration at ``qdd = 0``), and Newton refinements that keep a
solution on the branch of its starting point. These are Pinocchio's own
algorithms; only the loops around them are here.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot import Robot

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def fk_matrix(robot: Robot, q: np.ndarray) -> np.ndarray:
    """``T_base_tool0`` (4, 4) at q."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    return pin.updateFramePlacement(model, data, robot.tool_frame_id).homogeneous


def jacobian(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Tool0 Jacobian (6, nv) in LOCAL_WORLD_ALIGNED; also updates the frame placement."""
    model, data = robot.model, robot.data
    J = pin.computeFrameJacobian(model, data, q, robot.tool_frame_id, LWA)
    return np.asarray(J)


def pose_and_jacobian(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(T_base_tool0 (4, 4), J (6, nv))`` at q."""
    J = jacobian(robot, q)  # computeFrameJacobian also runs the forward kinematics
    M = pin.updateFramePlacement(robot.model, robot.data, robot.tool_frame_id).homogeneous
    return M, J


def drift(robot: Robot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``Jdot qd`` (6,): classical linear and spatial angular acceleration of tool0 at qdd = 0."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
    return np.asarray(pin.getFrameClassicalAcceleration(model, data, robot.tool_frame_id, LWA).vector)


def pose_error(T_target: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Small-motion error ``[dp; dtheta]`` (6,) in base axes that takes T to T_target."""
    dp = T_target[:3, 3] - T[:3, 3]
    dR = pin.log3(T_target[:3, :3] @ T[:3, :3].T)
    return np.concatenate([dp, dR])


def newton_pose(
    robot: Robot, T_target: np.ndarray, q0: np.ndarray, tol: float = 1e-12, max_iter: int = 20
) -> tuple[np.ndarray, float, int]:
    """Refine q0 so that FK(q) = T_target (full pose), staying on q0's branch.

    Returns:
        ``(q, residual, iterations)``; residual is the norm of the last
        pose error [m, rad].
    """
    q = np.array(q0, dtype=float)
    res = np.inf
    for it in range(max_iter):
        M, J = pose_and_jacobian(robot, q)
        e = pose_error(T_target, M)
        res = float(np.linalg.norm(e))
        if res <= tol:
            return q, res, it
        q = q + np.linalg.solve(J, e)
    M = fk_matrix(robot, q)
    return q, float(np.linalg.norm(pose_error(T_target, M))), max_iter


def newton_position(
    robot: Robot, p_target: np.ndarray, q0: np.ndarray, free: slice, tol: float = 1e-13, max_iter: int = 20
) -> tuple[np.ndarray, float, int]:
    """Refine the ``free`` joints of q0 so that the tool0 origin is at p_target.

    The other joints keep their values (the thesis's Cartesian mode moves
    joints 4-6 on their own 4-3-4 and solves joints 1-3 for the position).

    Returns:
        ``(q, residual [m], iterations)``.
    """
    q = np.array(q0, dtype=float)
    res = np.inf
    for it in range(max_iter):
        M, J = pose_and_jacobian(robot, q)
        e = p_target - M[:3, 3]
        res = float(np.linalg.norm(e))
        if res <= tol:
            return q, res, it
        q[free] = q[free] + np.linalg.solve(J[:3, free], e)
    M = fk_matrix(robot, q)
    return q, float(np.linalg.norm(p_target - M[:3, 3])), max_iter
