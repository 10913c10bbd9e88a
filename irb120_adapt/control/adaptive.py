"""Adaptive PID computed-torque control (Craig, Hsu & Sastry 1987; thesis eq. 5.20-5.41).

Control law (eq. 5.20), the PID computed torque on the *estimated* model::

    tau = D_hat(q) (qdd_d + Kd ed + Kp e + Ki int e) + H_hat(q, qd)

where the estimated model is the nominal robot whose last link carries the
estimated parameters. Because the dynamics are linear in the last link's
inertial parameters theta (``tau = known(q, qd, qdd) + W(q, qd, qdd) theta``,
exactly, W from Pinocchio's joint-torque regressor), the closed loop obeys
(eq. 5.21-5.30)::

    e'' + Kd e' + Kp e + Ki int e = D_hat^-1 W (theta - theta_hat)

Adaptation law (eq. 5.41), with the filtered error ``e1 = ed + Psi e``
(eq. 5.31; Psi chosen so that ``(s + psi) / (s^2 + kd s + kp)`` is strictly
positive real, which holds iff ``0 < psi < kd``)::

    P_hat' = Gamma W_P^T D_hat^-1 e1,      W_P = dtau/dP = W_theta dtheta/dP

**Parameters adapted.** The estimate is kept in the thesis's physical
coordinates P (``thesis5``: ``[m6, I6xx, I6yy, I6zz, r6z]``, moments about
the centre of mass in D-H frame 6 axes, eq. 5.27), with the thesis's Gamma
(eq. 5.38) unchanged. The thesis builds W_P numerically by evaluating the
dynamics with a parameter at 0 and at 1, exact only where the dynamics are
linear in it (not r6z); here ``W_P = W_theta J(P_hat)`` is exact: theta =
``[m, m r6z, I6xx + m r6z^2, I6yy + m r6z^2, I6zz]`` (moments about the frame 6
origin) and ``J = dtheta/dP`` is analytic. Equivalently the linear
parameters move by ``theta_hat' = J Gamma J^T W_theta^T D_hat^-1 e1``: a
gradient law in theta with the (positive-definite) gain ``J Gamma J^T``.
``full10`` adapts the 10 standard parameters ``[m, m c, I_origin]`` of the last
link (payload-frame axes, about its origin): there theta = P, J = I.

**Bounds.** The update is projected onto a box (Table 5.4 by default,
widened where the exact composite of a thesis payload lies outside: see
:func:`default_bounds`), see :mod:`.projection`.

The acceleration qdd in W is the plant's actual acceleration (exact in
simulation; a real robot would need a filtered estimate).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .. import thesis
from .._validation import as_vector
from ..exceptions import InvalidParameter, UnknownName
from ._kernel import StageKernel, adaptive_kernel
from ._model import ModelEvaluator
from .pid import Evaluation, PIDComputedTorque, PIDGains
from .projection import Bounds, limit_increment, project_update

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["PARAMETER_SETS", "check_spr", "default_bounds", "default_gamma", "LastLinkParameters",
           "AdaptiveComputedTorque", "widened_bounds_note"]

PARAMETER_SETS = ("thesis5", "full10")

_DYN_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def check_spr(psi: np.ndarray, kp: np.ndarray, kd: np.ndarray) -> None:
    """Raise InvalidParameter unless ``(s + psi_i) / (s^2 + kd_i s + kp_i)`` is SPR for every joint.

    ``Re G(jw) = (psi kp + (kd - psi) w^2) / |.|^2`` is positive for all w, and
    ``w^2 Re G(jw)`` stays positive as w grows, iff ``kp, kd > 0`` and ``0 < psi < kd``.
    """
    for i, (s, p, d) in enumerate(zip(psi, kp, kd, strict=True)):
        if not (s > 0.0 and p > 0.0 and s < d):
            raise InvalidParameter(
                f"Psi of joint {i} must make (s + psi)/(s^2 + kd s + kp) strictly positive real: "
                f"expected 0 < psi < kd = {d:g}, got psi = {s:g}"
            )


class LastLinkParameters:
    """A set of inertial parameters of the last link and their maps (private maths made public for tests).

    Attributes:
        name: ``thesis5`` or ``full10``.
        names: Names of the physical parameters P.
        size: len(P).
        B: (10, size) map from theta to the last body's dynamic parameters in
            the joint frame (Pinocchio order m, m c, I about the joint origin).
        pi_fixed: (10,) the part of those parameters outside the set (kept nominal).
    """

    def __init__(self, robot: Robot, name: str = "thesis5") -> None:
        if name not in PARAMETER_SETS:
            raise UnknownName("parameter set", name, PARAMETER_SETS)
        self.name = name
        T = robot.T_last_joint_frame(robot.payload_frame)  # payload frame in the joint frame
        # Exactly linear map of dynamic parameters from the payload frame to the joint frame.
        base = pin.Inertia(1.0, np.zeros(3), np.eye(3)).toDynamicParameters()
        act = np.zeros((10, 10))
        f0 = T.act(pin.Inertia.FromDynamicParameters(base)).toDynamicParameters()
        for i in range(10):
            d = np.zeros(10)
            d[i] = 1e-3
            act[:, i] = (T.act(pin.Inertia.FromDynamicParameters(base + d)).toDynamicParameters() - f0) / 1e-3
        self.act = act
        pi_payload = T.actInv(robot.model.inertias[robot.last_joint]).toDynamicParameters()
        if name == "thesis5":
            self.names: tuple[str, ...] = thesis.THESIS_PARAMETER_NAMES
            A = np.zeros((10, 5))  # theta = [m, m r, Jxx, Jyy, Jzz] -> payload-frame dynamic parameters
            A[0, 0], A[3, 1], A[4, 2], A[6, 3], A[9, 4] = 1.0, 1.0, 1.0, 1.0, 1.0
            fixed = pi_payload.copy()
            fixed[[0, 3, 4, 6, 9]] = 0.0
        else:
            self.names = _DYN_NAMES
            A = np.eye(10)
            fixed = np.zeros(10)
        self.size = len(self.names)
        self.B = act @ A
        self.pi_fixed = act @ fixed
        self._A = A

    def theta(self, P: np.ndarray) -> np.ndarray:
        """Linear parameters theta of the physical P."""
        if self.name == "full10":
            return np.array(P, dtype=float)
        m, ixx, iyy, izz, r = P
        mr2 = m * r * r
        return np.array([m, m * r, ixx + mr2, iyy + mr2, izz])

    def physical(self, theta: np.ndarray) -> np.ndarray:
        """Physical P of the linear theta (thesis5 needs m > 0)."""
        if self.name == "full10":
            return np.array(theta, dtype=float)
        m, mr, jxx, jyy, jzz = theta
        r = mr / m
        return np.array([m, jxx - mr * r, jyy - mr * r, jzz, r])

    def jacobian(self, P: np.ndarray) -> np.ndarray:
        """dtheta/dP at P, (size, size)."""
        if self.name == "full10":
            return np.eye(10)
        m, _, _, _, r = P
        return np.array([
            [1.0, 0.0, 0.0, 0.0, 0.0],
            [r, 0.0, 0.0, 0.0, m],
            [r * r, 1.0, 0.0, 0.0, 2.0 * m * r],
            [r * r, 0.0, 1.0, 0.0, 2.0 * m * r],
            [0.0, 0.0, 0.0, 1.0, 0.0],
        ])

    def dynamic_parameters(self, P: np.ndarray) -> np.ndarray:
        """The last body's 10 dynamic parameters (joint frame) for the physical P."""
        return self.pi_fixed + self.B @ self.theta(P)

    def inertia(self, P: np.ndarray) -> pin.Inertia:
        """The last body's ``pin.Inertia`` (joint frame) for the physical P."""
        return pin.Inertia.FromDynamicParameters(self.dynamic_parameters(P))

    def of_robot(self, robot: Robot) -> np.ndarray:
        """P of a robot's last link (e.g. the exact composite of ``robot.with_payload``)."""
        T = robot.T_last_joint_frame(robot.payload_frame)
        pi = T.actInv(robot.model.inertias[robot.last_joint]).toDynamicParameters()
        return self.physical(np.linalg.lstsq(self._A, pi, rcond=None)[0])


def default_gamma(name: str) -> np.ndarray:
    """Diagonal of Gamma: eq. 5.38 for ``thesis5``; for ``full10`` the same per-unit
    scales (mass 1, first moments 0.01 kg m, moments 0.001 kg m^2)."""
    if name == "thesis5":
        return np.array(thesis.ADAPTIVE_GAINS.gamma)
    if name == "full10":
        return np.array([1.0, 0.01, 0.01, 0.01, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3])
    raise UnknownName("parameter set", name, PARAMETER_SETS)


def _round_up(x: float, digits: int = 2) -> float:
    if x == 0.0:
        return 0.0
    e = math.floor(math.log10(abs(x))) - digits + 1
    return math.ceil(x / 10.0**e) * 10.0**e


#: Floor of the moment lower bounds [kg m^2]: Table 5.4's 0 would let D_hat become singular
#: (D_66 = I6zz on the IRB120) and the adaptation (through D_hat^-1) arbitrarily stiff.
MOMENT_FLOOR = 1e-4

#: Largest omega h accepted for the adaptation loop (omega: :meth:`AdaptiveComputedTorque.adaptation_frequency`
#: at the initial estimate along the reference). RK4 is *stable* on the imaginary axis up to |lambda h| = 2.83,
#: but not *accurate* there: with the thesis's Gamma (omega ~ 330 rad/s at the nominal estimate, ~630 rad/s at
#: the 3 kg composite) h = 0.004 s (omega h ~ 1.3) biased the S3 3 kg mass estimate by +4 %, while h = 0.002 s
#: (omega h ~ 0.7) and h = 0.001 s agree to 0.01 %.
ADAPTATION_STEP_FACTOR = 1.0

#: Safety factor applied to an exact composite value that lies outside Table 5.4.
WIDEN_FACTOR = 1.2


def default_bounds(robot: Robot, name: str = "thesis5") -> Bounds:
    """Default box of the estimates.

    ``thesis5`` on the IRB120: Table 5.4 with the moments' lower bound 0
    floored at :data:`MOMENT_FLOOR` (1e-4 kg m^2, keeps D_hat invertible), widened where the exact composite
    of a thesis payload (Pinocchio inertia addition, digest sec. 6) lies
    outside it: that side moves to ``1.2 x`` the exact value rounded up to
    two significant digits (the 3 kg composite's I6xx = 0.00984 kg m^2 lifts
    the I6xx upper bound from 0.009 to 0.012 kg m^2). Other robots (and
    ``full10``): mass in [0, m_nominal + 6 kg], first moments within
    +-(m_nominal + 6) * 0.3 kg m, moments within +-(I_nominal + 6 * 0.3^2) kg m^2 (diagonal >= 0).
    """
    from ..robot import Payload

    par = LastLinkParameters(robot, name)
    if name == "thesis5":
        lo = np.array([b[0] for b in thesis.PARAMETER_BOUNDS])
        hi = np.array([b[1] for b in thesis.PARAMETER_BOUNDS])
        lo[1:4] = np.maximum(lo[1:4], MOMENT_FLOOR)
        if robot.name == "irb120":
            for pl in thesis.PAYLOADS:
                P = par.of_robot(robot.with_payload(Payload.thesis(pl)))
                for i in range(P.size):
                    if P[i] > hi[i]:
                        hi[i] = _round_up(WIDEN_FACTOR * P[i]) if P[i] > 0 else P[i] / WIDEN_FACTOR
                    if P[i] < lo[i]:
                        lo[i] = -_round_up(-WIDEN_FACTOR * P[i]) if P[i] < 0 else P[i] / WIDEN_FACTOR
        else:
            P0 = par.of_robot(robot)
            lo = np.array([0.0, 0.0, 0.0, 0.0, -0.3])
            hi = np.array([P0[0] + 6.0, max(3 * P0[1], 0.02), max(3 * P0[2], 0.02), max(3 * P0[3], 0.02), 0.3])
        return Bounds.create(lo, hi, par.names)
    P0 = par.of_robot(robot)
    M = P0[0] + 6.0
    first = M * 0.3
    mom = np.abs(P0[4:]) + M * 0.09
    lo = np.concatenate([[0.0], -np.full(3, first), -mom])
    hi = np.concatenate([[M], np.full(3, first), mom])
    lo[[4, 6, 9]] = 0.0
    return Bounds.create(lo, hi, par.names)


def widened_bounds_note(robot: Robot) -> list[str]:
    """Human-readable list of the Table 5.4 bounds that :func:`default_bounds` widened."""
    b = default_bounds(robot, "thesis5")
    notes = []
    for i, (lo, hi) in enumerate(thesis.PARAMETER_BOUNDS):
        if b.lower[i] != lo or b.upper[i] != hi:
            notes.append(f"{b.names[i]}: Table 5.4 [{lo:g}, {hi:g}] -> [{b.lower[i]:g}, {b.upper[i]:g}]")
    return notes


class AdaptiveComputedTorque(PIDComputedTorque):
    """Adaptive PID computed-torque controller (eq. 5.20, 5.31, 5.41) with bounded projection.

    Args:
        model_robot: The nominal robot the controller knows (no payload).
        parameter_set: ``"thesis5"`` (default, eq. 5.27) or ``"full10"``.
        gains: PID gains (default eq. 5.18).
        psi: Filtered-error gain Psi (scalar, vector or diagonal matrix; default 5, ch. 5.4).
        gamma: Adaptation gain, diagonal (vector) or symmetric positive-definite
            matrix over P; default :func:`default_gamma` (eq. 5.38 for thesis5).
        bounds: :class:`~.projection.Bounds` of P; default :func:`default_bounds`.
        initial: Initial estimate P(0); default the nominal robot's last link.
        tau_max, anti_windup: As :class:`~.pid.PIDComputedTorque`.

    Controller state ``z = [int e (nv), P_hat (size)]``.
    """

    def __init__(
        self,
        model_robot: Robot,
        parameter_set: str = "thesis5",
        gains: PIDGains | None = None,
        psi: npt.ArrayLike = thesis.ADAPTIVE_GAINS.psi,
        gamma: npt.ArrayLike | None = None,
        bounds: Bounds | None = None,
        initial: npt.ArrayLike | None = None,
        tau_max: npt.ArrayLike | None = None,
        anti_windup: bool = True,
    ) -> None:
        super().__init__(model_robot, gains, tau_max, anti_windup)
        self.params = LastLinkParameters(model_robot, parameter_set)
        n = self.params.size
        self.estimate_names = self.params.names
        from .pid import _diag

        self.psi = _diag(psi, self.nv, "Psi")
        check_spr(self.psi, self.gains.kp, self.gains.kd)
        G = np.asarray(default_gamma(parameter_set) if gamma is None else gamma, dtype=float)
        if G.ndim <= 1:
            G = np.diag(np.broadcast_to(G, (n,)).astype(float))
        if G.shape != (n, n) or not np.all(np.isfinite(G)) or not np.allclose(G, G.T):
            raise InvalidParameter(f"Gamma must be a symmetric ({n}, {n}) matrix or {n} diagonal values")
        if np.linalg.eigvalsh(G)[0] <= 0.0:
            raise InvalidParameter(f"Gamma must be positive definite, got eigenvalues {np.linalg.eigvalsh(G).tolist()}")
        self.gamma = G
        self._gamma_diag = np.diag(G).copy() if np.count_nonzero(G - np.diag(np.diag(G))) == 0 else None
        self.bounds = bounds if bounds is not None else default_bounds(model_robot, parameter_set)
        if not isinstance(self.bounds, Bounds) or self.bounds.lower.size != n:
            raise InvalidParameter(f"bounds must be a Bounds of {n} parameters ({', '.join(self.params.names)})")
        P0 = self.params.of_robot(model_robot) if initial is None else as_vector(initial, n, "initial estimate")
        self.bounds.check_inside(P0, "initial estimate")
        if parameter_set == "thesis5" and self.bounds.lower[0] < 0.0:
            raise InvalidParameter("thesis5 needs a mass bound >= 0 kg (r6z = m r6z / m)")
        self.initial = np.array(P0)
        self._lo, self._hi = self.bounds.lower, self.bounds.upper
        self._Yslice = slice(10 * (model_robot.last_joint - 1), 10 * model_robot.last_joint)
        self._ydata = pin.Model(model_robot.model).createData()
        self._ymodel = pin.Model(model_robot.model)
        self._z = self.initial_state()
        self.adaptation_step_factor = ADAPTATION_STEP_FACTOR

    @property
    def state_size(self) -> int:
        """Length of z: nv integral states and the estimates."""
        return self.nv + self.params.size

    def initial_state(self) -> np.ndarray:
        """z(0) = [0, P(0)]."""
        if not hasattr(self, "initial"):
            return np.zeros(self.nv)
        return np.concatenate([np.zeros(self.nv), self.initial])

    def estimate(self, z: np.ndarray) -> np.ndarray:
        """The estimate P_hat carried in z."""
        return z[self.nv:]

    def estimated_inertia(self, P: npt.ArrayLike) -> pin.Inertia:
        """Last-link inertia (joint frame) of the estimate P."""
        return self.params.inertia(np.asarray(P, dtype=float))

    def _evaluator(self, P: np.ndarray) -> ModelEvaluator:
        self._ev.set_last_inertia(pin.Inertia.FromDynamicParameters(self.params.dynamic_parameters(P)))
        return self._ev

    def evaluate(self, q: np.ndarray, qd: np.ndarray, z: np.ndarray,
                 q_d: np.ndarray, qd_d: np.ndarray, qdd_d: np.ndarray) -> Evaluation:
        """Torque of eq. 5.20 on the model estimated by z's P_hat."""
        nv = self.nv
        return self._law(self._evaluator(z[nv:]), q, qd, z[:nv], q_d, qd_d, qdd_d)

    def regressor(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """W_theta(q, qd, qdd) of the linear parameters, (nv, size): tau = known + W_theta theta."""
        Y = pin.computeJointTorqueRegressor(self._ymodel, self._ydata, q, qd, qdd)
        return Y[:, self._Yslice] @ self.params.B

    def update_law(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, P: np.ndarray,
                   e: np.ndarray, ed: np.ndarray) -> np.ndarray:
        """Unprojected P_hat' of eq. 5.41: Gamma (W_theta J)^T D_hat^-1 e1, e1 = ed + Psi e."""
        e1 = ed + self.psi * e
        x = self._ev.solve_mass(q, e1)  # D_hat^-1 e1 (the evaluator holds P's model)
        g = self.params.jacobian(P).T @ (self.regressor(q, qd, qdd).T @ x)
        return self._gamma_diag * g if self._gamma_diag is not None else self.gamma @ g

    def derivative(self, ev: Evaluation, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, z: np.ndarray) -> np.ndarray:
        """dz/dt = [integral rate, projected eq. 5.41]; call right after :meth:`evaluate` with the same z."""
        P = z[self.nv:]
        u = self.update_law(q, qd, qdd, P, ev.e, ev.ed)
        return np.concatenate([ev.integral_rate, project_update(P, u, self._lo, self._hi)])

    def excitation_matrix(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                          P: np.ndarray | None = None) -> np.ndarray:
        """``D_hat^-1 W_P Gamma^1/2`` at (q, qd, qdd) and the estimate P (default the initial one), (nv, size).

        Stacked over a run, its singular values say how well the run excites
        each (Gamma-scaled) direction of P through the adaptation law 5.41.
        """
        Pe = self.initial if P is None else np.asarray(P, dtype=float)
        ev = self._evaluator(Pe)
        W = self.regressor(q, qd, qdd) @ self.params.jacobian(Pe)
        X = np.column_stack([ev.solve_mass(q, W[:, k]) for k in range(W.shape[1])])  # D_hat^-1 W_P
        return X @ np.linalg.cholesky(self.gamma)

    def adaptation_frequency(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                             P: np.ndarray | None = None) -> float:
        """Natural frequency of the adaptation loop at (q, qd, qdd) [rad/s].

        Linearizing eq. 5.41 with the error dynamics at high frequency
        (e1 ~ integral of D_hat^-1 W_P dP), the estimate error obeys
        ``dP'' ~ -Gamma W_P^T D_hat^-2 W_P dP``: its frequency is
        ``sqrt(lambda_max(Gamma^1/2 W_P^T D_hat^-2 W_P Gamma^1/2))``.
        """
        A = self.excitation_matrix(q, qd, qdd, P)
        return float(np.sqrt(max(np.linalg.eigvalsh(A.T @ A)[-1], 0.0)))

    def max_step_along(self, reference: np.ndarray) -> float:
        """Largest RK4 step [s] for the PID gains and the adaptation loop along reference samples.

        Args:
            reference: (K, 3, nv) samples of (q_d, qd_d, qdd_d).
        """
        w = max(self.adaptation_frequency(r[0], r[1], r[2]) for r in reference)
        return min(self.max_step(), self.adaptation_step_factor / w if w > 0 else np.inf)

    def stage_kernel(self, plant_model: Any) -> StageKernel:
        """The simulator's fast right-hand side for this controller driving ``plant_model`` (see :mod:`._kernel`)."""
        return adaptive_kernel(self, plant_model)

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Box of z = [int e, P_hat]: the integral is free, P_hat within :attr:`bounds`."""
        inf = np.full(self.nv, np.inf)
        return np.concatenate([-inf, self._lo]), np.concatenate([inf, self._hi])

    def advance(self, z: np.ndarray, dz: np.ndarray) -> np.ndarray:
        """z + dz with the estimate's increment stopped at its bounds (see :mod:`.projection`)."""
        nv = self.nv
        out = z + dz
        out[nv:] = limit_increment(z[nv:], dz[nv:], self._lo, self._hi)
        return out

    def step(self, q: npt.ArrayLike, qd: npt.ArrayLike, q_d: npt.ArrayLike, qd_d: npt.ArrayLike,
             qdd_d: npt.ArrayLike, dt: float, qdd: npt.ArrayLike | None = None) -> np.ndarray:
        """Discrete use: torque now, then advance the integral and the estimate by dt (qdd required)."""
        if qdd is None:
            raise InvalidParameter("the adaptive law (eq. 5.41) needs the measured acceleration qdd")
        n = self.nv
        args = [as_vector(x, n, name) for x, name in ((q, "q"), (qd, "qd"), (q_d, "q_d"), (qd_d, "qd_d"),
                                                       (qdd_d, "qdd_d"), (qdd, "qdd"))]
        if not (np.isfinite(dt) and dt > 0.0):
            raise InvalidParameter(f"dt must be > 0 s, got {dt!r}")
        ev = self.evaluate(args[0], args[1], self._z, *args[2:5])
        self._z = self.advance(self._z, dt * self.derivative(ev, args[0], args[1], args[5], self._z))
        return ev.tau
