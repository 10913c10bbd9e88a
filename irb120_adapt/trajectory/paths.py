"""Constant-speed space curves for Cartesian trajectories (eq. 4.36, 4.57-4.65).

A path is a curve ``r(t)`` in the robot base frame [m] with constant
``ds/dt = 1/c`` (eq. 4.42), so that eq. 4.43's path parameter applies:

- :class:`LinePath`, eq. 4.57-4.61: ``r(t) = r0 + u t``, ``0 <= t <= 1``,
  ``c = 1/|u|``;
- :class:`HelixPath`, eq. 4.62-4.65: ``r(t) = (a cos t, a sin t, b t)`` in a
  helix frame placed anywhere in the base frame, ``c = 1/sqrt(a^2 + b^2)``.

Each gives the point and its first and second derivatives with respect to
the curve parameter, vectorised over t.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .._validation import as_se3, as_vector
from .._validation import frozen_array as _frozen
from ..exceptions import InvalidParameter

__all__ = ["ParametricPath", "LinePath", "HelixPath"]


@runtime_checkable
class ParametricPath(Protocol):
    """A curve with constant ``ds/dt`` (eq. 4.42), in the robot base frame."""

    @property
    def c(self) -> float:
        """Eq. 4.42, ``1 / (ds/dt)``."""
        ...

    @property
    def t_i(self) -> float:
        """Curve parameter at the start."""
        ...

    @property
    def t_f(self) -> float:
        """Curve parameter at the end."""
        ...

    @property
    def length(self) -> float:
        """Arc length [m]."""
        ...

    def point(self, t: npt.ArrayLike) -> np.ndarray:
        """r(t) [m], shape (3,) or (M, 3)."""
        ...

    def d1(self, t: npt.ArrayLike) -> np.ndarray:
        """dr/dt, shape as :meth:`point`."""
        ...

    def d2(self, t: npt.ArrayLike) -> np.ndarray:
        """d^2 r/dt^2, shape as :meth:`point`."""
        ...


@dataclass(frozen=True, eq=False)
class LinePath:
    """Eq. 4.57-4.61: the segment from ``p0`` to ``pf`` [m], ``r(t) = p0 + u t``, t in [0, 1].

    Attributes:
        p0: Start point in the base frame [m], (3,).
        pf: End point in the base frame [m], (3,).
    """

    p0: np.ndarray
    pf: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "p0", _frozen(as_vector(self.p0, 3, "line start point")))
        object.__setattr__(self, "pf", _frozen(as_vector(self.pf, 3, "line end point")))
        if self.length < 1e-9:
            raise InvalidParameter(f"line end points must differ (length > 1e-9 m), got length {self.length:.3g} m")

    @property
    def u(self) -> np.ndarray:
        """Eq. 4.58, ``u = pf - p0`` [m]."""
        return self.pf - self.p0

    @property
    def c(self) -> float:
        """Eq. 4.61, ``c = 1/|u|`` [1/m]."""
        return 1.0 / self.length

    @property
    def t_i(self) -> float:
        return 0.0

    @property
    def t_f(self) -> float:
        return 1.0

    @property
    def length(self) -> float:
        """|u| [m] (eq. 4.59 at t = 1)."""
        return float(np.linalg.norm(self.pf - self.p0))

    def point(self, t: npt.ArrayLike) -> np.ndarray:
        ta = np.asarray(t, dtype=float)
        return self.p0 + ta[..., None] * self.u

    def d1(self, t: npt.ArrayLike) -> np.ndarray:
        ta = np.asarray(t, dtype=float)
        return np.broadcast_to(self.u, (*ta.shape, 3)).copy()

    def d2(self, t: npt.ArrayLike) -> np.ndarray:
        ta = np.asarray(t, dtype=float)
        return np.zeros((*ta.shape, 3))


@dataclass(frozen=True, eq=False)
class HelixPath:
    """Eq. 4.62-4.65: ``r(t) = a cos t i + a sin t j + b t k`` in a helix frame.

    Attributes:
        radius: a [m], > 0.
        pitch: b [m/rad] (rise per radian; the lead per turn is ``2 pi b``).
        t_start: Start angle t_i [rad].
        t_end: End angle t_f [rad], ``> t_start``.
        T_base_helix: Pose of the helix frame (axis along its z, angle 0 on
            its x) in the robot base frame, ``pin.SE3`` or (4, 4).
    """

    radius: float
    pitch: float
    t_start: float
    t_end: float
    T_base_helix: pin.SE3 = field(default_factory=pin.SE3.Identity)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.radius) and self.radius > 0.0):
            raise InvalidParameter(f"helix radius a must be finite and > 0 m, got {self.radius!r}")
        if not np.isfinite(self.pitch):
            raise InvalidParameter(f"helix pitch b must be finite [m/rad], got {self.pitch!r}")
        if not (np.isfinite(self.t_start) and np.isfinite(self.t_end) and self.t_end > self.t_start):
            raise InvalidParameter(
                f"helix angles must be finite with t_end > t_start [rad], got t_start={self.t_start!r}, "
                f"t_end={self.t_end!r}"
            )
        object.__setattr__(self, "T_base_helix", as_se3(self.T_base_helix, "T_base_helix"))

    @property
    def c(self) -> float:
        """Eq. 4.65, ``c = 1/sqrt(a^2 + b^2)`` [rad/m]."""
        return 1.0 / float(np.hypot(self.radius, self.pitch))

    @property
    def t_i(self) -> float:
        return float(self.t_start)

    @property
    def t_f(self) -> float:
        return float(self.t_end)

    @property
    def length(self) -> float:
        """Eq. 4.63 at t_f [m]."""
        return float(np.hypot(self.radius, self.pitch) * (self.t_end - self.t_start))

    @property
    def axis(self) -> np.ndarray:
        """Helix axis direction in the base frame, (3,)."""
        return np.array(self.T_base_helix.rotation[:, 2])

    @property
    def center(self) -> np.ndarray:
        """Helix frame origin in the base frame [m], (3,)."""
        return np.array(self.T_base_helix.translation)

    def _to_base(self, local: np.ndarray, translate: bool) -> np.ndarray:
        out = local @ self.T_base_helix.rotation.T
        return out + self.T_base_helix.translation if translate else out

    def point(self, t: npt.ArrayLike) -> np.ndarray:
        ta = np.asarray(t, dtype=float)
        a, b = self.radius, self.pitch
        local = np.stack([a * np.cos(ta), a * np.sin(ta), b * ta], axis=-1)
        return self._to_base(local, True)

    def d1(self, t: npt.ArrayLike) -> np.ndarray:
        ta = np.asarray(t, dtype=float)
        a, b = self.radius, self.pitch
        local = np.stack([-a * np.sin(ta), a * np.cos(ta), np.full_like(ta, b)], axis=-1)
        return self._to_base(local, False)

    def d2(self, t: npt.ArrayLike) -> np.ndarray:
        ta = np.asarray(t, dtype=float)
        a = self.radius
        local = np.stack([-a * np.cos(ta), -a * np.sin(ta), np.zeros_like(ta)], axis=-1)
        return self._to_base(local, False)
