"""Bounded parameter projection for the adaptation law (box bounds).

The adaptation law ``p_dot = u`` is replaced by its projection (Ioannou & Sun,
"Robust Adaptive Control", sec. 4.11; Slotine & Li, sec. 8.7)::

    p_dot_i = 0      if p_i >= upper_i and u_i > 0, or p_i <= lower_i and u_i < 0
    p_dot_i = u_i    otherwise

i.e. the component of the update that points out of an active bound is
removed; the estimate never leaves the box ``[lower, upper]`` in continuous
time. A fixed-step integrator may still carry a stage or a step across a
bound that becomes active *inside* the step; :func:`limit_increment` then
stops that coordinate of the increment at the bound, which is exactly what
the projected ODE does once the bound becomes active (the coordinate stays
on it). This is not clipping after the fact: the integrated law itself is
projected, and nothing outside the box is ever stored or used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidParameter

__all__ = ["Bounds", "project_update", "limit_increment"]


@dataclass(frozen=True)
class Bounds:
    """A box ``lower <= p <= upper``.

    Attributes:
        lower: Lower bounds, shape (n,).
        upper: Upper bounds, shape (n,); ``lower < upper`` elementwise.
        names: Parameter names (for messages).
    """

    lower: np.ndarray
    upper: np.ndarray
    names: tuple[str, ...] = ()

    @classmethod
    def create(cls, lower: npt.ArrayLike, upper: npt.ArrayLike, names: tuple[str, ...] | list[str] = ()) -> Bounds:
        """Check and build; InvalidParameter if shapes differ, values are NaN or a bound is inverted."""
        lo = np.array(lower, dtype=float).reshape(-1)
        hi = np.array(upper, dtype=float).reshape(-1)
        nm = tuple(names) or tuple(f"p{i}" for i in range(lo.size))
        if lo.shape != hi.shape or len(nm) != lo.size:
            raise InvalidParameter(f"bounds must have matching sizes, got {lo.size} lower, {hi.size} upper, "
                                   f"{len(nm)} names")
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            raise InvalidParameter("bounds must not be NaN")
        bad = np.flatnonzero(~(lo < hi))
        if bad.size:
            i = int(bad[0])
            raise InvalidParameter(f"bounds of {nm[i]} are inverted or empty: expected lower < upper, "
                                   f"got [{lo[i]:g}, {hi[i]:g}]")
        lo.setflags(write=False)
        hi.setflags(write=False)
        return cls(lo, hi, nm)

    def contains(self, p: npt.ArrayLike) -> bool:
        """True if every p_i lies in [lower_i, upper_i]."""
        a = np.asarray(p, dtype=float)
        return bool(np.all(a >= self.lower) and np.all(a <= self.upper))

    def check_inside(self, p: npt.ArrayLike, what: str = "initial estimate") -> None:
        """InvalidParameter naming the first coordinate of p outside the box."""
        a = np.asarray(p, dtype=float)
        if a.shape != self.lower.shape or not np.all(np.isfinite(a)):
            raise InvalidParameter(f"{what} must be {self.lower.size} finite values, got {a.tolist()}")
        out = np.flatnonzero((a < self.lower) | (a > self.upper))
        if out.size:
            i = int(out[0])
            raise InvalidParameter(f"{what} {self.names[i]} = {a[i]:g} lies outside its bounds "
                                   f"[{self.lower[i]:g}, {self.upper[i]:g}]")


def project_update(p: np.ndarray, u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The update u with the components pointing out of active bounds removed.

    Args:
        p: Current estimate, shape (n,).
        u: Unprojected update dp/dt, shape (n,).
        lower, upper: Bounds, shape (n,).

    Returns:
        The projected update (u itself when no bound is active).
    """
    out = ((p >= upper) & (u > 0.0)) | ((p <= lower) & (u < 0.0))
    if out.any():  # method call: cheaper than np.any in this hot path
        return np.where(out, 0.0, u)
    return u


def limit_increment(p: np.ndarray, dp: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """p + dp with each coordinate's increment stopped where it reaches its bound.

    Used for the RK4 stage states and step: a coordinate whose bound becomes
    active within the step moves only up to the bound (the projected ODE then
    holds it there). ``p`` must already lie in the box.
    """
    new = p + dp
    if (new > upper).any() or (new < lower).any():
        new = np.minimum(np.maximum(new, lower), upper)
    return new
