"""Fast evaluation of a robot's dynamics with a replaceable last-link inertia.

The controllers evaluate the estimated model ``tau = D_hat(q) v + H_hat(q, qd)``
and ``D_hat(q)^-1 x`` several times per RK4 step. Both are one Pinocchio
call on preallocated data (RNEA for the first, ABA on a gravity-free copy
with zero velocity for the second), and changing the estimate is one
assignment of the last body's ``pin.Inertia``: no per-joint Python loop.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin


class ModelEvaluator:
    """Two private copies of a robot's Pinocchio model (with and without gravity).

    Args:
        model: The ``pin.Model`` to copy (never mutated).
        last_joint: Index of the body whose inertia ``set_last_inertia`` replaces.
    """

    def __init__(self, model: Any, last_joint: int) -> None:
        self.model = pin.Model(model)
        self.data = self.model.createData()
        self.model0 = pin.Model(model)
        self.model0.gravity.linear = np.zeros(3)
        self.data0 = self.model0.createData()
        self.j = int(last_joint)
        self.zero = np.zeros(self.model.nv)

    def set_last_inertia(self, inertia: pin.Inertia) -> None:
        """Replace the last body's inertia (joint frame) in both copies."""
        self.model.inertias[self.j] = inertia
        self.model0.inertias[self.j] = inertia

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, v: np.ndarray) -> np.ndarray:
        """D(q) v + H(q, qd) [N m] (RNEA, eq. 5.12's computed torque)."""
        return np.array(pin.rnea(self.model, self.data, q, qd, v))

    def solve_mass(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """D(q)^-1 x (ABA with zero velocity and no gravity)."""
        return np.array(pin.aba(self.model0, self.data0, q, self.zero, x))
