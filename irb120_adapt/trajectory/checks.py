"""Feasibility checks along a trajectory: limits, torques, singularities, IK branch flips.

Every check looks at every sample and raises a typed error naming the time,
the joint and the value of the first violation:

- joint position limits and velocity limits (``robot.q_lower/q_upper``,
  ``robot.v_max``) and, given a model to evaluate it with, the inverse
  dynamics torque ``rnea(q, qd, qdd)`` against ``robot.tau_max`` (Table 5.3):
  :class:`~irb120_adapt.exceptions.JointLimitViolation`;
- distance to a kinematic singularity, the smallest singular value of the
  scaled tool Jacobian (:func:`singularity_measure`):
  :class:`~irb120_adapt.exceptions.SingularConfiguration`;
- an IK branch flip, a jump between two samples larger than the velocity
  limit allows: :class:`IKBranchFlip`.

Reach is checked where poses are turned into joints (an unreachable pose
raises :class:`~irb120_adapt.exceptions.UnreachablePose` there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidParameter, Irb120AdaptError, JointLimitViolation, SingularConfiguration
from ..robot import Robot
from . import _kin
from .base import Trajectory

__all__ = [
    "IKBranchFlip",
    "TrajectoryReport",
    "check_trajectory",
    "singularity_measure",
    "singularity_measures",
    "inverse_dynamics_torques",
    "SINGULARITY_THRESHOLD",
    "SINGULARITY_LENGTH",
]

#: Default minimum of :func:`singularity_measure` along a Cartesian trajectory.
#: On the IRB120 the full measure is about 0.48 |q5| near the wrist
#: singularity, so 0.02 keeps |q5| above about 2.4 deg.
SINGULARITY_THRESHOLD: float = 0.02

#: Length that makes linear Jacobian rows dimensionless [m] (about the IRB120's
#: upper-arm and forearm lengths, 0.27 and 0.30 m).
SINGULARITY_LENGTH: float = 0.3


class IKBranchFlip(Irb120AdaptError, ValueError):
    """Two consecutive samples lie on different IK branches (a joint jumps).

    Attributes:
        joint: Joint index (0-based).
        value: The jump of that joint between the two samples [rad].
        time: Time of the later sample [s].
    """

    def __init__(self, message: str, joint: int, value: float, time: float):
        super().__init__(message)
        self.joint = int(joint)
        self.value = float(value)
        self.time = float(time)


@dataclass(frozen=True)
class TrajectoryReport:
    """What the checks measured (all over every sample).

    Attributes:
        position_margin: Smallest distance to a position limit per joint [rad], (nv,).
        peak_velocity: max |qd| per joint [rad/s], (nv,).
        velocity_ratio: ``peak_velocity / v_max``, (nv,).
        peak_acceleration: max |qdd| per joint [rad/s^2], (nv,).
        min_singularity: Smallest :func:`singularity_measure` over the samples (always
            measured, arm-only if the check was; the threshold only decides whether to raise).
        min_singularity_time: Time of that minimum [s].
        max_step: Largest joint change between two samples [rad].
        peak_torque: max |tau| per joint [N m], (nv,), or None.
        torque_ratio: ``peak_torque / tau_max``, or None.
    """

    position_margin: np.ndarray
    peak_velocity: np.ndarray
    velocity_ratio: np.ndarray
    peak_acceleration: np.ndarray
    min_singularity: float
    min_singularity_time: float
    max_step: float
    peak_torque: np.ndarray | None = None
    torque_ratio: np.ndarray | None = None


def singularity_measure(
    robot: Robot, q: npt.ArrayLike, *, arm_only: bool = False, length: float = SINGULARITY_LENGTH
) -> float:
    """Distance to a singularity: the smallest singular value of the scaled tool Jacobian.

    Args:
        robot: The robot.
        q: Joint positions [rad], (nq,).
        arm_only: Use the position rows and the first three joints only
            (``J[:3, :3] / length``): the matrix the thesis's Cartesian mode
            inverts, blind to the wrist singularity that mode never inverts.
        length: Scale of the linear rows [m].

    Returns:
        The smallest singular value of ``diag(1/L, 1/L, 1/L, 1, 1, 1) J``
        (J in LOCAL_WORLD_ALIGNED at the tool frame) [dimensionless]; 0 at a
        singularity.
    """
    return float(singularity_measures(robot, np.asarray(q, dtype=float)[None, :], arm_only=arm_only, length=length)[0])


def singularity_measures(
    robot: Robot, q: npt.ArrayLike, *, arm_only: bool = False, length: float = SINGULARITY_LENGTH
) -> np.ndarray:
    """:func:`singularity_measure` for a batch of configurations q (N, nq), shape (N,)."""
    qs = np.asarray(q, dtype=float)
    model, data, fid = robot.model, robot.data, robot.tool_frame_id
    J = np.array([pin.computeFrameJacobian(model, data, qk, fid, _kin.LWA) for qk in qs])  # (N, 6, nv)
    if arm_only:
        A = J[:, :3, :3] / length
    else:
        A = np.concatenate([J[:, :3] / length, J[:, 3:]], axis=1)
    return np.linalg.svd(A, compute_uv=False)[:, -1]


def inverse_dynamics_torques(robot: Robot, traj: Trajectory) -> np.ndarray:
    """``rnea(q, qd, qdd)`` along the trajectory with ``robot``'s model [N m], (N, nv).

    Use ``robot.with_payload(...)`` to include a payload.
    """
    model, data = robot.model, robot.data
    return np.array([pin.rnea(model, data, q, v, a).copy() for q, v, a in zip(traj.q, traj.qd, traj.qdd, strict=True)])


def check_trajectory(
    robot: Robot,
    traj: Trajectory,
    *,
    positions: bool = True,
    velocities: bool = True,
    singularity_threshold: float | None = None,
    arm_only: bool = False,
    branch_flips: bool = True,
    torque_robot: Robot | None = None,
    velocity_margin: float = 1.0,
) -> TrajectoryReport:
    """Check every sample of ``traj`` and return what was measured.

    Args:
        robot: The robot whose limits apply.
        traj: The trajectory.
        positions: Check ``q_lower <= q <= q_upper``.
        velocities: Check ``|qd| <= velocity_margin * v_max``.
        singularity_threshold: Minimum of :func:`singularity_measure`; None
            skips the singularity check (a joint trajectory inverts no
            Jacobian; the minimum is still measured).
        arm_only: Measure the arm-only singularity (thesis Cartesian mode).
        branch_flips: Check that no joint moves more between two samples
            than ``1.5 * v_max * dt`` allows (an IK branch flip).
        torque_robot: If given, check ``|rnea(q, qd, qdd)| <= tau_max`` with
            this robot's model (for example with its payload).
        velocity_margin: Fraction of ``v_max`` allowed (in (0, 1]).

    Returns:
        The :class:`TrajectoryReport`.

    Raises:
        JointLimitViolation: A position, velocity or torque limit is exceeded
            (``.time``, ``.joint``, ``.value``).
        SingularConfiguration: The measure falls below the threshold (``.time``, ``.measure``).
        IKBranchFlip: A joint jumps between samples (``.time``, ``.joint``, ``.value``).
        InvalidParameter: ``velocity_margin`` is not in (0, 1].
    """
    if not (isinstance(velocity_margin, (int, float, np.floating)) and 0.0 < velocity_margin <= 1.0):  # NaN fails
        raise InvalidParameter(f"velocity_margin must be in (0, 1] (a fraction of v_max), got {velocity_margin!r}")
    t, q, qd = traj.t, traj.q, traj.qd
    lo, hi, vmax = robot.q_lower, robot.q_upper, robot.v_max
    tol = 1e-9
    if positions:
        bad = (q < lo - tol) | (q > hi + tol)
        if bad.any():
            k, j = _first(bad)
            raise JointLimitViolation(
                f"joint {j + 1} position {q[k, j]:.6g} rad ({np.degrees(q[k, j]):.2f} deg) at t = {t[k]:.4f} s "
                f"is outside its limits [{lo[j]:.4f}, {hi[j]:.4f}] rad",
                joint=j,
                value=q[k, j],
                time=t[k],
            )
    if velocities:
        bad = np.abs(qd) > velocity_margin * vmax + tol
        if bad.any():
            k, j = _first(bad)
            raise JointLimitViolation(
                f"joint {j + 1} velocity {qd[k, j]:.6g} rad/s at t = {t[k]:.4f} s exceeds its limit "
                f"{velocity_margin * vmax[j]:.4f} rad/s",
                joint=j,
                value=qd[k, j],
                time=t[k],
            )
    dq = np.abs(np.diff(q, axis=0))
    if branch_flips:
        allowed = 1.5 * vmax[None, :] * np.diff(t)[:, None] + 1e-9
        bad = dq > allowed
        if bad.any():
            k, j = _first(bad)
            raise IKBranchFlip(
                f"joint {j + 1} jumps by {dq[k, j]:.4g} rad between t = {t[k]:.4f} s and t = {t[k + 1]:.4f} s "
                f"(at most {allowed[k, j]:.4g} rad at its velocity limit): an IK branch flip",
                joint=j,
                value=dq[k, j],
                time=t[k + 1],
            )
    meas = singularity_measures(robot, q, arm_only=arm_only)
    kmin = int(np.argmin(meas))
    if singularity_threshold is not None:
        below = np.nonzero(meas < singularity_threshold)[0]
        if below.size:
            k = int(below[0])
            raise SingularConfiguration(
                f"the trajectory comes within {meas[k]:.3g} of a singularity at t = {t[k]:.4f} s "
                f"(measure below the threshold {singularity_threshold:g}; q = {np.round(q[k], 4).tolist()} rad)",
                time=float(t[k]),
                measure=float(meas[k]),
            )
    peak_tau = tau_ratio = None
    if torque_robot is not None:
        tau = inverse_dynamics_torques(torque_robot, traj)
        tmax = robot.tau_max
        bad = np.abs(tau) > tmax + tol
        if bad.any():
            k, j = _first(bad)
            raise JointLimitViolation(
                f"joint {j + 1} torque {tau[k, j]:.4g} N m at t = {t[k]:.4f} s exceeds its limit {tmax[j]:g} N m",
                joint=j,
                value=tau[k, j],
                time=t[k],
            )
        peak_tau = np.abs(tau).max(axis=0)
        tau_ratio = peak_tau / tmax
    peak_v = np.abs(qd).max(axis=0)
    return TrajectoryReport(
        position_margin=np.minimum(q - lo, hi - q).min(axis=0),
        peak_velocity=peak_v,
        velocity_ratio=peak_v / vmax,
        peak_acceleration=np.abs(traj.qdd).max(axis=0),
        min_singularity=float(meas[kmin]),
        min_singularity_time=float(t[kmin]),
        max_step=float(dq.max()) if dq.size else 0.0,
        peak_torque=peak_tau,
        torque_ratio=tau_ratio,
    )


def _first(mask: np.ndarray) -> tuple[int, int]:
    """(sample, joint) of the earliest True in a (N, nv) mask."""
    k = int(np.nonzero(mask.any(axis=1))[0][0])
    j = int(np.nonzero(mask[k])[0][0])
    return k, j
