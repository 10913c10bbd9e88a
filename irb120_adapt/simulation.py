"""Closed-loop simulation: a controller driving the true robot along a reference (eq. 3.19-3.34).

The state is the flat vector ``x = [q, qd, z]`` where ``z`` is the
controller's integrated state (the integral of the joint error and, for the
adaptive controller, the parameter estimates). Integration is the thesis's
fixed-step RK4 (eq. 3.19-3.26, default h = 0.01 s). At every stage the
controller's stage kernel computes the torque from the stage state, the
plant (the true Robot, payload included) gives the acceleration by ABA, and
the controller's state derivative uses that acceleration (the adaptive law
5.41 needs the actual qdd: in simulation it is exact; a real robot would
need a filtered estimate). Estimates are advanced with the controller's
projected update, evaluated at each stage's estimate clamped to the box (by
the stage kernel), and every step's state is clipped to the box, so no
recorded estimate leaves its bounds (see :mod:`irb120_adapt.control.projection`).

The reference at every stage time is evaluated once before the loop
(``Trajectory.at_many``, vectorized for the 4-3-4 moves), and the Cartesian
record (forward kinematics of q and q_ref) is computed after it. For the
adaptive controller the step is checked twice: before the run (omega h <= 1
for the adaptation loop at the initial estimate along the reference) and
after it (omega h at the estimates the run visited, which speed the loop up;
a warning beyond the controller's ``adaptation_run_factor``, the value in
``SimResult.info``); see :mod:`irb120_adapt.control.adaptive`.

Optionally scipy's ``solve_ivp`` integrates the same right-hand side as a
second, adaptive-step integrator.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pinocchio as pin

from .exceptions import InvalidInput, InvalidParameter, SimulationDiverged, UnknownName

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["Controller", "SimResult", "simulate", "OrderCheck", "rk4_order_check", "INTEGRATORS"]

#: The ``integrator`` names :func:`simulate` accepts: the fixed-step RK4, then scipy's ``solve_ivp`` methods.
INTEGRATORS: tuple[str, ...] = ("rk4", "RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


class Controller(Protocol):
    """What :func:`simulate` needs from a controller (PID and adaptive computed torque)."""

    nv: int

    @property
    def state_size(self) -> int: ...

    def initial_state(self) -> np.ndarray: ...

    def stage_kernel(self, plant_model: Any) -> Any:
        """A :class:`irb120_adapt.control._kernel.StageKernel` (``prepare(R, A)``, ``run(x, c, dx)``)."""

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray] | None: ...

    def estimate(self, z: np.ndarray) -> np.ndarray: ...

    def max_step(self) -> float: ...


@dataclass(frozen=True, eq=False)
class SimResult:
    """Record of a closed-loop simulation, one row per step (N rows).

    Attributes:
        t: Time [s], (N,).
        q, qd, qdd: Plant position [rad], velocity [rad/s], acceleration [rad/s^2], (N, nv).
        q_ref, qd_ref, qdd_ref: Reference, (N, nv).
        e: Joint error q_ref - q [rad], (N, nv).
        ed: Velocity error qd_ref - qd [rad/s], (N, nv).
        p: Tool position (FK of q) in the base frame [m], (N, 3).
        p_ref: Tool position of the reference (FK of q_ref) [m], (N, 3).
        cartesian_error: |p_ref - p| [m], (N,).
        orientation_error: Angle of R_ref^T R [rad], (N,).
        tau: Applied (saturated) torque [N m], (N, nv).
        tau_cmd: Commanded torque before saturation [N m], (N, nv).
        saturated: Torque at its limit, bool (N, nv).
        integral: Integral of e (controller state) [rad s], (N, nv).
        estimates: Parameter estimates (physical), (N, np); np = 0 for PID.
        estimate_names: Names of the estimates.
        h: Step [s] (the maximum step for solve_ivp).
        integrator: ``"rk4"`` or the solve_ivp method.
        diverged: True if the run stopped early.
        failure_time: Time of the divergence [s], or None.
        message: Why it stopped, or ''.
        info: Free-form parameters of the run (controller, plant, trajectory kind).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    e: np.ndarray
    ed: np.ndarray
    p: np.ndarray
    p_ref: np.ndarray
    cartesian_error: np.ndarray
    orientation_error: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    saturated: np.ndarray
    integral: np.ndarray
    estimates: np.ndarray
    estimate_names: tuple[str, ...]
    h: float
    integrator: str
    diverged: bool = False
    failure_time: float | None = None
    message: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def saturation_fraction(self) -> np.ndarray:
        """Fraction of the steps each joint spent at its torque limit, (nv,)."""
        return self.saturated.mean(axis=0) if len(self) else np.zeros(self.q.shape[1])

    def window(self, t_start: float = -math.inf, t_end: float = math.inf) -> np.ndarray:
        """Boolean mask of the rows with t_start <= t <= t_end."""
        return (self.t >= t_start - 1e-12) & (self.t <= t_end + 1e-12)


def _check_controller(plant: Robot, controller: Any) -> None:
    for name in ("stage_kernel", "state_bounds", "initial_state", "estimate", "max_step"):
        if not callable(getattr(controller, name, None)):
            raise InvalidInput(f"controller must provide {name}(); got {type(controller).__name__}")
    if controller.nv != plant.nv:
        raise InvalidInput(f"controller is for {controller.nv} joints, the plant has {plant.nv}")


def _reference_table(trajectory: Any, times: np.ndarray) -> np.ndarray:
    """(len(times), 3, nv) of (q, qd, qdd) from the trajectory's exact evaluation, in one call.

    ``Trajectory.at_many`` evaluates all times at once where the trajectory
    can (analytic 4-3-4 polynomials, their forth-and-back cycles); any other
    object with ``at(t)`` is evaluated time by time.
    """
    many = getattr(trajectory, "at_many", None)
    if many is not None:
        q, qd, qdd = many(times)
        return np.stack([q, qd, qdd], axis=1)
    out = np.empty((times.size, 3, trajectory.nv))
    for k, tk in enumerate(times):
        q, qd, qdd = trajectory.at(float(tk))
        out[k, 0], out[k, 1], out[k, 2] = q, qd, qdd
    return out


def _steps(t0: float, t_final: float, h: float) -> int:
    """Number of steps h from t0 to t_final; InvalidParameter unless the span is a whole number of steps.

    The tolerance is 1e-9 of a step (relative to the number of steps beyond one), as
    :func:`irb120_adapt.trajectory.joint.sample_times`, so a span such as 30 s / 0.002 s is
    accepted despite rounding, while 0.555 s / 0.01 s (55.5 steps) is not silently cut to 0.55 s.
    """
    steps = (t_final - t0) / h
    n = int(round(steps))
    if n < 1 or abs(steps - n) > 1e-9 * max(1.0, steps):
        raise InvalidParameter(
            f"the simulated span t_final - t0 = {t_final - t0:g} s must be a whole number of steps h = {h:g} s, "
            f"got {steps:.6g} steps (choose t_final = t0 + n h)"
        )
    return n


#: Reference samples at which the adaptation loop's frequency is evaluated before a run (the largest
#: counts). On S3's 30-s reference 41 samples (0.75 s apart) found 97.4 % of the peak over a leg
#: sampled every 2.5 ms; 101 samples find 99.99 %.
STEP_CHECK_SAMPLES = 101
#: Recorded states at which it is evaluated again after the run, with the estimates the run visited.
RUN_CHECK_SAMPLES = 101


def _check_run(controller: Any, rec: _Record, ref: np.ndarray, n: int, h: float) -> dict[str, Any]:
    """The adaptation loop's largest omega h over the run, at the estimates it visited; warns beyond the limit.

    The check before the run sees only the initial estimate, and the loop speeds up as the estimate
    moves (with the thesis's Gamma on S3 3 kg, by up to ~2.45: from ~400 rad/s at the nominal link to
    ~980 rad/s at the estimates the run visits). Here the
    frequency is evaluated like before the run, along the reference (``ref``: (n, 3, nv) at the
    steps), but at each sample's estimate (the plant's own transient accelerations would only add
    spikes of a few steps, which RK4 resolves).
    """
    over = getattr(controller, "max_frequency_over", None)
    if over is None or n < 2:
        return {}
    nv = controller.nv
    idx = np.unique(np.linspace(0, n - 1, RUN_CHECK_SAMPLES).astype(int))
    r = ref[idx]
    w = float(over(r[:, 0], r[:, 1], r[:, 2], rec.X[idx, 3 * nv:]))
    limit = float(getattr(controller, "adaptation_run_factor", 2.0))
    if w * h > limit:
        warnings.warn(
            f"the adaptation loop (eq. 5.41) reached {w:.4g} rad/s during the run, omega h = {w * h:.3g} > "
            f"{limit:g} at h = {h:g} s: RK4 may not resolve it and the estimates may be biased; "
            f"use h <= {limit / w:.3g} s (or a smaller Gamma)", RuntimeWarning, stacklevel=3)
    return {"adaptation_omega_max": w, "adaptation_omega_h": w * h}


def _check_step(controller: Any, trajectory: Any, h: float, t_end: float) -> None:
    if not isinstance(h, (int, float)) or not math.isfinite(h) or h <= 0.0:
        raise InvalidParameter(f"h must be a step > 0 s, got {h!r}")
    h_max = float(controller.max_step())
    if h > h_max:
        raise InvalidParameter(
            f"h = {h:g} s is too large for the gains: RK4 keeps the closed-loop error dynamics stable "
            f"only for h <= {h_max:.4g} s (2.785 / largest |root| of s^3 + kd s^2 + kp s + ki)"
        )
    along = getattr(controller, "max_step_along", None)
    if along is not None:
        span = np.linspace(trajectory.t0, min(t_end, trajectory.tf), STEP_CHECK_SAMPLES)
        h_ad = float(along(_reference_table(trajectory, span)))
        if h > h_ad:
            raise InvalidParameter(
                f"h = {h:g} s is too large for the gains: the adaptation loop (eq. 5.41 with this Gamma) reaches "
                f"{controller.adaptation_step_factor / h_ad:.4g} rad/s along the trajectory, so RK4 needs "
                f"h <= {h_ad:.4g} s to resolve it (omega h <= {controller.adaptation_step_factor:g})"
            )


def simulate(
    plant: Robot,
    controller: Controller,
    trajectory: Any,
    t_final: float | None = None,
    h: float = 0.01,
    *,
    q0: np.ndarray | None = None,
    qd0: np.ndarray | None = None,
    integrator: str = "rk4",
    max_error: float = math.pi,
    max_speed_factor: float = 10.0,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """Simulate ``controller`` driving ``plant`` along ``trajectory`` (eq. 3.19-3.34).

    The state is the flat vector ``x = [q, qd, z]`` (z: integral of e, then
    the estimates); every RK4 stage calls the controller's stage kernel
    (controller torque, plant ABA, ``dx/dt``; see :mod:`irb120_adapt.control._kernel`).
    The kernel evaluates each stage at its estimate clamped to the box, and each
    step's state is clipped to the box (the projected ODE, see
    :mod:`irb120_adapt.control.projection`).

    Args:
        plant: The true robot (with its payload); its dynamics are computed by ABA.
        controller: A :class:`~irb120_adapt.control.PIDComputedTorque` or
            :class:`~irb120_adapt.control.AdaptiveComputedTorque` (built on its own model).
        trajectory: A Trajectory (``.t0``, ``.tf``, ``.nv``, exact ``.at(t)``).
        t_final: End time [s], default ``trajectory.tf``; must not exceed it, and
            ``t_final - t0`` must be a whole number of steps h (to 1e-9 of a step).
        h: Fixed RK4 step [s] (eq. 3.19; thesis 0.01 s), in (0, controller.max_step()].
        q0, qd0: Initial plant state, default the reference at t0.
        integrator: ``"rk4"`` (fixed step) or a ``scipy.integrate.solve_ivp``
            method (``"RK45"``, ``"DOP853"``, ...: :data:`INTEGRATORS`), then recorded every h.
        max_error: A joint error beyond this [rad] counts as runaway; > 0 (``inf``: never).
        max_speed_factor: A speed beyond this times the velocity limit counts as runaway; > 0 (``inf``: never).
        rtol, atol: solve_ivp tolerances.
        progress: Called with the fraction done (0..1) about every 5 %.

    Returns:
        The SimResult.

    Raises:
        InvalidParameter: h <= 0, h too large for the gains, t_final beyond the trajectory or not a
            whole number of steps after t0, max_error or max_speed_factor not > 0.
        UnknownName: ``integrator`` not in :data:`INTEGRATORS`.
        SimulationDiverged: Non-finite or runaway state; ``.partial`` holds the
            SimResult up to the failure and ``.time`` its time.
    """
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise UnknownName("integrator", integrator, INTEGRATORS)
    for name, value, unit in (("max_error", max_error, "rad"), ("max_speed_factor", max_speed_factor, "")):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0.0:
            raise InvalidParameter(f"{name} must be > 0{' ' + unit if unit else ''} (inf: no limit), got {value!r}")
    _check_controller(plant, controller)
    if trajectory.nv != plant.nv:
        raise InvalidInput(f"trajectory has {trajectory.nv} joints, the plant has {plant.nv}")
    t0 = float(trajectory.t0)
    tf = float(trajectory.tf) if t_final is None else float(t_final)
    if not math.isfinite(tf) or tf <= t0:
        raise InvalidParameter(f"t_final must be > t0 = {t0:g} s, got {t_final!r}")
    if tf > trajectory.tf + 1e-9:
        raise InvalidParameter(
            f"the trajectory is shorter than the requested time: it ends at {trajectory.tf:g} s, "
            f"t_final = {tf:g} s"
        )
    _check_step(controller, trajectory, h, tf)
    n = _steps(t0, tf, h)
    times = t0 + h * np.arange(n + 1)
    times[-1] = tf  # t0 + n h up to rounding (checked by _steps)
    nv = plant.nv
    z0 = np.asarray(controller.initial_state(), dtype=float)
    size = 2 * nv + z0.size
    if integrator == "rk4":
        stage_t = np.empty(2 * n + 1)
        stage_t[0::2] = times
        stage_t[1::2] = times[:-1] + 0.5 * h
        ref = _reference_table(trajectory, np.minimum(stage_t, trajectory.tf))
    else:
        ref = _reference_table(trajectory, times)
    R = np.zeros((ref.shape[0], size))  # reference rows [q_d, qd_d, 0, ...] of the stage kernel
    R[:, :nv], R[:, nv:2 * nv] = ref[:, 0], ref[:, 1]
    A = np.ascontiguousarray(ref[:, 2])
    kernel = controller.stage_kernel(plant.model)
    C = kernel.prepare(R, A)  # the kernel's per-stage reference rows, one batch product
    qa = ref[0, 0].copy() if q0 is None else np.asarray(q0, dtype=float).copy()
    va = ref[0, 1].copy() if qd0 is None else np.asarray(qd0, dtype=float).copy()
    if qa.shape != (nv,) or va.shape != (nv,) or not (np.all(np.isfinite(qa)) and np.all(np.isfinite(va))):
        raise InvalidInput(f"q0 and qd0 must be finite vectors of length {nv}")
    x = np.concatenate([qa, va, z0])
    vmax = np.where(np.isfinite(plant.v_max) & (plant.v_max > 0), plant.v_max, 100.0) * max_speed_factor
    zb = controller.state_bounds()
    bounded = zb is not None
    lo = np.concatenate([np.full(2 * nv, -np.inf), zb[0] if zb is not None else np.full(z0.size, -np.inf)])
    hi = np.concatenate([np.full(2 * nv, np.inf), zb[1] if zb is not None else np.full(z0.size, np.inf)])
    rec = _Record(n + 1, size, nv)
    # Runaway test |x - [q_ref, 0, ...]| * scale <= 1: |e| <= max_error, |qd| <= vmax; the zero
    # scale of z still turns a NaN or inf there into NaN, which fails the test.
    scale = np.concatenate([np.full(nv, 1.0 / max_error), 1.0 / vmax, np.zeros(z0.size)])
    RZ = np.zeros_like(R)
    RZ[:, :nv] = R[:, :nv]
    stride = 2 if integrator == "rk4" else 1

    def stop(k: int, xk: np.ndarray, why: str = "") -> None:
        if not why:
            q, qd = xk[:nv], xk[nv:2 * nv]
            e = np.abs(R[stride * k, :nv] - q)
            if not np.all(np.isfinite(xk)):
                why = "non-finite state"
            elif e.max() > max_error:
                i = int(np.argmax(e))
                why = f"runaway: joint {i} error {e[i]:.3g} rad > {max_error:.3g} rad"
            else:
                i = int(np.argmax(np.abs(qd) / vmax))
                why = f"runaway: joint {i} speed {abs(qd[i]):.3g} rad/s > {vmax[i]:.3g} rad/s"
        partial = rec.result(k, ref[::stride], times, plant, controller, h, integrator, True, why, trajectory)
        raise SimulationDiverged(f"simulation diverged at t = {times[k]:.4g} s: {why}", float(times[k]), partial)

    if integrator == "rk4":
        _rk4(kernel.run, x, C, RZ, n, h, lo, hi, bounded, rec, scale, stop, progress)
    else:
        _solve_ivp(kernel, trajectory, times, x, C, RZ, rec, scale, stop, integrator, h, rtol, atol, lo, hi,
                   bounded)
    if progress is not None:
        progress(1.0)
    res = rec.result(n + 1, ref[::stride], times, plant, controller, h, integrator, False, "", trajectory)
    res.info.update(_check_run(controller, rec, ref[::stride], n + 1, h))
    return res


def _runaway(x: np.ndarray, rz: np.ndarray, scale: np.ndarray) -> bool:
    """True if |q_ref - q| > max_error or |qd| > vmax for a joint, or x is not finite (NaN fails the test).

    ``rz = [q_ref, 0, ...]``; ``scale = [1 / max_error, 1 / vmax, 0, ...]``.
    """
    return not (abs(x - rz) * scale).max() <= 1.0


#: Steps between two runaway tests of the RK4 loop; a test covers every step since the last one (vectorized),
#: so the first runaway step is found exactly, at most this many steps later.
RUNAWAY_BLOCK = 16


def _first_runaway(X: np.ndarray, RZ: np.ndarray, scale: np.ndarray, a: int, b: int) -> int | None:
    """First k in [a, b) whose state X[k] fails :func:`_runaway` against RZ[k], or None."""
    bad = ~((abs(X[a:b] - RZ[a:b]) * scale).max(axis=1) <= 1.0)
    return a + int(np.argmax(bad)) if bad.any() else None


def _rk4(run: Any, x: np.ndarray, C: np.ndarray, RZ: np.ndarray, n: int, h: float, lo: np.ndarray,
         hi: np.ndarray, bounded: bool, rec: _Record, scale: np.ndarray, stop: Callable[..., None],
         progress: Callable[[float], None] | None) -> None:
    """Fixed-step RK4 (eq. 3.19-3.26) on the flat state.

    ``run(x, C[i], dx)`` is the stage kernel; it keeps the estimates of a stage
    state inside their box itself (on Python floats), so stage states are not
    clipped here, and every step's state is. The runaway test runs on blocks of
    :data:`RUNAWAY_BLOCK` recorded steps and stops at the first failing one.
    """
    K = np.empty((4, x.size))
    k1, k2, k3, k4 = K
    w = (h / 6.0) * np.array([1.0, 2.0, 2.0, 1.0])
    hh = 0.5 * h
    X, DX, TAU, TAUC = rec.X, rec.DX, rec.tau, rec.tau_cmd
    RZs = RZ[::2]  # the step rows
    every = max(n // 20, 1)
    start, check = 0, min(RUNAWAY_BLOCK - 1, n)
    with np.errstate(all="ignore"):  # a runaway is reported by the test below, not by numpy warnings
        for k in range(n + 1):
            i = 2 * k
            X[k] = x
            if k == check:
                bad = _first_runaway(X, RZs, scale, start, k + 1)
                if bad is not None:
                    stop(bad, X[bad].copy())
                start, check = k + 1, min(k + RUNAWAY_BLOCK, n)
            TAU[k], TAUC[k] = run(x, C[i], k1)
            DX[k] = k1
            if k == n:
                break
            c = C[i + 1]
            run(x + hh * k1, c, k2)
            run(x + hh * k2, c, k3)
            run(x + h * k3, C[i + 2], k4)
            x = x + w.dot(K)
            if bounded:
                np.minimum(np.maximum(x, lo, out=x), hi, out=x)
            if progress is not None and k % every == 0:
                progress(k / n)


def _solve_ivp(kernel: Any, trajectory: Any, times: np.ndarray, x0: np.ndarray, C: np.ndarray, RZ: np.ndarray,
               rec: _Record, scale: np.ndarray, stop: Callable[..., None], method: str,
               h: float, rtol: float, atol: float, lo: np.ndarray, hi: np.ndarray, bounded: bool) -> None:
    from scipy.integrate import solve_ivp

    nv = trajectory.nv
    r = np.zeros(x0.size)
    dx = np.empty(x0.size)

    def f(t: float, x: np.ndarray) -> np.ndarray:
        q, qd, qdd = trajectory.at(min(max(t, trajectory.t0), trajectory.tf))
        r[:nv], r[nv:2 * nv] = q, qd
        xx = np.minimum(np.maximum(x, lo), hi) if bounded else x
        kernel(xx, r, qdd, dx)
        return dx.copy()

    sol = solve_ivp(f, (times[0], times[-1]), x0, method=method, t_eval=times, rtol=rtol, atol=atol, max_step=h)
    for k in range(sol.y.shape[1]):
        x = sol.y[:, k].copy()
        if bounded:  # a tolerance-controlled step may graze a bound: keep the record inside it
            np.minimum(np.maximum(x, lo, out=x), hi, out=x)
        if _runaway(x, RZ[k], scale):
            stop(k, x)
        tau, tau_cmd = kernel.run(x, C[k], dx)
        rec.X[k], rec.DX[k], rec.tau[k], rec.tau_cmd[k] = x, dx, tau, tau_cmd
    if sol.y.shape[1] < times.size:
        stop(sol.y.shape[1], sol.y[:, -1], f"solve_ivp stopped: {sol.message}")


class _Record:
    """Preallocated per-step record: the state, its derivative and the torques at stage 1."""

    def __init__(self, n: int, size: int, nv: int) -> None:
        self.X = np.zeros((n, size))
        self.DX = np.zeros((n, size))
        self.tau = np.zeros((n, nv))
        self.tau_cmd = np.zeros((n, nv))

    def result(self, n: int, ref: np.ndarray, times: np.ndarray, plant: Robot, controller: Any, h: float,
               integrator: str, diverged: bool, message: str, trajectory: Any) -> SimResult:
        nv = self.tau.shape[1]
        X, DX = self.X[:n], self.DX[:n]
        q, qd = X[:, :nv].copy(), X[:, nv:2 * nv].copy()
        q_ref, qd_ref, qdd_ref = ref[:n, 0].copy(), ref[:n, 1].copy(), ref[:n, 2].copy()
        p, p_ref, ang = _cartesian(plant, q, q_ref)
        tau, tau_cmd = self.tau[:n].copy(), self.tau_cmd[:n].copy()
        names = tuple(getattr(controller, "estimate_names", ()))
        info = {"controller": type(controller).__name__, "plant": plant.name,
                "plant_payload_mass": 0.0 if plant.payload is None else float(plant.payload.mass),
                "trajectory": getattr(trajectory, "kind", type(trajectory).__name__)}
        return SimResult(
            t=times[:n].copy(), q=q, qd=qd, qdd=DX[:, nv:2 * nv].copy(), q_ref=q_ref, qd_ref=qd_ref,
            qdd_ref=qdd_ref, e=q_ref - q, ed=qd_ref - qd, p=p, p_ref=p_ref,
            cartesian_error=np.linalg.norm(p_ref - p, axis=1) if n else np.zeros(0), orientation_error=ang,
            tau=tau, tau_cmd=tau_cmd, saturated=tau != tau_cmd, integral=X[:, 2 * nv:3 * nv].copy(),
            estimates=X[:, 3 * nv:].copy(), estimate_names=names, h=float(h), integrator=integrator,
            diverged=diverged, failure_time=float(times[n]) if diverged else None, message=message, info=info,
        )


def _tool_poses(model: Any, data: Any, fid: int, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tool positions (N, 3) and rotations (N, 3, 3) of joint samples Q (FK of the tool frame only)."""
    n = Q.shape[0]
    p, R = np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)
    fk, place = pin.forwardKinematics, pin.updateFramePlacement
    for k in range(n):
        qk = Q[k]
        if math.isfinite(float(qk.sum())):
            fk(model, data, qk)
            T = place(model, data, fid)
            p[k], R[k] = T.translation, T.rotation
    return p, R


def _cartesian(robot: Robot, q: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tool positions of q and q_ref and the orientation error angle, by forward kinematics after the run.

    The angle of ``R_ref^T R`` is ``atan2(|vee(Rr - Rr^T)| / 2, (tr Rr - 1) / 2)``, accurate at
    every angle (``arccos`` of the trace loses half the digits near 0), for all samples at once.
    """
    model = robot.model
    data = model.createData()
    fid = robot.tool_frame_id
    p, R = _tool_poses(model, data, fid, q)
    p_ref, R_ref = _tool_poses(model, data, fid, q_ref)
    Rr = np.einsum("nji,njk->nik", R_ref, R)  # R_ref^T R
    s = np.stack([Rr[:, 2, 1] - Rr[:, 1, 2], Rr[:, 0, 2] - Rr[:, 2, 0], Rr[:, 1, 0] - Rr[:, 0, 1]], axis=1)
    ang = np.arctan2(0.5 * np.linalg.norm(s, axis=1), 0.5 * (np.trace(Rr, axis1=1, axis2=2) - 1.0))
    return p, p_ref, ang


@dataclass(frozen=True)
class OrderCheck:
    """Step-halving check of the RK4 integration.

    Attributes:
        steps: The steps h, h/2, h/4 [s].
        differences: Max |q_h - q_{h/2}| and |q_{h/2} - q_{h/4}| over the common times [rad].
        observed_order: log2 of their ratio (4 for RK4 on a smooth problem).
    """

    steps: tuple[float, float, float]
    differences: tuple[float, float]
    observed_order: float


def rk4_order_check(plant: Robot, make_controller: Callable[[], Controller], trajectory: Any,
                    t_final: float, h: float = 0.01) -> OrderCheck:
    """Run with h, h/2 and h/4 and measure the observed convergence order.

    Halving h should divide the global error by 2^4 = 16 on a smooth
    problem; torque saturation or an active bound (non-smooth right-hand
    sides) lowers the observed order.

    Args:
        plant: The true robot.
        make_controller: Builds a fresh controller (each run starts from its initial state).
        trajectory: The reference.
        t_final: End time [s] (a multiple of h).
        h: Coarsest step [s].
    """
    runs = [simulate(plant, make_controller(), trajectory, t_final, hh) for hh in (h, h / 2, h / 4)]
    common = runs[0].t
    qs = []
    for r in runs:
        idx = np.searchsorted(r.t, common - 1e-12)
        qs.append(np.hstack([r.q[idx], r.estimates[idx]]) if r.estimates.size else r.q[idx])
    d1 = float(np.abs(qs[0] - qs[1]).max())
    d2 = float(np.abs(qs[1] - qs[2]).max())
    order = math.log2(d1 / d2) if d2 > 0 and d1 > 0 else float("nan")
    return OrderCheck((h, h / 2, h / 4), (d1, d2), order)
