"""Fast closed-loop right-hand sides for the RK4 simulator (one call per RK4 stage).

The controllers' public :meth:`evaluate` / :meth:`derivative` pair is the
readable reference implementation. The simulator instead calls a *stage
kernel* built by :meth:`~.pid.PIDComputedTorque.stage_kernel`: one function
that, for the flat state ``x = [q, qd, int e, P_hat]`` and a reference row,
computes the controller torque, the plant acceleration and ``dx/dt`` into a
preallocated array with as few Python-level numpy calls as possible
(tests/test_control.py checks it against the reference implementation):

- ``[e, ed, -int e, ...] = r - x`` is one subtraction (the reference row is
  ``[q_d, qd_d, 0, ...]``), and ``Kp e + Kd ed + Ki int e`` together with
  ``e1 = ed + Psi e`` (eq. 5.31) one matrix product;
- the control law (eq. 5.12 / 5.20) ``tau = D_hat u + H_hat`` is one
  ``pin.rnea`` on a private model copy whose last inertia holds the
  estimate (written once per stage with ``Inertia.FromDynamicParameters``);
- ``D_hat^-1 e1`` (eq. 5.41) is ``pin.crba`` and Pinocchio's sparse
  Cholesky on the same copy;
- the regressor of the last link's parameters is the last joint's ten
  columns of ``pin.computeJointTorqueRegressor`` (computed here rather than
  through :mod:`irb120_adapt.regressor`, whose general API allocates more),
  contracted with ``D_hat^-1 e1`` before the map to P;
- the map ``dtheta/dP`` (``thesis5``), Gamma and the projection of the
  update (:mod:`.projection`) work on five Python floats.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from .adaptive import AdaptiveComputedTorque
    from .pid import PIDComputedTorque

#: A stage kernel: ``(x, r, qdd_d, dx) -> (tau, tau_cmd)``; writes dx/dt into ``dx``.
StageKernel = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def _gain_matrix(ctrl: PIDComputedTorque, size: int, psi: np.ndarray | None) -> np.ndarray:
    """(nv or 2 nv, size) map of ``r - x`` to ``Kp e + Kd ed + Ki int e`` (and ``ed + Psi e``)."""
    nv, g = ctrl.nv, ctrl.gains
    rows = nv if psi is None else 2 * nv
    K = np.zeros((rows, size))
    idx = np.arange(nv)
    K[idx, idx] = g.kp
    K[idx, nv + idx] = g.kd
    K[idx, 2 * nv + idx] = -g.ki  # the row holds -int e
    if psi is not None:
        K[nv + idx, idx] = psi
        K[nv + idx, nv + idx] = 1.0
    return K


def pid_kernel(ctrl: PIDComputedTorque, plant_model: Any) -> StageKernel:
    """Stage kernel of the PID computed torque (eq. 5.12) driving ``plant_model``."""
    nv = ctrl.nv
    size = 2 * nv + ctrl.state_size
    cm = pin.Model(ctrl.robot.model)
    cd = cm.createData()
    pm = pin.Model(plant_model)
    pd = pm.createData()
    K = _gain_matrix(ctrl, size, None)
    hi, lo = ctrl.tau_max, -ctrl.tau_max
    aw = ctrl.anti_windup
    sq, sv, si = slice(0, nv), slice(nv, 2 * nv), slice(2 * nv, 3 * nv)

    def kernel(x: np.ndarray, r: np.ndarray, a: np.ndarray, dx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        E = r - x
        q, qd = x[sq], x[sv]
        tau_cmd = pin.rnea(cm, cd, q, qd, a + K @ E)
        tau = np.minimum(np.maximum(tau_cmd, lo), hi)
        dx[sq] = qd
        dx[sv] = pin.aba(pm, pd, q, qd, tau)
        e = E[sq]
        if aw and (tau != tau_cmd).any():
            e = np.where((tau != tau_cmd) & (e * tau_cmd > 0.0), 0.0, e)
        dx[si] = e
        return tau, tau_cmd

    return kernel


def adaptive_kernel(ctrl: AdaptiveComputedTorque, plant_model: Any) -> StageKernel:
    """Stage kernel of the adaptive PID computed torque (eq. 5.20, 5.31, 5.41) driving ``plant_model``."""
    nv, par = ctrl.nv, ctrl.params
    npar = par.size
    size = 2 * nv + ctrl.state_size
    j = ctrl.robot.last_joint
    cm = pin.Model(ctrl.robot.model)
    cd = cm.createData()
    ym = pin.Model(ctrl.robot.model)
    yd = ym.createData()
    pm = pin.Model(plant_model)
    pd = pm.createData()
    K = _gain_matrix(ctrl, size, ctrl.psi)
    hi, lo = ctrl.tau_max, -ctrl.tau_max
    aw = ctrl.anti_windup
    # dynamic parameters of the last body (joint frame) = Ba @ [theta, 1]
    Ba = np.column_stack([par.B, par.pi_fixed])
    # Y (nv, 10 njoints) -> W_theta: only the last joint's ten columns, mapped by B
    YB = np.zeros((10 * (cm.njoints - 1), npar))
    YB[10 * (j - 1): 10 * j] = par.B
    gam = ctrl.gamma
    gdiag = None if ctrl._gamma_diag is None else ctrl._gamma_diag.tolist()
    plo, phi = ctrl.bounds.lower.tolist(), ctrl.bounds.upper.tolist()
    thesis5 = par.name == "thesis5"
    rng = range(npar)
    sq, sv, si, sp = slice(0, nv), slice(nv, 2 * nv), slice(2 * nv, 3 * nv), slice(3 * nv, size)

    def kernel(x: np.ndarray, r: np.ndarray, a: np.ndarray, dx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        P = x[sp].tolist()
        if thesis5:
            m, ixx, iyy, izz, rz = P
            mr2 = m * rz * rz
            th = [m, m * rz, ixx + mr2, iyy + mr2, izz, 1.0]
        else:
            th = [*P, 1.0]
        cm.inertias[j] = pin.Inertia.FromDynamicParameters(Ba @ th)
        E = r - x
        q, qd = x[sq], x[sv]
        ke = K @ E  # [Kp e + Kd ed + Ki int e, e1]
        tau_cmd = pin.rnea(cm, cd, q, qd, a + ke[sq])
        tau = np.minimum(np.maximum(tau_cmd, lo), hi)
        qdd = pin.aba(pm, pd, q, qd, tau)
        dx[sq] = qd
        dx[sv] = qdd
        e = E[sq]
        if aw and (tau != tau_cmd).any():
            e = np.where((tau != tau_cmd) & (e * tau_cmd > 0.0), 0.0, e)
        dx[si] = e
        pin.crba(cm, cd, q)
        pin.cholesky.decompose(cm, cd)
        y = pin.cholesky.solve(cm, cd, ke[sv])  # D_hat^-1 e1
        w = ((y @ pin.computeJointTorqueRegressor(ym, yd, q, qd, qdd)) @ YB).tolist()  # W_theta^T D_hat^-1 e1
        if thesis5:  # J(P)^T w, J = dtheta/dP (LastLinkParameters.jacobian)
            s23 = w[2] + w[3]
            g = [w[0] + rz * w[1] + rz * rz * s23, w[2], w[3], w[4], m * w[1] + 2.0 * m * rz * s23]
        else:
            g = w
        u = [gdiag[i] * g[i] for i in rng] if gdiag is not None else (gam @ g).tolist()
        for i in rng:  # projection (eq. of .projection.project_update)
            if (u[i] > 0.0 and P[i] >= phi[i]) or (u[i] < 0.0 and P[i] <= plo[i]):
                u[i] = 0.0
        dx[sp] = u
        return tau, tau_cmd

    return kernel
