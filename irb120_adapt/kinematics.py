"""Forward and analytic inverse kinematics (thesis ch. 2.3-2.4, extended).

Follows the thesis:

* :func:`fk_dh` is the closed form of ``0T6`` (eq. 2.6-2.10, Appendix A):
  every entry written out in sines and cosines, no matrix products.
* :func:`ik` solves joints 1-3 geometrically (wrist centre eq. 2.13, joint 1
  eq. 2.14, joints 2-3 with the ELBOW operator, eq. 2.15-2.36) and joints
  4-6 with the WRIST operator and the corrected sign ``M = WRIST sign(Omega)``
  (eq. 2.37-2.50, Table 2.3). At a degenerate wrist (``z3 x a = 0``) joint 4
  keeps its current value and joint 6 takes the whole rotation (end of
  ch. 2.4.2.3). Two misprints of the thesis are corrected: eq. 2.27's
  denominator is ``2 a2 sqrt(a3^2 + d4^2)`` and eq. 2.28 is ``sin psi =
  sqrt(1 - cos^2 psi)``. Eq. 2.17-2.20 are evaluated multiplied by R (atan2
  is scale-free) with ``R cos beta = a2 - L cos psi``, ``R sin beta = L sin
  psi`` (equal to 2.19-2.20 in exact arithmetic): taking sin beta from its
  own square root leaves joints 2 and 3 inconsistent by ~1e-8 rad where the
  arm is stretched or folded, and the pose off by ~1e-9 m.

Extends it:

* The shoulder branch ``theta1 + pi`` ("back", the backswept configurations
  the thesis leaves as future work, ch. 7), so :func:`ik` returns every
  solution: 8 in general, fewer where branches coincide (elbow stretched or
  folded at the workspace boundary; degenerate wrist). Returned solutions
  are distinct.
* Any arm of the IRB120 geometry class, read from ``robot.dh``: 6R,
  spherical wrist, ``alpha = (-90, 0, -90, -90, 90, 0)`` deg,
  ``d2 = d3 = d5 = 0``, ``a4 = a5 = a6 = 0``, any ``a1`` (shoulder offset),
  ``a2 > 0``, ``a3``, ``d1``, ``d4``, ``d6``, any joint map and base/tool
  transforms. Other robots raise :class:`UnsupportedRobot`.
* Joint angles are ABB's q (``robot.dh`` maps them to D-H angles), wrapped
  into the joint ranges, with a ``within_limits`` flag per solution;
  :func:`ik_nearest` picks the solution nearest a configuration;
  :func:`ik_batch` solves many poses at once in numpy.
* :func:`fk` is Pinocchio's forward kinematics for any Robot.

Equivalent angles. A solution is unique modulo 2 pi per joint. Each angle is
reported as the representative inside its joint range nearest the reference
configuration ``q_near`` (default q = 0); for joints whose range is shorter
than a turn (IRB120 joints 1-5) at most one representative is in range, and
when none is, the one nearest the middle of the range is returned (with
``within_limits`` False). Joint 6 of the IRB120 spans +-400 deg, so 2 or 3
values of q6 give the same pose; :func:`ik` returns the one nearest
``q_near[5]`` (nearest 0 by default) and :func:`equivalent_configurations`
lists all of them.

Singular cases and labels. Labels follow the thesis operators as Table 6.1
assigns them: "above" is ELBOW = +1 and "below" ELBOW = -1 (for the IRB120
the "above" solutions have q3 outside (-77, 103) deg, so only q3 in
(-110, -77) deg is reachable; Table 6.1's pair at -143.9 deg is not; note
that ELBOW = +1 puts the wrist centre at a negative y2 coordinate, the
opposite of the thesis's verbal definition in ch. 2.4.1), "down" is
WRIST = +1, i.e. ``s . y5 >= 0`` (``cos theta6 >= 0``).
When a pair coincides only one solution is returned, flagged in
``elbow_singular`` (the arm is stretched or folded to within rounding,
``1 - |cos psi| <= 1e-14``: the two branches would differ by < 3e-7 rad) /
``wrist_singular`` (``|z3 x a| < 1e-10``); :meth:`IKSolutions.select` lets a
flagged solution match either label of its pair. When the wrist centre lies
on the joint-1 axis (``shoulder_singular``) joint 1 is free; it keeps its
reference value.
"""

from __future__ import annotations

import itertools
import math
import weakref
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ._validation import as_array, as_se3, as_vector, check_rotation
from .dh import DHChain, dh_angles_from_q, q_from_dh_angles
from .exceptions import InvalidInput, UnknownName, UnreachablePose, UnsupportedRobot
from .robot import Robot

__all__ = [
    "SHOULDER_LABELS",
    "ELBOW_LABELS",
    "WRIST_LABELS",
    "IK_SLOTS",
    "IKSolutions",
    "IKBatch",
    "fk",
    "fk_dh",
    "fk_dh_batch",
    "fk_closed_form",
    "ik",
    "ik_nearest",
    "ik_batch",
    "equivalent_configurations",
]

SHOULDER_LABELS: tuple[str, str] = ("front", "back")
ELBOW_LABELS: tuple[str, str] = ("above", "below")
WRIST_LABELS: tuple[str, str] = ("down", "up")
#: The 8 (shoulder, elbow, wrist) configurations, in the order of the slots of :func:`ik_batch`
#: (slot = 4 * shoulder + 2 * elbow + wrist) and of the solutions of :func:`ik`.
IK_SLOTS: tuple[tuple[str, str, str], ...] = tuple(itertools.product(SHOULDER_LABELS, ELBOW_LABELS, WRIST_LABELS))

_TWO_PI = 2.0 * math.pi
_IRB120_ALPHA = (-0.5 * math.pi, 0.0, -0.5 * math.pi, -0.5 * math.pi, 0.5 * math.pi, 0.0)
_GEOMETRY_TOL = 1e-9
#: Below this |z3 x a| = |sin theta5| the wrist is degenerate: theta4 is kept (its effect on
#: the pose is below this size in rad).
_WRIST_SINGULAR_TOL = 1e-10
#: The two elbow branches coincide when 1 - |cos psi| is below this (psi < 1.4e-7 rad; the branches
#: would differ by 2 psi in theta3, the wrist centre is within ~1e-15 m of the shell): cos psi is
#: then rounded to +-1. Testing sin psi instead would miss exact singularities, whose computed
#: sin psi is ~sqrt(eps) = 1.5e-8.
_ELBOW_SINGULAR_TOL = 1e-14
#: Wrist centre closer than this to the joint-1 axis [m]: joint 1 is free.
_SHOULDER_SINGULAR_TOL = 1e-12
#: A wrist centre up to this far outside the reachable shell is moved onto it [m].
_REACH_TOL = 1e-10
#: Joint-limit tolerance [rad] (as ``Robot.within_limits``).
_LIMIT_TOL = 1e-9
_FAST_ROTATION_TOL = 1e-6  # = _validation.ROTATION_TOLERANCE; failures are re-checked there


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True, eq=False)
class _Geometry:
    """A DHChain checked to be of the IRB120 class, with constants for the solvers."""

    a1: float
    a2: float
    a3: float
    d1: float
    d4: float
    d6: float
    L: float  # distance elbow -> wrist centre, sqrt(a3^2 + d4^2) [m]
    sphi: float  # eq. 2.30
    cphi: float  # eq. 2.29
    r_min: float  # reachable shell around the shoulder [m]
    r_max: float


def _check_geometry(dh: DHChain) -> _Geometry:
    problems = []
    if dh.n != 6:
        raise UnsupportedRobot(f"analytic kinematics needs a 6-joint D-H chain of the IRB120 class, got {dh.n} joints")
    alpha_err = np.abs(np.angle(np.exp(1j * (dh.alpha - np.array(_IRB120_ALPHA)))))
    if np.any(alpha_err > _GEOMETRY_TOL):
        problems.append(
            f"alpha = {np.round(np.degrees(dh.alpha), 6).tolist()} deg (expected (-90, 0, -90, -90, 90, 0))"
        )
    for name, vals, idx in (("d", dh.d, (1, 2, 4)), ("a", dh.a, (3, 4, 5))):
        for i in idx:
            if abs(vals[i]) > _GEOMETRY_TOL:
                problems.append(f"{name}{i + 1} = {vals[i]:g} m (expected 0)")
    a2 = float(dh.a[1])
    L = math.hypot(float(dh.a[2]), float(dh.d[3]))
    if a2 <= _GEOMETRY_TOL:
        problems.append(f"a2 = {a2:g} m (expected > 0)")
    if L <= _GEOMETRY_TOL:
        problems.append("a3 = d4 = 0 (expected an elbow-to-wrist distance > 0)")
    if problems:
        raise UnsupportedRobot(
            "D-H chain is not of the IRB120 geometry class (6R, spherical wrist, alpha = (-90, 0, -90, -90, 90, 0) "
            "deg, d2 = d3 = d5 = 0, a4 = a5 = a6 = 0, a2 > 0): " + "; ".join(problems)
        )
    return _Geometry(
        a1=float(dh.a[0]),
        a2=a2,
        a3=float(dh.a[2]),
        d1=float(dh.d[0]),
        d4=float(dh.d[3]),
        d6=float(dh.d[5]),
        L=L,
        sphi=float(dh.d[3]) / L,
        cphi=float(dh.a[2]) / L,
        r_min=abs(a2 - L),
        r_max=a2 + L,
    )


_GEOMETRIES: weakref.WeakKeyDictionary[DHChain, _Geometry] = weakref.WeakKeyDictionary()


def _geometry(dh: DHChain | None) -> tuple[DHChain, _Geometry]:
    if dh is None:
        from .description import IRB120_DH

        dh = IRB120_DH
    elif not isinstance(dh, DHChain):
        raise InvalidInput(f"dh must be a DHChain, got {type(dh).__name__}")
    g = _GEOMETRIES.get(dh)
    if g is None:
        g = _GEOMETRIES[dh] = _check_geometry(dh)
    return dh, g


def _signed_permutation(R: np.ndarray) -> tuple[tuple[int, int, int], tuple[float, float, float]] | None:
    """(column of the nonzero entry of each row, its sign) if R is a signed permutation, else None."""
    if not np.all(np.isclose(np.abs(R), np.round(np.abs(R)), atol=1e-15, rtol=0.0)):
        return None
    cols = tuple(int(np.argmax(np.abs(R[i]))) for i in range(3))
    return cols, tuple(float(R[i, cols[i]]) for i in range(3))  # type: ignore[return-value]


class _Solver:
    """Per-robot constants of the analytic IK (built once per Robot, cached)."""

    def __init__(self, robot: Robot):
        if not isinstance(robot, Robot):
            raise InvalidInput(f"robot must be a Robot, got {type(robot).__name__}")
        if robot.dh is None:
            raise UnsupportedRobot(
                f"robot {robot.name!r} has no D-H description; the closed-form FK and analytic IK support arms of "
                "the IRB120 geometry class with a DHChain (load_irb120(), or a Robot whose .dh is such a chain); "
                "fk() works for any robot"
            )
        if robot.nq != 6:
            raise UnsupportedRobot(f"analytic IK needs a 6-joint robot, {robot.name!r} has nq = {robot.nq}")
        self.dh, self.g = _geometry(robot.dh)
        dh = self.dh
        self.offset = tuple(float(x) for x in dh.theta_offset)
        self.sign = tuple(float(x) for x in dh.sign)
        # Joint ranges in D-H angles: theta = offset + sign * q.
        a = dh.theta_offset + dh.sign * robot.q_lower
        b = dh.theta_offset + dh.sign * robot.q_upper
        self.lo = np.minimum(a, b)
        self.hi = np.maximum(a, b)
        self.wide = (self.hi - self.lo) >= _TWO_PI
        self.theta_zero = np.array(dh.theta_offset, dtype=float)
        self.default_wrap = self.wrap_constants(self.theta_zero)
        # Pose in D-H frame 0: T_dh0_dh6 = inv(T_base_dh0) T_base_tool0 inv(T_dhn_tool).
        self.B = np.linalg.inv(dh.T_base_dh0)
        self.C = np.linalg.inv(dh.T_dhn_tool)
        pb = _signed_permutation(self.B[:3, :3])
        pc = _signed_permutation(self.C[:3, :3].T)
        self.fast_frames = pb is not None and pc is not None
        if pb is not None and pc is not None:
            self.bcols, self.bsign = pb
            self.crows, self.csign = pc  # column j of C's rotation: nonzero in row crows[j]
            self.tb = tuple(float(x) for x in self.B[:3, 3])
            self.tc = tuple(float(x) for x in self.C[:3, 3])
            self.tc_zero = not any(self.tc)

    def wrap_constants(
        self, theta_ref: np.ndarray
    ) -> tuple[tuple[float, float, float, bool, float, float, bool, bool], ...]:
        """Per joint ``(base, b_lo, b_hi, wide, lo, hi, identity, free)`` for :func:`_representative`.

        An atan2 result x in [-pi, pi] maps to ``x + base`` (+- 2 pi when x < b_lo / x > b_hi): the
        representative nearest the reference (joints whose range spans a turn) or nearest the middle
        of the range (the others), then for a wide joint shifted by a turn if that brings it into the
        range. ``lo, hi`` are the D-H range widened by the limit tolerance; ``identity``: x is its own
        representative for every x; ``free``: additionally every x is within the range.
        """
        out = []
        for j in range(6):
            lo, hi = float(self.lo[j]) - _LIMIT_TOL, float(self.hi[j]) + _LIMIT_TOL
            wide = bool(self.wide[j])
            c = min(max(float(theta_ref[j]), lo), hi) if wide else 0.5 * (lo + hi)
            k = math.floor((c + math.pi) / _TWO_PI)
            c0 = c - k * _TWO_PI  # in [-pi, pi)
            identity = k == 0 and c0 == 0.0 and (not wide or (lo <= -math.pi and hi >= math.pi))
            free = identity and lo <= -math.pi and hi >= math.pi
            out.append((k * _TWO_PI, c0 - math.pi, c0 + math.pi, wide, lo, hi, identity, free))
        return tuple(out)

    def wrap_constants_batch(self, theta_ref: np.ndarray) -> np.ndarray:
        """:meth:`wrap_constants` for references (N, 6), as an array (6, 8, N)."""
        lo = (self.lo - _LIMIT_TOL)[:, None]
        hi = (self.hi + _LIMIT_TOL)[:, None]
        wide = self.wide[:, None]
        c = np.where(wide, np.clip(theta_ref.T, lo, hi), 0.5 * (lo + hi))  # (6, N)
        k = np.floor((c + math.pi) / _TWO_PI)
        c0 = c - k * _TWO_PI
        out = np.empty((6, 8, theta_ref.shape[0]))
        out[:, 0] = k * _TWO_PI
        out[:, 1] = c0 - math.pi
        out[:, 2] = c0 + math.pi
        out[:, 3] = wide
        out[:, 4] = lo
        out[:, 5] = hi
        out[:, 6] = 0.0  # identity / free are only used with a shared reference
        out[:, 7] = 0.0
        return out


def _representative(x: float, w: tuple[float, float, float, bool, float, float, bool, bool]) -> float:
    """The equivalent of the angle x in [-pi, pi] chosen as described in the module docstring."""
    y = x + w[0]
    if x < w[1]:
        y += _TWO_PI
    elif x > w[2]:
        y -= _TWO_PI
    if w[3]:
        if y > w[5]:
            y -= _TWO_PI
        elif y < w[4]:
            y += _TWO_PI
    return y


_SOLVERS: weakref.WeakKeyDictionary[Robot, _Solver] = weakref.WeakKeyDictionary()


def _solver(robot: Robot) -> _Solver:
    try:
        return _SOLVERS[robot]
    except (KeyError, TypeError):
        s = _Solver(robot)
        _SOLVERS[robot] = s
        return s


# --------------------------------------------------------------------------- forward kinematics


def _fk_entries(c: list[Any], s: list[Any], C23: Any, S23: Any, g: _Geometry) -> tuple[Any, ...]:
    """Eq. 2.7-2.10 generalised by the shoulder offset a1: (n, s, a, p) of 0T6, entry by entry.

    Works on floats and on numpy arrays alike (only + - * on the inputs).
    """
    c1, c2, c4, c5, c6 = c[0], c[1], c[3], c[4], c[5]
    s1, s2, s4, s5, s6 = s[0], s[1], s[3], s[4], s[5]
    A = s1 * s4 + c1 * C23 * c4  # recurring groups of eq. 2.7-2.10
    B = s1 * C23 * c4 - c1 * s4
    Cg = s1 * c4 - c1 * C23 * s4
    D = c1 * c4 + s1 * C23 * s4
    E = S23 * c4
    Px = c5 * A + c1 * S23 * s5
    Py = c5 * B + s1 * S23 * s5
    Pz = C23 * s5 - E * c5
    nx = c6 * Px + s6 * Cg
    ny = c6 * Py - s6 * D
    nz = c6 * Pz + S23 * s4 * s6
    sx = c6 * Cg - s6 * Px
    sy = -c6 * D - s6 * Py
    sz = S23 * s4 * c6 - s6 * Pz
    ax = s5 * A - c1 * S23 * c5
    ay = s5 * B - s1 * S23 * c5
    az = -C23 * c5 - E * s5
    arm = g.a1 + g.a2 * c2 + g.a3 * C23 - g.d4 * S23
    px = c1 * arm + g.d6 * ax
    py = s1 * arm + g.d6 * ay
    pz = g.d1 - g.a2 * s2 - g.a3 * S23 - g.d4 * C23 + g.d6 * az
    return nx, ny, nz, sx, sy, sz, ax, ay, az, px, py, pz


def fk_dh(theta: npt.ArrayLike, dh: DHChain | None = None) -> np.ndarray:
    """Thesis closed-form forward kinematics ``0T6`` (eq. 2.6-2.10, Appendix A).

    The entries are written out in sines and cosines for the IRB120 geometry
    class (with the shoulder offset a1 added; a1 = 0 gives the thesis's
    equations); :func:`irb120_adapt.dh.dh_forward` is the generic product.

    Args:
        theta: D-H joint angles [rad], shape (6,).
        dh: A DHChain of the IRB120 class; default the thesis IRB120 chain.

    Returns:
        ``0T6``, D-H frame 6 in D-H frame 0 [m], shape (4, 4).

    Raises:
        InvalidInput: theta is not 6 finite numbers.
        UnsupportedRobot: dh is not of the IRB120 geometry class.
    """
    _, g = _geometry(dh)
    th = as_vector(theta, 6, "theta").tolist()
    c = [math.cos(x) for x in th]
    s = [math.sin(x) for x in th]
    t23 = th[1] + th[2]
    e = _fk_entries(c, s, math.cos(t23), math.sin(t23), g)
    return np.array(
        [
            [e[0], e[3], e[6], e[9]],
            [e[1], e[4], e[7], e[10]],
            [e[2], e[5], e[8], e[11]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk_dh_batch(theta: npt.ArrayLike, dh: DHChain | None = None) -> np.ndarray:
    """Vectorised :func:`fk_dh` over a batch of D-H angles.

    Args:
        theta: D-H joint angles [rad], shape (N, 6).
        dh: A DHChain of the IRB120 class; default the thesis IRB120 chain.

    Returns:
        ``0T6`` per row [m], shape (N, 4, 4).
    """
    _, g = _geometry(dh)
    th = as_array(theta, (None, 6), "theta")
    c = list(np.cos(th).T)
    s = list(np.sin(th).T)
    t23 = th[:, 1] + th[:, 2]
    e = _fk_entries(c, s, np.cos(t23), np.sin(t23), g)
    T = np.zeros((th.shape[0], 4, 4))
    T[:, :3, :3] = np.stack(e[:9], axis=-1).reshape(-1, 3, 3).transpose(0, 2, 1)
    T[:, :3, 3] = np.stack(e[9:], axis=-1)
    T[:, 3, 3] = 1.0
    return T


def fk_closed_form(robot: Robot, q: npt.ArrayLike) -> np.ndarray:
    """``T_base_tool0`` from the thesis closed form on the robot's joint angles.

    ``T_base_tool0(q) = T_base_dh0 @ 0T6(theta(q)) @ T_dhn_tool`` with
    ``theta = dh_angles_from_q(robot.dh, q)``.

    Args:
        robot: A Robot whose ``dh`` is of the IRB120 geometry class.
        q: Joint angles [rad], shape (6,) or (N, 6).

    Returns:
        The tool pose in the base frame [m], shape (4, 4) or (N, 4, 4).

    Raises:
        UnsupportedRobot: robot has no such D-H description.
        InvalidInput: q has the wrong shape or is not finite.
    """
    solver = _solver(robot)
    qa = np.asarray(q, dtype=float)
    if qa.ndim == 1:
        T = fk_dh(dh_angles_from_q(solver.dh, as_vector(qa, 6, "q")), solver.dh)
    else:
        T = fk_dh_batch(dh_angles_from_q(solver.dh, as_array(qa, (None, 6), "q")), solver.dh)
    out: np.ndarray = solver.dh.T_base_dh0 @ T @ solver.dh.T_dhn_tool
    return out


_TOOL_FRAME_IDS: weakref.WeakKeyDictionary[Robot, int] = weakref.WeakKeyDictionary()


def _tool_frame_id(robot: Robot) -> int:
    fid = _TOOL_FRAME_IDS.get(robot)
    if fid is None:
        fid = _TOOL_FRAME_IDS[robot] = robot.tool_frame_id
    return fid


def fk(robot: Robot, q: npt.ArrayLike, frame: str | None = None) -> pin.SE3:
    """Forward kinematics through Pinocchio, for any Robot.

    Args:
        robot: Any Robot.
        q: Joint configuration [rad], shape (nq,).
        frame: Frame name; default ``robot.tool_frame``.

    Returns:
        Pose of the frame in the base (world) frame, a new ``pin.SE3``.

    Raises:
        InvalidInput: q has the wrong shape or is not finite.
        UnknownName: the model has no such frame.
    """
    qa = as_vector(q, robot.nq, "q")
    fid = _tool_frame_id(robot) if frame is None else robot.frame_id(frame)
    pin.forwardKinematics(robot.model, robot.data, qa)
    return pin.SE3(pin.updateFramePlacement(robot.model, robot.data, fid))


# --------------------------------------------------------------------------- results


def _frozen(x: np.ndarray) -> np.ndarray:
    x.setflags(write=False)
    return x


def _check_label(kind: str, value: str | None, valid: tuple[str, str]) -> None:
    if value is not None and value not in valid:
        raise UnknownName(f"{kind} configuration", value, valid)


@dataclass(frozen=True, eq=False)
class IKSolutions:
    """All inverse-kinematics solutions of one pose, in the order of :data:`IK_SLOTS`.

    Iterating yields the rows of ``q``; ``len()`` is the number of solutions.

    Attributes:
        q: Joint angles [rad], shape (k, 6), each wrapped as described in the module docstring.
        theta: The same solutions as thesis D-H angles [rad], shape (k, 6).
        labels: (shoulder, elbow, wrist) of each solution: ("front" | "back", "above" | "below",
            "down" | "up").
        within_limits: Whether each solution lies within the joint limits, shape (k,).
        elbow_singular: The elbow is stretched or folded (workspace boundary): the "above" and
            "below" solutions coincide and only one is returned, shape (k,).
        wrist_singular: Degenerate wrist (q5 = 0 or 180 deg): joint 4 was kept at its reference
            value and the "down"/"up" pair coincides, shape (k,).
        shoulder_singular: The wrist centre lies on the joint-1 axis: joint 1 was kept at its
            reference value (any value gives a solution).
    """

    q: np.ndarray
    theta: np.ndarray
    labels: tuple[tuple[str, str, str], ...]
    within_limits: np.ndarray
    elbow_singular: np.ndarray
    wrist_singular: np.ndarray
    shoulder_singular: bool

    def __len__(self) -> int:
        return len(self.labels)

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter(self.q)

    def __getitem__(self, i: int) -> np.ndarray:
        return self.q[i]  # type: ignore[no-any-return]

    def __repr__(self) -> str:
        rows = ", ".join(
            f"{'/'.join(lab)}{'' if ok else '(out of limits)'}"
            for lab, ok in zip(self.labels, self.within_limits, strict=True)
        )
        return f"IKSolutions({len(self)}: {rows})"

    def _mask(self, shoulder: str | None, elbow: str | None, wrist: str | None, within_limits_only: bool) -> list[bool]:
        _check_label("shoulder", shoulder, SHOULDER_LABELS)
        _check_label("elbow", elbow, ELBOW_LABELS)
        _check_label("wrist", wrist, WRIST_LABELS)
        keep = []
        for i, (sh, el, wr) in enumerate(self.labels):
            ok = shoulder is None or sh == shoulder
            ok = ok and (elbow is None or el == elbow or bool(self.elbow_singular[i]))
            ok = ok and (wrist is None or wr == wrist or bool(self.wrist_singular[i]))
            ok = ok and (not within_limits_only or bool(self.within_limits[i]))
            keep.append(ok)
        return keep

    def select(
        self,
        shoulder: str | None = None,
        elbow: str | None = None,
        wrist: str | None = None,
        *,
        within_limits_only: bool = False,
    ) -> IKSolutions:
        """The solutions with the given labels (None = any).

        A solution flagged elbow- or wrist-singular matches both labels of its pair.

        Raises:
            UnknownName: a label is not one of :data:`SHOULDER_LABELS` etc.
        """
        keep = self._mask(shoulder, elbow, wrist, within_limits_only)
        idx = np.flatnonzero(keep)
        return IKSolutions(
            q=_frozen(self.q[idx]),
            theta=_frozen(self.theta[idx]),
            labels=tuple(self.labels[i] for i in idx),
            within_limits=_frozen(self.within_limits[idx]),
            elbow_singular=_frozen(self.elbow_singular[idx]),
            wrist_singular=_frozen(self.wrist_singular[idx]),
            shoulder_singular=self.shoulder_singular,
        )

    def nearest(
        self, q_ref: npt.ArrayLike, *, within_limits_only: bool = True, weights: npt.ArrayLike | None = None
    ) -> int | None:
        """Index of the solution nearest ``q_ref`` (weighted Euclidean distance in joint space [rad]),
        or None if there is none (with ``within_limits_only``, none within the limits).

        Distances use the stored representatives; :func:`ik_nearest` solves with ``q_near=q_ref``
        first so that joint 6 is already the equivalent nearest ``q_ref``."""
        qr = as_vector(q_ref, 6, "q_ref")
        w = np.ones(6) if weights is None else as_vector(weights, 6, "weights")
        if len(self) == 0:
            return None
        d = (((self.q - qr) ** 2) * w).sum(axis=1)
        if within_limits_only:
            d = np.where(self.within_limits, d, np.inf)
        i = int(np.argmin(d))
        return None if not np.isfinite(d[i]) else i


@dataclass(frozen=True, eq=False)
class IKBatch:
    """Inverse-kinematics solutions of N poses in 8 fixed slots (:data:`IK_SLOTS`).

    Attributes:
        q: Joint angles [rad], shape (N, 8, 6); NaN in slots that hold no solution.
        theta: D-H angles [rad], shape (N, 8, 6); NaN likewise.
        valid: Slot holds a solution, shape (N, 8). A pose out of reach has none; a coinciding
            pair keeps one slot (as :func:`ik`).
        within_limits: Valid and within the joint limits, shape (N, 8).
        elbow_singular, wrist_singular: As in :class:`IKSolutions`, shape (N, 8).
        shoulder_singular: Wrist centre on the joint-1 axis, shape (N,).
        distance: How far the wrist centre lies outside the reachable shell [m], 0 when
            reachable, shape (N,).
        labels: :data:`IK_SLOTS`.
    """

    q: np.ndarray
    theta: np.ndarray
    valid: np.ndarray
    within_limits: np.ndarray
    elbow_singular: np.ndarray
    wrist_singular: np.ndarray
    shoulder_singular: np.ndarray
    distance: np.ndarray
    labels: tuple[tuple[str, str, str], ...] = IK_SLOTS

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def nearest(
        self, q_ref: npt.ArrayLike, *, within_limits_only: bool = True, weights: npt.ArrayLike | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per pose, the solution nearest ``q_ref`` (shape (6,) or (N, 6)).

        Distances use the stored representatives: solve with ``q_near=q_ref`` so that joint 6
        (and any joint whose range spans a turn) is already the equivalent nearest ``q_ref``.

        Returns:
            (q, found): q [rad] shape (N, 6) (NaN rows where nothing was found), found shape (N,).
        """
        qr = np.asarray(q_ref, dtype=float)
        if qr.shape not in ((6,), (len(self), 6)) or not np.all(np.isfinite(qr)):
            raise InvalidInput(f"q_ref must be finite with shape (6,) or ({len(self)}, 6), got shape {qr.shape}")
        w = np.ones(6) if weights is None else as_vector(weights, 6, "weights")
        ok = self.within_limits if within_limits_only else self.valid
        d = np.where(ok, (((self.q - qr[..., None, :]) ** 2) * w).sum(axis=-1), np.inf)
        i = np.argmin(d, axis=1)
        found = np.isfinite(d[np.arange(len(self)), i])
        q = np.where(found[:, None], self.q[np.arange(len(self)), i], np.nan)
        return q, found


# --------------------------------------------------------------------------- inverse kinematics, one pose


def _pose_rows(T: Any) -> list[list[float]]:
    """The 4x4 homogeneous matrix of T as nested lists (cheap path for SE3 / float arrays)."""
    if isinstance(T, pin.SE3):
        return T.homogeneous.tolist()  # type: ignore[no-any-return]
    if isinstance(T, np.ndarray) and T.shape == (4, 4) and T.dtype == np.float64:
        return T.tolist()  # type: ignore[no-any-return]
    return as_array(T, (4, 4), "T_base_tool0").tolist()  # type: ignore[no-any-return]


def _pose_in_dh0(solver: _Solver, rows: list[list[float]]) -> tuple[float, ...]:
    """(n, s, a, p) of D-H frame 6 in D-H frame 0 from T_base_tool0 (rows)."""
    if not solver.fast_frames:
        M = solver.B @ np.array(rows) @ solver.C
        return tuple(M[:3, :3].T.ravel().tolist() + M[:3, 3].tolist())
    b0, b1, b2 = solver.bcols
    g0, g1, g2 = solver.bsign
    c0, c1, c2 = solver.crows
    h0, h1, h2 = solver.csign
    r0, r1, r2 = rows[b0], rows[b1], rows[b2]
    if solver.tc_zero:
        p0, p1, p2 = r0[3], r1[3], r2[3]
    else:
        t0, t1, t2 = solver.tc
        p0 = r0[3] + r0[0] * t0 + r0[1] * t1 + r0[2] * t2
        p1 = r1[3] + r1[0] * t0 + r1[1] * t1 + r1[2] * t2
        p2 = r2[3] + r2[0] * t0 + r2[1] * t1 + r2[2] * t2
    tb = solver.tb
    return (
        g0 * h0 * r0[c0], g1 * h0 * r1[c0], g2 * h0 * r2[c0],
        g0 * h1 * r0[c1], g1 * h1 * r1[c1], g2 * h1 * r2[c1],
        g0 * h2 * r0[c2], g1 * h2 * r1[c2], g2 * h2 * r2[c2],
        g0 * p0 + tb[0], g1 * p1 + tb[1], g2 * p2 + tb[2],
    )  # fmt: skip


def _check_pose_fast(T: Any, rows: list[list[float]]) -> None:
    """Cheap finiteness / last-row / orthonormality test; anything doubtful goes to ``as_se3``."""
    r0, r1, r2, r3 = rows
    total = sum(r0) + sum(r1) + sum(r2) + sum(r3)
    ok = math.isfinite(total) and r3[0] == 0.0 and r3[1] == 0.0 and r3[2] == 0.0 and r3[3] == 1.0
    if ok:
        nx, ny, nz = r0[0], r1[0], r2[0]
        sx, sy, sz = r0[1], r1[1], r2[1]
        ax, ay, az = r0[2], r1[2], r2[2]
        tol = _FAST_ROTATION_TOL
        det = ax * (ny * sz - nz * sy) + ay * (nz * sx - nx * sz) + az * (nx * sy - ny * sx)
        ok = (
            abs(nx * nx + ny * ny + nz * nz - 1.0) <= tol
            and abs(sx * sx + sy * sy + sz * sz - 1.0) <= tol
            and abs(ax * ax + ay * ay + az * az - 1.0) <= tol
            and abs(nx * sx + ny * sy + nz * sz) <= tol
            and abs(nx * ax + ny * ay + nz * az) <= tol
            and abs(sx * ax + sy * ay + sz * az) <= tol
            and abs(det - 1.0) <= tol
        )
    if not ok:
        as_se3(T, "T_base_tool0")  # raises the precise error, or accepts a borderline pose


def _unreachable(g: _Geometry, R: list[float], out: list[float]) -> UnreachablePose:
    i = 0 if out[0] <= out[1] else 1
    dist = out[i]
    return UnreachablePose(
        f"pose is out of reach: the wrist centre is {dist:.6g} m outside the reachable shell (its distance "
        f"from the shoulder must be in [{g.r_min:.6g}, {g.r_max:.6g}] m, got {R[i]:.6g} m)",
        distance=dist,
    )


def _solve(
    solver: _Solver, e: tuple[float, ...], wrap: tuple[Any, ...], th1_keep: float, th4_keep: float
) -> tuple[list[Any], bool, list[float], list[float]]:
    """Scalar core of the analytic IK in D-H frame 0 (eq. 2.13-2.50 + the back shoulder branch).

    Plain-float ``math`` arithmetic: numpy's per-call overhead would dominate at this size.

    Returns:
        (rows, shoulder_singular, R per shoulder branch, distance outside the shell per branch);
        rows is flat, 10 entries per solution: theta1..theta6, slot, within_limits,
        elbow_singular, wrist_singular.
    """
    g = solver.g
    nx, ny, nz, sx, sy, sz, ax, ay, az, px, py, pz = e
    w1, w2, w3, w4, w5, w6 = wrap
    lo4, hi4, lo5, hi5, lo6, hi6 = w4[4], w4[5], w5[4], w5[5], w6[4], w6[5]
    id4, id5, id6 = w4[6], w5[6], w6[6]
    free6 = w6[7]
    atan2 = math.atan2
    rep = _representative
    # eq. 2.13: wrist centre.
    d6 = g.d6
    px -= d6 * ax
    py -= d6 * ay
    pz -= d6 * az
    r = math.sqrt(px * px + py * py)
    shoulder_singular = r < _SHOULDER_SINGULAR_TOL
    if shoulder_singular:  # joint 1 is free: keep its reference value
        c1 = math.cos(th1_keep)
        s1 = math.sin(th1_keep)
        th1_front = rep(atan2(s1, c1), w1)
        th1_back = rep(atan2(-s1, -c1), w1)
    else:
        c1 = px / r
        s1 = py / r
        th1_front = rep(atan2(py, px), w1)  # eq. 2.14
        th1_back = rep(atan2(-py, -px), w1)
    h = pz - g.d1
    a2, L = g.a2, g.L
    sphi, cphi = g.sphi, g.cphi
    rows: list[Any] = []
    Rs: list[float] = []
    outs: list[float] = []
    for slot_b, th1, c1b, s1b in ((0, th1_front, c1, s1), (4, th1_back, -c1, -s1)):
        u = c1b * px + s1b * py - g.a1  # eq. 2.15 (r) with the shoulder offset and branch
        R = math.sqrt(u * u + h * h)  # eq. 2.16
        out = max(R - g.r_max, g.r_min - R)
        Rs.append(R)
        outs.append(out)
        if out > _REACH_TOL:
            continue
        ok1 = w1[4] <= th1 <= w1[5]
        cp = (a2 * a2 + L * L - R * R) / (2.0 * a2 * L)  # eq. 2.27 (corrected)
        elbow_singular = 1.0 - abs(cp) <= _ELBOW_SINGULAR_TOL
        if elbow_singular:  # stretched / folded up to rounding: the ELBOW branches coincide
            cp, sp = (1.0 if cp > 0.0 else -1.0), 0.0
        else:
            sp = math.sqrt((1.0 - cp) * (1.0 + cp))  # eq. 2.28 (corrected)
        # eq. 2.17-2.20 times R (atan2 below is scale-free): sin/cos alpha = h/R, u/R, and beta
        # from the elbow triangle, R cos(beta) = a2 - L cos(psi), R sin(beta) = L sin(psi)
        # (= eq. 2.19-2.20 exactly, and consistent with psi where the arm is stretched or folded).
        sa, ca = h, u
        cb = a2 - L * cp
        sb = L * sp
        for slot_e, E in ((0, 1.0), (2, -1.0)):
            if slot_e and elbow_singular:
                break
            s2 = -sa * cb + E * ca * sb  # eq. 2.24 (times R^2)
            c2 = ca * cb + E * sa * sb  # eq. 2.25 (times R^2)
            n2 = math.sqrt(s2 * s2 + c2 * c2)
            if n2 > 0.0:
                s2 /= n2
                c2 /= n2
            else:  # wrist centre on the shoulder (possible only if a2 = L): theta2 is free
                s2, c2 = 0.0, 1.0
            s3 = sphi * cp - E * cphi * sp  # eq. 2.34
            c3 = -cphi * cp - E * sphi * sp  # eq. 2.35
            th2 = rep(atan2(s2, c2), w2)  # eq. 2.26
            th3 = rep(atan2(s3, c3), w3)  # eq. 2.36
            ok123 = ok1 and w2[4] <= th2 <= w2[5] and w3[4] <= th3 <= w3[5]
            C23 = c2 * c3 - s2 * s3
            S23 = s2 * c3 + c2 * s3
            # Columns of 0R3 (eq. 2.3): x3 = (c1 C23, s1 C23, -S23), y3 = (s1, -c1, 0), z3.
            x3x, x3y = c1b * C23, s1b * C23
            z3x, z3y, z3z = -c1b * S23, -s1b * S23, -C23
            # eq. 2.37: z3 x a.
            kx = z3y * az - z3z * ay
            ky = z3z * ax - z3x * az
            kz = z3x * ay - z3y * ax
            kn = math.sqrt(kx * kx + ky * ky + kz * kz)
            c5 = ax * z3x + ay * z3y + az * z3z  # eq. 2.46: -a . y4 with y4 = -z3
            slot = slot_b + slot_e
            if kn >= _WRIST_SINGULAR_TOL:
                om = sx * kx + sy * ky + sz * kz  # eq. 2.41 (times |z3 x a|)
                if om == 0.0:
                    om = nx * kx + ny * ky + nz * kz
                m = 1.0 / kn if om >= 0.0 else -1.0 / kn  # M = WRIST sign(Omega) / |z3 x a|, WRIST = +1
                z4x, z4y, z4z = m * kx, m * ky, m * kz
                s4 = S23 * z4z - z4x * x3x - z4y * x3y  # eq. 2.42: -z4 . x3
                c4 = z4x * s1b - z4y * c1b  # eq. 2.43: z4 . y3
                s5 = ax * (c4 * x3x + s4 * s1b) + ay * (c4 * x3y - s4 * c1b) - az * c4 * S23  # eq. 2.45: a . x4
                s6 = nx * z4x + ny * z4y + nz * z4z  # eq. 2.48: n . y5, y5 = z4
                c6 = sx * z4x + sy * z4y + sz * z4z  # eq. 2.49
                # WRIST = +1 ("down") and -1 ("up": M flips, z4 -> -z4), eq. 2.44, 2.47, 2.50.
                t4d, t5d, t6d = atan2(s4, c4), atan2(s5, c5), atan2(s6, c6)
                t4u, t5u, t6u = atan2(-s4, -c4), atan2(-s5, c5), atan2(-s6, -c6)
                if not id4:
                    t4d, t4u = rep(t4d, w4), rep(t4u, w4)
                if not id5:
                    t5d, t5u = rep(t5d, w5), rep(t5u, w5)
                if not id6:
                    t6d, t6u = rep(t6d, w6), rep(t6u, w6)
                okd = ok123 and lo4 <= t4d <= hi4 and lo5 <= t5d <= hi5 and (free6 or lo6 <= t6d <= hi6)
                oku = ok123 and lo4 <= t4u <= hi4 and lo5 <= t5u <= hi5 and (free6 or lo6 <= t6u <= hi6)
                rows.extend((th1, th2, th3, t4d, t5d, t6d, slot, okd, elbow_singular, False))
                rows.extend((th1, th2, th3, t4u, t5u, t6u, slot + 1, oku, elbow_singular, False))
            else:  # degenerate wrist: keep theta4, theta6 takes the rotation (end of ch. 2.4.2.3)
                c4 = math.cos(th4_keep)
                s4 = math.sin(th4_keep)
                z4x, z4y, z4z = -s4 * x3x + c4 * s1b, -s4 * x3y - c4 * c1b, s4 * S23
                s5 = ax * (c4 * x3x + s4 * s1b) + ay * (c4 * x3y - s4 * c1b) - az * c4 * S23
                s6 = nx * z4x + ny * z4y + nz * z4z
                c6 = sx * z4x + sy * z4y + sz * z4z
                t4, t5, t6 = rep(atan2(s4, c4), w4), rep(atan2(s5, c5), w5), rep(atan2(s6, c6), w6)
                ok = ok123 and lo4 <= t4 <= hi4 and lo5 <= t5 <= hi5 and lo6 <= t6 <= hi6
                up = not (c6 > 0.0 or (c6 == 0.0 and s6 >= 0.0))  # "down": s . y5 >= 0
                rows.extend((th1, th2, th3, t4, t5, t6, slot + up, ok, elbow_singular, True))
    return rows, shoulder_singular, Rs, outs


def _references(
    solver: _Solver, q_near: npt.ArrayLike | None, q4: float | None
) -> tuple[tuple[Any, ...], float, float]:
    if q_near is None:
        wrap = solver.default_wrap
        th1_keep = solver.offset[0]
        th4_keep = solver.offset[3]
    else:
        th_ref = dh_angles_from_q(solver.dh, as_vector(q_near, 6, "q_near"))
        wrap = solver.wrap_constants(th_ref)
        th1_keep = float(th_ref[0])
        th4_keep = float(th_ref[3])
    if q4 is not None:
        if not isinstance(q4, (int, float)) or not math.isfinite(q4):
            raise InvalidInput(f"q4 must be a finite joint-4 angle [rad], got {q4!r}")
        th4_keep = solver.offset[3] + solver.sign[3] * float(q4)
    return wrap, th1_keep, th4_keep


def ik(
    robot: Robot,
    T_base_tool0: pin.SE3 | npt.ArrayLike,
    *,
    shoulder: str | None = None,
    elbow: str | None = None,
    wrist: str | None = None,
    within_limits_only: bool = False,
    q_near: npt.ArrayLike | None = None,
    q4: float | None = None,
) -> IKSolutions:
    """Every analytic inverse-kinematics solution of one tool pose (thesis ch. 2.4, extended).

    Implements eq. 2.13-2.50 for both shoulder branches, both ELBOW and both
    WRIST operator values (see the module docstring for labels, wrapping and
    singular cases).

    Args:
        robot: A Robot whose ``dh`` is of the IRB120 geometry class.
        T_base_tool0: Tool pose in the base frame, ``pin.SE3`` or (4, 4) [m].
        shoulder: Keep only "front" or "back" solutions (None = all).
        elbow: Keep only "above" (ELBOW = +1) or "below" (ELBOW = -1).
        wrist: Keep only "down" (WRIST = +1) or "up" (WRIST = -1).
        within_limits_only: Keep only solutions within the joint limits.
        q_near: Reference configuration [rad], shape (6,) (for example the current one):
            joints whose range spans a turn (joint 6) take the representative nearest it; at a
            degenerate wrist joint 4 keeps ``q_near[3]`` and at a shoulder singularity joint 1
            keeps ``q_near[0]``. Default q = 0.
        q4: Joint-4 angle [rad] to keep at a degenerate wrist (overrides ``q_near[3]``).

    Returns:
        The solutions (possibly none after filtering), distinct, in :data:`IK_SLOTS` order.

    Raises:
        UnreachablePose: the wrist centre is outside the reachable shell (``.distance`` [m]).
        InvalidInput: T is not a finite (4, 4) homogeneous matrix or SE3; q_near is not (6,).
        InvalidRotation: the rotation is not orthonormal with determinant +1.
        UnsupportedRobot: the robot has no D-H description of the IRB120 class.
        UnknownName: a label is not valid.
    """
    solver = _solver(robot)
    rows4 = _pose_rows(T_base_tool0)
    _check_pose_fast(T_base_tool0, rows4)
    wrap, th1_keep, th4_keep = (
        (solver.default_wrap, solver.offset[0], solver.offset[3])
        if q_near is None and q4 is None
        else _references(solver, q_near, q4)
    )
    rows, shoulder_singular, Rs, outs = _solve(solver, _pose_in_dh0(solver, rows4), wrap, th1_keep, th4_keep)
    if not rows:
        raise _unreachable(solver.g, Rs, outs)
    if shoulder is not None or elbow is not None or wrist is not None or within_limits_only:
        _check_label("shoulder", shoulder, SHOULDER_LABELS)
        _check_label("elbow", elbow, ELBOW_LABELS)
        _check_label("wrist", wrist, WRIST_LABELS)
        keep = []
        for i in range(0, len(rows), 10):
            row = rows[i : i + 10]
            if _matches(row, shoulder, elbow, wrist, within_limits_only):
                keep.extend(row)
        rows = keep
    # One array for angles and flags: each numpy call costs ~1 us at this size.
    k = len(rows) // 10
    arr = np.fromiter(rows, dtype=float, count=10 * k).reshape(k, 10)
    theta = arr[:, :6]
    theta.setflags(write=False)
    q = q_from_dh_angles(solver.dh, theta)
    q.setflags(write=False)
    flags = arr[:, 7:] > 0.5
    flags.setflags(write=False)
    return IKSolutions(
        q=q,
        theta=theta,
        labels=tuple([IK_SLOTS[rows[i]] for i in range(6, 10 * k, 10)]),
        within_limits=flags[:, 0],
        elbow_singular=flags[:, 1],
        wrist_singular=flags[:, 2],
        shoulder_singular=shoulder_singular,
    )


def _matches(row: list[Any], shoulder: str | None, elbow: str | None, wrist: str | None, limits: bool) -> bool:
    sh, el, wr = IK_SLOTS[int(row[6])]
    return (
        (shoulder is None or sh == shoulder)
        and (elbow is None or el == elbow or row[8])
        and (wrist is None or wr == wrist or row[9])
        and (row[7] or not limits)
    )


def ik_nearest(
    robot: Robot,
    T_base_tool0: pin.SE3 | npt.ArrayLike,
    q_ref: npt.ArrayLike,
    *,
    within_limits_only: bool = True,
    weights: npt.ArrayLike | None = None,
) -> np.ndarray:
    """The IK solution nearest ``q_ref`` (for trajectories: ``q_ref`` = the previous configuration).

    Equivalent angles are taken nearest ``q_ref`` (``ik(..., q_near=q_ref)``), then the solution
    with the smallest weighted Euclidean joint distance is returned.

    Args:
        robot: A Robot whose ``dh`` is of the IRB120 geometry class.
        T_base_tool0: Tool pose in the base frame, ``pin.SE3`` or (4, 4) [m].
        q_ref: Reference configuration [rad], shape (6,).
        within_limits_only: Consider only solutions within the joint limits.
        weights: Per-joint weights of the distance, shape (6,); default all 1.

    Returns:
        Joint angles [rad], shape (6,).

    Raises:
        UnreachablePose: out of reach (``.distance`` > 0), or no solution within the joint
            limits (``.distance`` = 0).
    """
    sols = ik(robot, T_base_tool0, q_near=q_ref)
    i = sols.nearest(q_ref, within_limits_only=within_limits_only, weights=weights)
    if i is None:
        found = ", ".join("/".join(lab) for lab in sols.labels)
        raise UnreachablePose(
            f"pose is reachable but none of its {len(sols)} IK solutions ({found}) lies within the joint limits",
            distance=0.0,
        )
    return np.array(sols.q[i])


# --------------------------------------------------------------------------- inverse kinematics, batch


def _check_rotations_fast(R: np.ndarray) -> None:
    """Vectorised orthonormality test of R (N, 3, 3) on components; failures go to ``check_rotation``."""
    n, s, a = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    nx, ny, nz, sx, sy, sz, ax, ay, az = n[:, 0], n[:, 1], n[:, 2], s[:, 0], s[:, 1], s[:, 2], a[:, 0], a[:, 1], a[:, 2]
    det = ax * (ny * sz - nz * sy) + ay * (nz * sx - nx * sz) + az * (nx * sy - ny * sx)
    err = np.abs(det - 1.0)
    for u, v in ((n, n), (s, s), (a, a)):
        err = np.maximum(err, np.abs(u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1] + u[:, 2] * v[:, 2] - 1.0))
    for u, v in ((n, s), (n, a), (s, a)):
        err = np.maximum(err, np.abs(u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1] + u[:, 2] * v[:, 2]))
    if not np.all(err <= _FAST_ROTATION_TOL):  # NaN-safe
        check_rotation(R, "T_base_tool0 rotation")


def _rep_arr(x: np.ndarray, wrap: np.ndarray, j: int) -> np.ndarray:
    """Vectorised :func:`_representative` of joint j; ``wrap`` is (6, 8) or per pose (6, 8, N)
    (broadcast against x (..., N))."""
    base, blo, bhi, wide, lo, hi, identity, _ = wrap[j]
    if wrap.ndim == 2 and identity:
        return x
    y = x + base
    y += np.where(x < blo, _TWO_PI, 0.0)
    y -= np.where(x > bhi, _TWO_PI, 0.0)
    if np.any(wide):
        wide_b = np.asarray(wide) > 0.5
        y -= np.where(wide_b & (y > hi), _TWO_PI, 0.0)
        y += np.where(wide_b & (y < lo), _TWO_PI, 0.0)
    return y


def _in_range(x: np.ndarray, wrap: np.ndarray, j: int) -> np.ndarray:
    if wrap.ndim == 2 and wrap[j, 7]:
        return np.ones((1,) * x.ndim, dtype=bool)  # every angle is within the range
    return (x >= wrap[j, 4]) & (x <= wrap[j, 5])  # type: ignore[no-any-return]


def ik_batch(
    robot: Robot,
    T_base_tool0: npt.ArrayLike,
    *,
    q_near: npt.ArrayLike | None = None,
    q4: npt.ArrayLike | None = None,
) -> IKBatch:
    """All IK solutions of N poses, vectorised in numpy (the algorithm of :func:`ik`).

    Args:
        robot: A Robot whose ``dh`` is of the IRB120 geometry class.
        T_base_tool0: Tool poses in the base frame [m], shape (N, 4, 4).
        q_near: Reference configuration(s) [rad], shape (6,) or (N, 6); as in :func:`ik`.
        q4: Joint-4 angle(s) [rad] at a degenerate wrist, scalar or shape (N,).

    Returns:
        An :class:`IKBatch` (its arrays may be non-contiguous views); unreachable poses have no
        valid slot and ``distance`` > 0 (no error is raised).

    Raises:
        InvalidInput, InvalidRotation, UnsupportedRobot: as :func:`ik`.
    """
    solver = _solver(robot)
    g = solver.g
    T = as_array(T_base_tool0, (None, 4, 4), "T_base_tool0")
    N = T.shape[0]
    last = T[:, 3]
    bad_row = (last[:, 0] != 0.0) | (last[:, 1] != 0.0) | (last[:, 2] != 0.0) | (last[:, 3] != 1.0)
    if np.any(bad_row):
        bad = int(np.argmax(bad_row))
        raise InvalidInput(f"T_base_tool0 (pose {bad}) last row must be [0, 0, 0, 1], got {T[bad, 3].tolist()}")
    _check_rotations_fast(T[:, :3, :3])
    th1_ref: float | np.ndarray
    if q_near is None:
        th1_ref, th4_keep = solver.offset[0], np.full(N, solver.offset[3])
        wrap = np.array(solver.default_wrap, dtype=float)  # (6, 8)
    else:
        qn = np.asarray(q_near, dtype=float)
        if qn.shape not in ((6,), (N, 6)) or not np.all(np.isfinite(qn)):
            raise InvalidInput(f"q_near must be finite with shape (6,) or ({N}, 6), got shape {qn.shape}")
        th_ref = dh_angles_from_q(solver.dh, qn)
        if qn.ndim == 1:
            wrap = np.array(solver.wrap_constants(th_ref), dtype=float)
            th1_ref, th4_keep = float(th_ref[0]), np.full(N, th_ref[3])
        else:
            wrap = solver.wrap_constants_batch(th_ref)  # (6, 8, N)
            th1_ref, th4_keep = th_ref[:, 0], th_ref[:, 3]
    if q4 is not None:
        q4a = np.broadcast_to(np.asarray(q4, dtype=float), (N,))
        if not np.all(np.isfinite(q4a)):
            raise InvalidInput("q4 must be finite")
        th4_keep = solver.offset[3] + solver.sign[3] * q4a

    # Pose axis last throughout (long inner loops); D-H frame 6 in D-H frame 0 as components (N,).
    if solver.fast_frames:
        bc, bs, cr, cs = solver.bcols, solver.bsign, solver.crows, solver.csign
        Rc = [[bs[i] * cs[j] * T[:, bc[i], cr[j]] for j in range(3)] for i in range(3)]
        tc = solver.tc
        pt = [T[:, i, 3] + T[:, i, 0] * tc[0] + T[:, i, 1] * tc[1] + T[:, i, 2] * tc[2] for i in range(3)]
        pc = [bs[i] * pt[bc[i]] + solver.tb[i] for i in range(3)]
    else:
        M = solver.B @ T @ solver.C
        Rc = [[M[:, i, j] for j in range(3)] for i in range(3)]
        pc = [M[:, i, 3] for i in range(3)]
    nx, ny, nz = Rc[0][0], Rc[1][0], Rc[2][0]
    sx, sy, sz = Rc[0][1], Rc[1][1], Rc[2][1]
    ax, ay, az = Rc[0][2], Rc[1][2], Rc[2][2]
    px = pc[0] - g.d6 * ax  # eq. 2.13
    py = pc[1] - g.d6 * ay
    pz = pc[2] - g.d6 * az
    r = np.sqrt(px * px + py * py)
    sh_sing = r < _SHOULDER_SINGULAR_TOL
    any_sh = bool(np.any(sh_sing))
    if any_sh:  # joint 1 free: keep its reference
        r_safe = np.where(sh_sing, 1.0, r)
        c1f = np.where(sh_sing, np.cos(th1_ref), px / r_safe)
        s1f = np.where(sh_sing, np.sin(th1_ref), py / r_safe)
    else:
        c1f, s1f = px / r, py / r
    # Shoulder axis: (2, N) = (front/back, pose).
    c1 = np.stack([c1f, -c1f])
    s1 = np.stack([s1f, -s1f])
    th1 = np.arctan2(np.stack([py, -py]), np.stack([px, -px]))  # eq. 2.14
    if any_sh:
        th1 = np.where(sh_sing, np.arctan2(s1, c1), th1)
    th1 = _rep_arr(th1, wrap, 0)
    u = c1 * px + s1 * py - g.a1
    h = pz - g.d1
    R = np.sqrt(u * u + h * h)  # eq. 2.16
    out = np.maximum(R - g.r_max, g.r_min - R)
    reach = out <= _REACH_TOL
    cp = (g.a2**2 + g.L**2 - R * R) / (2.0 * g.a2 * g.L)  # eq. 2.27
    el_sing = 1.0 - np.abs(cp) <= _ELBOW_SINGULAR_TOL
    cp = np.where(el_sing, np.sign(cp), cp)
    sp = np.sqrt((1.0 - cp) * (1.0 + cp))  # eq. 2.28
    # eq. 2.17-2.20 times R, as in _solve.
    sa, ca = np.broadcast_to(h, u.shape), u
    cb = g.a2 - g.L * cp
    sb = g.L * sp
    # Elbow axis: (2, 2, N) = (shoulder, ELBOW = +1 / -1, pose).
    E = np.array([1.0, -1.0])[:, None]
    sa, ca, cb, sb, cp, sp = (x[:, None, :] for x in (sa, ca, cb, sb, cp, sp))
    s2 = -sa * cb + E * (ca * sb)  # eq. 2.24 (times R^2)
    c2 = ca * cb + E * (sa * sb)  # eq. 2.25 (times R^2)
    n2 = np.sqrt(s2 * s2 + c2 * c2)
    if np.all(n2 > 0.0):
        s2 = s2 / n2
        c2 = c2 / n2
    else:  # wrist centre on the shoulder (possible only if a2 = L): theta2 is free
        z = n2 == 0.0
        n2 = np.where(z, 1.0, n2)
        s2 = np.where(z, 0.0, s2 / n2)
        c2 = np.where(z, 1.0, c2 / n2)
    s3 = g.sphi * cp - E * (g.cphi * sp)  # eq. 2.34
    c3 = -g.cphi * cp - E * (g.sphi * sp)  # eq. 2.35
    th2 = _rep_arr(np.arctan2(s2, c2), wrap, 1)  # eq. 2.26
    th3 = _rep_arr(np.arctan2(s3, c3), wrap, 2)  # eq. 2.36
    C23 = c2 * c3 - s2 * s3
    S23 = s2 * c3 + c2 * s3
    c1b, s1b = c1[:, None, :], s1[:, None, :]
    x3x, x3y = c1b * C23, s1b * C23  # x3 = (c1 C23, s1 C23, -S23), y3 = (s1, -c1, 0)
    z3x, z3y, z3z = -c1b * S23, -s1b * S23, -C23
    kx = z3y * az - z3z * ay  # eq. 2.37
    ky = z3z * ax - z3x * az
    kz = z3x * ay - z3y * ax
    kn = np.sqrt(kx * kx + ky * ky + kz * kz)
    deg = kn < _WRIST_SINGULAR_TOL
    any_deg = bool(np.any(deg))
    kn_safe = np.where(deg, 1.0, kn) if any_deg else kn
    om = sx * kx + sy * ky + sz * kz  # eq. 2.41 (times |z3 x a|)
    zero = om == 0.0
    if np.any(zero):
        om = np.where(zero, nx * kx + ny * ky + nz * kz, om)
    m = np.where(om >= 0.0, 1.0, -1.0) / kn_safe  # Table 2.3, WRIST = +1
    z4x, z4y, z4z = m * kx, m * ky, m * kz
    if any_deg:  # keep theta4 (end of ch. 2.4.2.3)
        c4k, s4k = np.cos(th4_keep), np.sin(th4_keep)
        z4x = np.where(deg, -s4k * x3x + c4k * s1b, z4x)
        z4y = np.where(deg, -s4k * x3y - c4k * c1b, z4y)
        z4z = np.where(deg, s4k * S23, z4z)
    s4 = S23 * z4z - z4x * x3x - z4y * x3y  # eq. 2.42
    c4 = z4x * s1b - z4y * c1b  # eq. 2.43
    s5 = ax * (c4 * x3x + s4 * s1b) + ay * (c4 * x3y - s4 * c1b) - az * (c4 * S23)  # eq. 2.45
    c5 = ax * z3x + ay * z3y + az * z3z  # eq. 2.46
    s6 = nx * z4x + ny * z4y + nz * z4z  # eq. 2.48
    c6 = sx * z4x + sy * z4y + sz * z4z  # eq. 2.49
    # Wrist axis: (2, 2, 2, N) = (shoulder, elbow, WRIST = +1 / -1, pose), eq. 2.44, 2.47, 2.50;
    # WRIST = -1 flips z4. At a degenerate wrist both slots hold the WRIST = +1 formula.
    flip = np.where(deg, 1.0, -1.0) if any_deg else -1.0
    th4 = _rep_arr(np.stack([np.arctan2(s4, c4), np.arctan2(flip * s4, flip * c4)], axis=2), wrap, 3)
    th5 = _rep_arr(np.stack([np.arctan2(s5, c5), np.arctan2(flip * s5, c5)], axis=2), wrap, 4)
    th6 = _rep_arr(np.stack([np.arctan2(s6, c6), np.arctan2(flip * s6, flip * c6)], axis=2), wrap, 5)
    theta = np.empty((6, 2, 2, 2, N))
    theta[0] = th1[:, None, None, :]
    theta[1] = th2[:, :, None, :]
    theta[2] = th3[:, :, None, :]
    theta[3] = th4
    theta[4] = th5
    theta[5] = th6
    ok = _in_range(th1, wrap, 0)[:, None, None, :] & _in_range(th2, wrap, 1)[:, :, None, :]
    ok = ok & _in_range(th3, wrap, 2)[:, :, None, :] & _in_range(th4, wrap, 3)
    ok = ok & _in_range(th5, wrap, 4) & _in_range(th6, wrap, 5)
    valid = reach[:, None, None, :] & ~(el_sing[:, None, None, :] & np.array([False, True])[:, None, None])
    if any_deg:
        is_down = (c6 > 0.0) | ((c6 == 0.0) & (s6 >= 0.0))  # s . y5 >= 0
        valid = valid & (~deg[:, :, None, :] | np.stack([is_down, ~is_down], axis=2))
    valid = np.broadcast_to(valid, (2, 2, 2, N)).reshape(8, N)
    theta = np.where(valid, theta.reshape(6, 8, N), np.nan)
    # (6, 8, N) -> (8 N, 6) view for the conversion -> (N, 8, 6) view.
    q = q_from_dh_angles(solver.dh, theta.reshape(6, 8 * N).T).reshape(8, N, 6).transpose(1, 0, 2)
    el = np.broadcast_to(el_sing[:, None, None, :], (2, 2, 2, N)).reshape(8, N) & valid
    wr = np.broadcast_to(deg[:, :, None, :], (2, 2, 2, N)).reshape(8, N) & valid
    dist = np.where(reach.any(axis=0), 0.0, out.min(axis=0))
    return IKBatch(
        q=_frozen(q),
        theta=_frozen(theta.transpose(2, 1, 0)),
        valid=_frozen(valid.T),
        within_limits=_frozen((np.broadcast_to(ok, (2, 2, 2, N)).reshape(8, N) & valid).T),
        elbow_singular=_frozen(el.T),
        wrist_singular=_frozen(wr.T),
        shoulder_singular=_frozen(sh_sing),
        distance=_frozen(dist),
    )


# --------------------------------------------------------------------------- equivalents


def equivalent_configurations(robot: Robot, q: npt.ArrayLike, *, tol: float = _LIMIT_TOL) -> np.ndarray:
    """Every configuration equal to q modulo 2 pi per joint that lies within the joint limits.

    For the IRB120 only joint 6 (+-400 deg) has more than one equivalent:
    2 or 3 values. Works for any Robot with revolute joints (nq = nv).

    Args:
        robot: Any Robot.
        q: Joint angles [rad], shape (nq,).
        tol: Limit tolerance [rad].

    Returns:
        Shape (k, nq), k >= 0, sorted lexicographically; empty when a joint
        has no equivalent within its limits.
    """
    qa = as_vector(q, robot.nq, "q")
    choices = []
    for j in range(robot.nq):
        lo, hi = float(robot.q_lower[j]), float(robot.q_upper[j])
        k0 = math.ceil((lo - tol - qa[j]) / _TWO_PI)
        k1 = math.floor((hi + tol - qa[j]) / _TWO_PI)
        choices.append([qa[j] + k * _TWO_PI for k in range(k0, k1 + 1)])
    out = np.array(list(itertools.product(*choices)), dtype=float).reshape(-1, robot.nq)
    return out
