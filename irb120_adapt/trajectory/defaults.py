"""The thesis scenarios' trajectories as named defaults (ch. 6.4).

The thesis prints only the start pose of its joint trajectory (eq. 6.4, in
D-H frame 0 with the tool as D-H frame 6); the end pose, the Cartesian
line's end points and every time are illegible. The choices here are
reachable by the real robot, within its position and velocity limits and,
with the thesis's 3 kg payload, its torque limits (Table 5.3), and they
move what the adaptive controller estimates (m6, m6 r6z and the link-6
moments): large joint 2 and 3 motion, a wrist that bends, and a tool that
turns about its own axis.

- :func:`thesis_joint_trajectory` (scenarios S3, S4): a 4-3-4 from eq. 6.4's
  pose to the pose of ``q = THESIS_JOINT_END_Q_DEG``, in 3 s. Eq. 6.4's pose
  has one IK solution within the joint limits, front/below/down
  ``q = (-87.71, -0.76, -21.23, 0, 112.00, -87.71) deg``; the end pose is
  solved in front/below/up (:data:`THESIS_JOINT_CONFIGURATIONS`), which gives
  back ``THESIS_JOINT_END_Q_DEG`` modulo 2 pi (joint 6 comes back as -210 deg,
  the representative of 150 deg nearest its start; joints 1-5 exactly): joint
  5 goes from 112 to 30 deg without crossing the wrist singularity
  (front/below/down would need q5 = -30 deg). Joints move by 118, 46, 39, 90,
  82 and 122 deg.
- :func:`thesis_cartesian_line` (S1, S2): the tool0 origin on a 0.589 m line
  across the front of the robot, rising 0.15 m, in 3 s with 0.6 s ramps; the
  tool starts pointing down and ends tilted 45 deg forward and turned 150
  deg about its axis. Thesis orientation mode by default.

Both are sampled at the thesis's RK4 step h = 0.01 s by default.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from .. import thesis
from ..exceptions import InvalidInput
from ..robot import Robot
from .base import Trajectory
from .cartesian import cartesian_line
from .joint import joint_trajectory_434_between_poses

__all__ = [
    "thesis_pose_in_base",
    "thesis_joint_start_pose",
    "thesis_joint_end_pose",
    "thesis_line_poses",
    "thesis_joint_trajectory",
    "thesis_cartesian_line",
    "THESIS_JOINT_END_Q_DEG",
    "THESIS_JOINT_CONFIGURATIONS",
    "THESIS_JOINT_DURATION",
    "THESIS_LINE_START",
    "THESIS_LINE_END",
    "THESIS_LINE_DURATION",
    "THESIS_LINE_RAMP",
]

#: End of the default joint trajectory: the pose of these joint angles [deg].
THESIS_JOINT_END_Q_DEG: tuple[float, ...] = (30.0, 45.0, -60.0, 90.0, 30.0, 150.0)
#: IK configurations of the default joint trajectory's start (the only one within limits) and end.
THESIS_JOINT_CONFIGURATIONS: tuple[dict[str, str], dict[str, str]] = (
    {"shoulder": "front", "elbow": "below", "wrist": "down"},
    {"shoulder": "front", "elbow": "below", "wrist": "up"},
)
#: Duration of the default joint trajectory [s].
THESIS_JOINT_DURATION: float = 3.0

#: Default line start: tool0 origin in the base frame [m], then the turn [deg] of tool0
#: about its own axis, ``R = R_down Rz(turn)`` with R_down = the tool pointing down
#: (eq. 6.4's orientation in the base frame).
THESIS_LINE_START: tuple[tuple[float, float, float], float] = ((0.25, -0.30, 0.40), -60.0)
#: Default line end: tool0 origin [m], then ``R = Ry(tilt) R_down Rz(turn)`` with (tilt, turn) [deg].
THESIS_LINE_END: tuple[tuple[float, float, float], tuple[float, float]] = ((0.40, 0.25, 0.55), (-45.0, 90.0))
#: Duration of the default line [s] and its acceleration and deceleration times (tau1, tauf - tau2) [s].
THESIS_LINE_DURATION: float = 3.0
THESIS_LINE_RAMP: float = 0.6


def thesis_pose_in_base(robot: Robot, pose: thesis.Pose) -> pin.SE3:
    """A thesis pose (D-H frame 6 in D-H frame 0, e.g. ``thesis.EQ_6_4_POSE``) as ``T_base_tool0``.

    ``T_base_tool0 = T_base_dh0 @ 0T6 @ T_dh6_tool0`` with the robot's D-H description
    (on the IRB120: frame 0 is 166 mm above the base, turned -90 deg about z, and tool0
    is D-H frame 6 turned 180 deg about z).
    """
    if robot.dh is None:
        raise InvalidInput(f"robot {robot.name!r} has no D-H description to place a thesis pose")
    T = np.eye(4)
    T[:3, :3] = np.array(pose.rotation, dtype=float)
    T[:3, 3] = np.array(pose.position, dtype=float)
    M = robot.dh.T_base_dh0 @ T @ robot.dh.T_dhn_tool
    return pin.SE3(M[:3, :3], M[:3, 3])


def thesis_joint_start_pose(robot: Robot) -> pin.SE3:
    """Eq. 6.4's start pose as ``T_base_tool0``: p = (0.010, -0.250, 0.666) m, tool pointing down."""
    return thesis_pose_in_base(robot, thesis.EQ_6_4_POSE)


def thesis_joint_end_pose(robot: Robot) -> pin.SE3:
    """The default end pose: FK of ``THESIS_JOINT_END_Q_DEG``."""
    from ._kin import fk_matrix

    M = fk_matrix(robot, np.radians(THESIS_JOINT_END_Q_DEG))
    return pin.SE3(M[:3, :3], M[:3, 3])


def _r_down(robot: Robot) -> np.ndarray:
    return np.array(thesis_joint_start_pose(robot).rotation)


def thesis_line_poses(robot: Robot) -> tuple[pin.SE3, pin.SE3]:
    """Start and end ``T_base_tool0`` of the default Cartesian line."""
    Rd = _r_down(robot)
    (p0, turn0), (pf, (tilt, turn1)) = THESIS_LINE_START, THESIS_LINE_END
    R0 = Rd @ pin.exp3(np.array([0.0, 0.0, np.radians(turn0)]))
    Rf = pin.exp3(np.array([0.0, np.radians(tilt), 0.0])) @ Rd @ pin.exp3(np.array([0.0, 0.0, np.radians(turn1)]))
    return pin.SE3(R0, np.array(p0)), pin.SE3(Rf, np.array(pf))


def thesis_joint_trajectory(robot: Robot, *, duration: float = THESIS_JOINT_DURATION, dt: float = thesis.RK4_STEP,
                            **kwargs: Any) -> Trajectory:  # fmt: skip
    """The 4-3-4 joint trajectory of scenarios S3 and S4 (eq. 6.4's pose to the default end pose).

    Args:
        robot: The IRB120 (or any robot with the analytic IK and a D-H description).
        duration: [s].
        dt: Sample step [s] (default the thesis's RK4 step, 0.01 s).
        **kwargs: Passed to :func:`~.joint.joint_trajectory_434_between_poses`.
    """
    cfg0, cfg1 = THESIS_JOINT_CONFIGURATIONS
    kwargs = {"configuration": cfg0, "end_configuration": cfg1, **kwargs}
    return joint_trajectory_434_between_poses(
        robot, thesis_joint_start_pose(robot), thesis_joint_end_pose(robot), duration=duration, dt=dt, **kwargs
    )


def thesis_cartesian_line(
    robot: Robot,
    *,
    duration: float = THESIS_LINE_DURATION,
    ramp: float = THESIS_LINE_RAMP,
    dt: float = thesis.RK4_STEP,
    orientation: str = "thesis",
    **kwargs: Any,
) -> Trajectory:
    """The Cartesian straight line of scenarios S1 and S2.

    Args:
        robot: The IRB120.
        duration: [s].
        ramp: Acceleration and deceleration time of eq. 4.38 [s].
        dt: Sample step [s].
        orientation: ``"thesis"`` (joints 4-6 on a 4-3-4) or ``"pose"`` (full pose tracking).
        **kwargs: Passed to :func:`~.cartesian.cartesian_trajectory`.
    """
    T0, Tf = thesis_line_poses(robot)
    return cartesian_line(
        robot, T0, Tf, duration=duration, accel_time=ramp, decel_time=ramp, dt=dt,
        orientation=orientation, **kwargs,  # type: ignore[arg-type]
    )  # fmt: skip
