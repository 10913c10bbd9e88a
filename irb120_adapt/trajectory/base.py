"""The Trajectory value: sampled t, q, qd, qdd and exact evaluation at any time.

A trajectory holds the samples on its grid and an evaluator that gives the
exact reference at any time in its span (the analytic 4-3-4 polynomials,
or for a Cartesian trajectory the path evaluated at t followed by an IK
refinement and the Jacobian), so a fixed-step RK4 can ask for the reference
at half steps without interpolating samples. It also carries the Cartesian
reference of ``tool0`` in the base frame: ``T_ref`` (N, 4, 4) and ``V_ref``
(N, 6), the linear and angular velocity ``[v; w]`` of the tool0 origin in
base-frame axes (Pinocchio's LOCAL_WORLD_ALIGNED). For a joint trajectory
that reference is the forward kinematics of q.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .._validation import frozen_array
from ..exceptions import InvalidInput, InvalidParameter

__all__ = ["Trajectory", "JointEvaluator", "BatchEvaluator", "PoseEvaluator"]

#: ``evaluator(t) -> (q, qd, qdd)`` at one time t [s].
JointEvaluator = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
#: ``batch_evaluator(times (M,)) -> (q, qd, qdd)``, each (M, nv), at several times [s] in one call.
BatchEvaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
#: ``pose_evaluator(t) -> (T_base_tool0 (4, 4), V (6,))`` at one time t [s].
PoseEvaluator = Callable[[float], tuple[np.ndarray, np.ndarray]]

#: Times this close to the span's ends [s] still count as inside it.
TIME_TOLERANCE = 1e-9


def _frozen(x: npt.ArrayLike | None) -> Any:
    return None if x is None else frozen_array(x)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A reference trajectory in joint space, with its Cartesian reference.

    Attributes:
        t: Sample times [s], shape (N,), strictly increasing.
        q: Joint positions [rad], shape (N, nv).
        qd: Joint velocities [rad/s], shape (N, nv).
        qdd: Joint accelerations [rad/s^2], shape (N, nv).
        kind: What made it: ``"joint_434"``, ``"cartesian_thesis"``,
            ``"cartesian_pose"`` (or a ``"+numerical"`` variant).
        T_ref: Reference pose ``T_base_tool0`` per sample, (N, 4, 4), or None.
        V_ref: Reference tool0 velocity ``[v; w]`` in base axes [m/s, rad/s],
            (N, 6), or None.
        info: Parameters that made it (knot times, poses, modes), read-only.
        evaluator: ``t -> (q, qd, qdd)``, exact at any t in the span; None
            means the samples only (evaluation off the grid raises).
        pose_evaluator: ``t -> (T (4, 4), V (6,))`` at any t, or None.
        batch_evaluator: ``times -> (q, qd, qdd)`` each (M, nv), the evaluator
            vectorized over times (for :meth:`at_many`), or None.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    kind: str
    T_ref: np.ndarray | None = None
    V_ref: np.ndarray | None = None
    info: Mapping[str, Any] = field(default_factory=dict)
    evaluator: JointEvaluator | None = field(default=None, repr=False)
    pose_evaluator: PoseEvaluator | None = field(default=None, repr=False)
    batch_evaluator: BatchEvaluator | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise InvalidInput(f"t must have shape (N,) with N >= 2, got {t.shape}")
        if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0.0):
            raise InvalidParameter("sample times t must be finite and strictly increasing")
        for name in ("q", "qd", "qdd"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.ndim != 2 or a.shape[0] != t.size:
                raise InvalidInput(f"{name} must have shape ({t.size}, nv), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise InvalidInput(f"{name} must be finite (no NaN or inf)")
            object.__setattr__(self, name, _frozen(a))
        if not (self.q.shape == self.qd.shape == self.qdd.shape):
            raise InvalidInput(f"q, qd, qdd shapes differ: {self.q.shape}, {self.qd.shape}, {self.qdd.shape}")
        if self.T_ref is not None and np.shape(self.T_ref) != (t.size, 4, 4):
            raise InvalidInput(f"T_ref must have shape ({t.size}, 4, 4), got {np.shape(self.T_ref)}")
        if self.V_ref is not None and np.shape(self.V_ref) != (t.size, 6):
            raise InvalidInput(f"V_ref must have shape ({t.size}, 6), got {np.shape(self.V_ref)}")
        object.__setattr__(self, "t", _frozen(t))
        object.__setattr__(self, "T_ref", _frozen(self.T_ref))
        object.__setattr__(self, "V_ref", _frozen(self.V_ref))
        object.__setattr__(self, "info", MappingProxyType(dict(self.info)))

    # -- span -------------------------------------------------------------
    @property
    def t0(self) -> float:
        """Start time [s]."""
        return float(self.t[0])

    @property
    def tf(self) -> float:
        """End time [s]."""
        return float(self.t[-1])

    @property
    def duration(self) -> float:
        """``tf - t0`` [s]."""
        return self.tf - self.t0

    @property
    def dt(self) -> float:
        """Nominal sample step [s] (the median spacing)."""
        return float(np.median(np.diff(self.t)))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    def __len__(self) -> int:
        return int(self.t.size)

    # -- evaluation -------------------------------------------------------
    def _check_time(self, t: float) -> float:
        tt = float(t)
        if not np.isfinite(tt) or tt < self.t0 - TIME_TOLERANCE or tt > self.tf + TIME_TOLERANCE:
            raise InvalidParameter(f"t must be within the trajectory span [{self.t0:g}, {self.tf:g}] s, got {t!r}")
        return min(max(tt, self.t0), self.tf)

    def _grid_index(self, t: float) -> int | None:
        k = int(np.searchsorted(self.t, t))
        for j in (k - 1, k):
            if 0 <= j < self.t.size and abs(self.t[j] - t) <= 1e-12:
                return j
        return None

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference ``(q, qd, qdd)`` at time t, each (nv,) [rad, rad/s, rad/s^2].

        Exact at any t in ``[t0, tf]``: the samples on the grid, the
        evaluator elsewhere (analytic for a 4-3-4; path, IK refinement and
        Jacobian for a Cartesian trajectory).

        Raises:
            InvalidParameter: t outside the span, or off the grid of a
                trajectory without an evaluator.
        """
        tt = self._check_time(t)
        j = self._grid_index(tt)
        if j is not None:
            return self.q[j].copy(), self.qd[j].copy(), self.qdd[j].copy()
        if self.evaluator is None:
            raise InvalidParameter(
                f"this {self.kind!r} trajectory has samples only; t = {t!r} s is not on its grid (dt = {self.dt:g} s)"
            )
        q, qd, qdd = self.evaluator(tt)
        return np.asarray(q, dtype=float), np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float)

    def at_many(self, times: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`at` for several times, each output (M, nv).

        With a ``batch_evaluator`` (4-3-4 polynomials and their cycles) all
        times are evaluated in one vectorized call: equal to :meth:`at` to
        rounding (on the grid :meth:`at` returns the stored samples, which the
        same evaluator made). Otherwise :meth:`at` is called time by time.

        Raises:
            InvalidParameter: a time outside the span (or off the grid of a
                trajectory without an evaluator).
        """
        ts = np.atleast_1d(np.asarray(times, dtype=float)).reshape(-1)
        if self.batch_evaluator is not None and ts.size:
            lo, hi = self.t0 - TIME_TOLERANCE, self.tf + TIME_TOLERANCE
            bad = ~((ts >= lo) & (ts <= hi))  # also NaN
            if bad.any():
                self._check_time(float(ts[np.flatnonzero(bad)[0]]))  # raises with the message of at()
            q, qd, qdd = self.batch_evaluator(np.clip(ts, self.t0, self.tf))
            return (np.asarray(q, dtype=float).reshape(ts.size, -1), np.asarray(qd, dtype=float).reshape(ts.size, -1),
                    np.asarray(qdd, dtype=float).reshape(ts.size, -1))
        out = [self.at(float(x)) for x in ts]
        if not out:
            return np.zeros((0, self.nv)), np.zeros((0, self.nv)), np.zeros((0, self.nv))
        return tuple(np.array([o[i] for o in out]) for i in range(3))  # type: ignore[return-value]

    @property
    def has_pose(self) -> bool:
        """True if a Cartesian reference is available."""
        return self.T_ref is not None

    def pose_at(self, t: float) -> pin.SE3:
        """Reference pose ``T_base_tool0`` at time t (exact, like :meth:`at`)."""
        return pin.SE3(self._pose(t)[0])

    def velocity_at(self, t: float) -> np.ndarray:
        """Reference tool0 velocity ``[v; w]`` in base axes at t [m/s, rad/s], (6,)."""
        return self._pose(t)[1]

    def _pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if self.T_ref is None or self.V_ref is None:
            raise InvalidParameter(f"this {self.kind!r} trajectory has no Cartesian reference")
        tt = self._check_time(t)
        j = self._grid_index(tt)
        if j is not None:
            return self.T_ref[j].copy(), self.V_ref[j].copy()
        if self.pose_evaluator is None:
            raise InvalidParameter(f"this {self.kind!r} trajectory has Cartesian samples only; t = {t!r} s is off grid")
        return self.pose_evaluator(tt)

    def with_samples(self, qd: npt.ArrayLike, qdd: npt.ArrayLike, kind: str) -> Trajectory:
        """A copy with other velocity and acceleration samples (e.g. numerical
        ones); its evaluator is dropped, so it is exact on the grid only."""
        return replace(self, qd=np.asarray(qd), qdd=np.asarray(qdd), kind=kind, evaluator=None, batch_evaluator=None)
