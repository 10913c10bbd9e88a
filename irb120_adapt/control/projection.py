"""Bounded parameter projection for the adaptation law (box bounds).

The adaptation law ``p_dot = u`` is replaced by its projection (Ioannou & Sun,
"Robust Adaptive Control", sec. 4.11; Slotine & Li, sec. 8.7)::

    p_dot_i = 0      if p_i >= upper_i and u_i > 0, or p_i <= lower_i and u_i < 0
    p_dot_i = u_i    otherwise

i.e. the component of the update that points out of an active bound is
removed; the solution of this projected ODE never leaves the box
``[lower, upper]``. A fixed-step integrator only approximates it, and what the
code does at each level is:

- **Inside an RK4 step** the stage states ``x + c h k`` are formed without any
  clipping, so a stage's estimate may lie outside the box when a bound becomes
  active within the step. The stage kernel (:mod:`._kernel`) clamps *its copy*
  of the stage estimate to the box before using it, and evaluates the
  projected update (:func:`project_update`) at that clamped estimate. The
  stages therefore evaluate the right-hand side ``f(clamp(p))`` of the
  projected ODE continued outside the box by its value on the boundary: an
  extension that agrees with the projected ODE wherever that is defined.
- **After each step** the simulator clips the new step state to the box
  (coordinate-wise, the Euclidean projection onto a box); the discrete
  :meth:`~.adaptive.AdaptiveComputedTorque.advance` does the same with
  :func:`limit_increment`, which is ``clip(p + dp)``.

Why this is consistent: where no bound is active, neither operation changes
anything and RK4 integrates the projected ODE with its order. Where a
coordinate reaches its bound within a step, the exact solution stays on the
bound from then on (its update points outward), and clipping the step's
result puts it there; the error is confined to the steps where a bound
switches, where the right-hand side is discontinuous and no integrator keeps
its order anyway. So this is clipping of the step states, applied after the
projected law has been integrated, not instead of it: every recorded (stored)
estimate lies inside the box, and no estimate outside it is ever used to build
a model, only transient stage states are outside.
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
    """p + dp with each coordinate's increment stopped where it reaches its bound: ``clip(p + dp)``.

    Used by the discrete :meth:`~.adaptive.AdaptiveComputedTorque.advance`: a coordinate whose bound
    becomes active within the step moves only up to the bound (the projected ODE then holds it
    there). The simulator clips its RK4 step states the same way (see the module docstring).
    ``p`` must already lie in the box.
    """
    new = p + dp
    if (new > upper).any() or (new < lower).any():
        new = np.minimum(np.maximum(new, lower), upper)
    return new
