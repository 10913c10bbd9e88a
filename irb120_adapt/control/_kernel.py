"""Fast closed-loop right-hand sides for the RK4 simulator (one call per RK4 stage).

The controllers' public :meth:`evaluate` / :meth:`derivative` pair is the
readable reference implementation. The simulator instead calls a *stage
kernel* built by :meth:`~.pid.PIDComputedTorque.stage_kernel`: one function
that, for the flat state ``x = [q, qd, int e, P_hat]`` and a reference row,
computes the controller torque, the plant acceleration and ``dx/dt`` into a
preallocated array with as few Python-level numpy and Pinocchio calls as
possible (tests/test_control.py checks it against the reference implementation):

- the reference is prepared once per run (:meth:`StageKernel.prepare`, one
  batch product over all stage times): a row ``c = [qdd_d + Kp q_d + Kd qd_d,
  q_d, qd_d + Psi q_d]``, so that ``c - K x = [qdd_d + Kd ed + Kp e + Ki int e,
  e, e1]`` (eq. 5.12's bracket, the error and eq. 5.31's ``e1 = ed + Psi e``)
  is one matrix product and one subtraction per stage;
- the control law (eq. 5.12 / 5.20) ``tau = D_hat u + H_hat`` is one
  ``pin.rnea`` on a private model copy whose last inertia holds the estimate
  (written once per stage from the parameter set's constant affine map
  ``pi = G theta + b``, :attr:`~irb120_adapt.regressor.ParameterSet.joint_map`);
- saturation and anti-windup are :func:`._saturation.saturate` (on six Python floats), the rule
  the reference implementation uses too;
- ``D_hat^-1 e1`` (eq. 5.41) is ``pin.crba`` and Pinocchio's sparse Cholesky on
  the same copy (faster than ``pin.computeMinverse`` and than ABA, and exact);
- ``W_theta^T D_hat^-1 e1`` needs the last body's regressor at the *plant's*
  acceleration. When the plant has the controller's kinematics (same tree,
  placements and gravity: it differs only in its inertias, as with a payload),
  the plant's ``pin.aba`` has already computed that body's velocity and
  acceleration, so ``W_theta^T y = G^T Y_b^T (J y)``
  (:meth:`~irb120_adapt.regressor.ParameterSet._contracted_regressor`) costs the
  body regressor on the plant's data and the body Jacobian
  (``pin.getJointJacobian`` after the world-convention CRBA). Otherwise it is
  the last joint's ten columns of ``pin.computeJointTorqueRegressor``;
- the map ``dtheta/dP`` (``thesis5``), Gamma, the projection of the update
  (:mod:`.projection`) and keeping the stage's estimate in its box work on
  Python floats, so the simulator does not clip stage states.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..regressor import _inertia_from_parameters
from ._saturation import saturate

if TYPE_CHECKING:
    from .adaptive import AdaptiveComputedTorque
    from .pid import PIDComputedTorque

_Run = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
_Prepare = Callable[[np.ndarray, np.ndarray], np.ndarray]


class StageKernel:
    """A controller's stage kernel: ``kernel(x, r, a, dx) -> (tau, tau_cmd)``, writing dx/dt into ``dx``.

    ``r = [q_d, qd_d, ...]`` (the first ``2 nv`` entries are read) and ``a = qdd_d``.
    The simulator uses the two halves: ``C = prepare(R, A)`` once per run for
    every stage's reference rows R (M, >= 2 nv) and accelerations A (M, nv),
    then ``run(x, C[i], dx)`` per stage.
    """

    __slots__ = ("prepare", "run")

    def __init__(self, prepare: _Prepare, run: _Run) -> None:
        self.prepare = prepare
        self.run = run

    def __call__(self, x: np.ndarray, r: np.ndarray, a: np.ndarray, dx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.prepare(np.asarray(r, dtype=float)[None, :], np.asarray(a, dtype=float)[None, :])[0]
        return self.run(x, c, dx)


def _prepare_and_gains(ctrl: PIDComputedTorque, size: int, psi: np.ndarray | None) -> tuple[_Prepare, np.ndarray]:
    """``prepare`` and the (2 nv or 3 nv, size) K with ``prepare(R, A)[i] - K x = [bracket, e, (e1)]``."""
    nv, g = ctrl.nv, ctrl.gains
    rows = 2 * nv if psi is None else 3 * nv
    K = np.zeros((rows, size))
    idx = np.arange(nv)
    K[idx, idx] = g.kp
    K[idx, nv + idx] = g.kd
    K[idx, 2 * nv + idx] = -g.ki
    K[nv + idx, idx] = 1.0
    if psi is not None:
        K[2 * nv + idx, idx] = psi
        K[2 * nv + idx, nv + idx] = 1.0
    kp, kd = np.array(g.kp), np.array(g.kd)
    ps = None if psi is None else np.array(psi)

    def prepare(R: np.ndarray, A: np.ndarray) -> np.ndarray:
        qr, vr = R[:, :nv], R[:, nv:2 * nv]
        parts = [A + kp * qr + kd * vr, qr]
        if ps is not None:
            parts.append(vr + ps * qr)
        return np.ascontiguousarray(np.hstack(parts))

    return prepare, K


def _saturation(ctrl: PIDComputedTorque) -> tuple[bool, list[float]]:
    hi = ctrl.tau_max
    return bool(np.isfinite(hi).any()), hi.tolist()


def pid_kernel(ctrl: PIDComputedTorque, plant_model: Any) -> StageKernel:
    """Stage kernel of the PID computed torque (eq. 5.12) driving ``plant_model``."""
    nv = ctrl.nv
    size = 2 * nv + ctrl.state_size
    cm = pin.Model(ctrl.robot.model)
    cd = cm.createData()
    pm = pin.Model(plant_model)
    pd = pm.createData()
    prepare, K = _prepare_and_gains(ctrl, size, None)
    saturable, hl = _saturation(ctrl)
    aw = ctrl.anti_windup
    sq, sv, si = slice(0, nv), slice(nv, 2 * nv), slice(2 * nv, 3 * nv)

    def run(x: np.ndarray, c: np.ndarray, dx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = c - K.dot(x)  # [qdd_d + Kd ed + Kp e + Ki int e, e]
        q, qd = x[sq], x[sv]
        tau_cmd = pin.rnea(cm, cd, q, qd, out[sq])
        tau, e = saturate(tau_cmd, out[sv], hl, aw) if saturable else (tau_cmd, out[sv])
        dx[sq] = qd
        dx[sv] = pin.aba(pm, pd, q, qd, tau)
        dx[si] = e
        return tau, tau_cmd

    return StageKernel(prepare, run)


def same_kinematics(a: Any, b: Any) -> bool:
    """True if two ``pin.Model`` share the kinematic tree, joint placements and gravity (inertias may differ)."""
    if (a.njoints, a.nq, a.nv) != (b.njoints, b.nq, b.nv) or list(a.parents) != list(b.parents):
        return False
    if not np.allclose(a.gravity.vector, b.gravity.vector, rtol=0.0, atol=1e-12):
        return False
    for i in range(1, a.njoints):
        if a.joints[i].shortname() != b.joints[i].shortname():
            return False
        if not a.jointPlacements[i].isApprox(b.jointPlacements[i], 1e-12):
            return False
    return True


def adaptive_kernel(ctrl: AdaptiveComputedTorque, plant_model: Any) -> StageKernel:
    """Stage kernel of the adaptive PID computed torque (eq. 5.20, 5.31, 5.41) driving ``plant_model``."""
    nv, par = ctrl.nv, ctrl.params
    npar = par.size
    size = 2 * nv + ctrl.state_size
    j = par.last_joint
    cm = pin.Model(ctrl.robot.model)
    cd = cm.createData()
    pm = pin.Model(plant_model)
    pd = pm.createData()
    fused = same_kinematics(cm, pm)
    ym = pin.Model(ctrl.robot.model)
    yd = ym.createData()
    prepare, K = _prepare_and_gains(ctrl, size, ctrl.psi)
    saturable, hl = _saturation(ctrl)
    aw = ctrl.anti_windup
    G, b = par.joint_map
    Ba = np.ascontiguousarray(np.column_stack([G, b]))  # last body's parameters (joint frame) = Ba @ [theta, 1]
    contract = par._contracted_regressor  # W_theta^T y from the plant's ABA kinematics
    YB = np.zeros((10 * (cm.njoints - 1), npar))  # full regressor -> W_theta (fallback)
    YB[10 * (j - 1): 10 * j] = G
    gam = ctrl.gamma
    gdiag = None if ctrl._gamma_diag is None else ctrl._gamma_diag.tolist()
    plo, phi = ctrl.bounds.lower.tolist(), ctrl.bounds.upper.tolist()
    physical = ctrl.physical  # thesis5: P physical, theta(P) below; full10: P = theta
    rng = range(npar)
    sq, sv, si, sp = slice(0, nv), slice(nv, 2 * nv), slice(2 * nv, 3 * nv), slice(3 * nv, size)
    WORLD, LOCAL = pin.Convention.WORLD, pin.LOCAL
    from_parameters = _inertia_from_parameters  # also m = 0 (Table 5.4's lower bound)
    inertias = cm.inertias

    def run(x: np.ndarray, c: np.ndarray, dx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        P = x[sp].tolist()
        for i in rng:  # the stage state's estimate, kept in its box
            if P[i] < plo[i]:
                P[i] = plo[i]
            elif P[i] > phi[i]:
                P[i] = phi[i]
        if physical:
            m, ixx, iyy, izz, rz = P
            mr2 = m * rz * rz
            th = [m, m * rz, ixx + mr2, iyy + mr2, izz, 1.0]
        else:
            th = [*P, 1.0]
        inertias[j] = from_parameters(Ba.dot(th))
        out = c - K.dot(x)  # [qdd_d + Kd ed + Kp e + Ki int e, e, e1]
        q, qd = x[sq], x[sv]
        tau_cmd = pin.rnea(cm, cd, q, qd, out[sq])
        tau, e = saturate(tau_cmd, out[sv], hl, aw) if saturable else (tau_cmd, out[sv])
        qdd = pin.aba(pm, pd, q, qd, tau)
        dx[sq] = qd
        dx[sv] = qdd
        dx[si] = e
        pin.crba(cm, cd, q, WORLD)  # also fills the joint Jacobians
        pin.cholesky.decompose(cm, cd)
        y = pin.cholesky.solve(cm, cd, out[si])  # D_hat^-1 e1
        if fused:  # W_theta^T y = G^T Y_b(plant's v, a)^T (J y)
            w = contract(pin.getJointJacobian(cm, cd, j, LOCAL).dot(y), pm, pd).tolist()
        else:
            w = y.dot(pin.computeJointTorqueRegressor(ym, yd, q, qd, qdd)).dot(YB).tolist()
        if physical:  # J(P)^T w, J = dtheta/dP (ParameterSet.physical_jacobian)
            s23 = w[2] + w[3]
            g = [w[0] + rz * w[1] + rz * rz * s23, w[2], w[3], w[4], m * w[1] + 2.0 * m * rz * s23]
        else:
            g = w
        u = [gdiag[i] * g[i] for i in rng] if gdiag is not None else gam.dot(g).tolist()
        for i in rng:  # projection (.projection.project_update)
            if (u[i] > 0.0 and P[i] >= phi[i]) or (u[i] < 0.0 and P[i] <= plo[i]):
                u[i] = 0.0
        dx[sp] = u
        return tau, tau_cmd

    return StageKernel(prepare, run)
