"""Pure maths of the trajectories: 4-3-4 polynomials, speed profile, path parameter, line and helix."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import quad

from irb120_adapt.exceptions import InvalidParameter
from irb120_adapt.trajectory import HelixPath, LinePath, PathParameter, SpeedProfile, solve_434
from irb120_adapt.trajectory.polynomial import check_knot_times


@pytest.fixture()
def poly(rng):
    n = 6
    th0, th3 = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
    return solve_434(
        (0.5, 1.3, 3.1, 4.0), th0, th0 + 0.1 * (th3 - th0), th3 - 0.1 * (th3 - th0), th3,
        v0=rng.uniform(-1, 1, n), a0=rng.uniform(-1, 1, n), vf=rng.uniform(-1, 1, n), af=rng.uniform(-1, 1, n),
    ), (th0, th3)  # fmt: skip


def test_434_boundary_conditions(poly):
    p, (th0, th3) = poly
    h, hd, hdd = p.evaluate_segment(0, 0.5)
    np.testing.assert_allclose(h, th0, atol=1e-9)
    h, hd, hdd = p.evaluate_segment(2, 4.0)
    np.testing.assert_allclose(h, th3, atol=1e-9)
    # lift-off and set-down positions (eq. 4.9, 4.17)
    np.testing.assert_allclose(p.evaluate_segment(0, 1.3)[0], th0 + 0.1 * (th3 - th0), atol=1e-9)
    np.testing.assert_allclose(p.evaluate_segment(1, 3.1)[0], th3 - 0.1 * (th3 - th0), atol=1e-9)


def test_434_boundary_velocities_and_accelerations(rng):
    v0, a0, vf, af = rng.uniform(-1, 1, (4, 3))
    p = solve_434((0.0, 1.0, 2.0, 3.0), [0, 1, 2], [0.2, 1.1, 2.5], [0.8, 1.4, 2.9], [1, 2, 3], v0, a0, vf, af)
    _, hd, hdd = p.evaluate_segment(0, 0.0)
    np.testing.assert_allclose(hd, v0, atol=1e-9)
    np.testing.assert_allclose(hdd, a0, atol=1e-9)
    _, hd, hdd = p.evaluate_segment(2, 3.0)
    np.testing.assert_allclose(hd, vf, atol=1e-9)
    np.testing.assert_allclose(hdd, af, atol=1e-9)


@pytest.mark.parametrize("knot,left,right", [(1.3, 0, 1), (3.1, 1, 2)])
def test_434_knot_continuity(poly, knot, left, right):
    p, _ = poly
    for a, b in zip(p.evaluate_segment(left, knot), p.evaluate_segment(right, knot), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-9)


def test_434_derivatives_match_finite_differences(poly):
    p, _ = poly
    t = np.linspace(0.6, 3.9, 37)
    h = 1e-5
    q_p, qd_p, _ = p.evaluate(t + h)
    q_m, qd_m, _ = p.evaluate(t - h)
    _, qd, qdd = p.evaluate(t)
    np.testing.assert_allclose((q_p - q_m) / (2 * h), qd, atol=1e-7)
    np.testing.assert_allclose((qd_p - qd_m) / (2 * h), qdd, atol=1e-6)


def test_434_scalar_and_vector_evaluation_agree(poly):
    p, _ = poly
    for tt in (0.5, 1.3, 2.0, 3.1, 4.0):
        for a, b in zip(p.evaluate(tt), p.evaluate([tt]), strict=True):
            np.testing.assert_allclose(a, b[0], rtol=1e-12, atol=1e-12)


def test_434_default_shape_single_velocity_peak():
    """The module's defaults (knots at 20/80 %, 7 % lift) give one velocity extremum (Fig. 6.7)."""
    from irb120_adapt.trajectory import KNOT_FRACTIONS, LIFT_FRACTION

    f1, f2 = KNOT_FRACTIONS
    lam = LIFT_FRACTION
    p = solve_434((0.0, f1, f2, 1.0), [0.0], [lam], [1 - lam], [1.0])
    t = np.linspace(0, 1, 4001)
    _, hd, hdd = p.evaluate(t)
    assert np.all(hd >= -1e-12)
    assert np.count_nonzero(np.diff(np.sign(np.diff(hd[:, 0]))) != 0) == 1
    assert np.abs(hdd).max() == pytest.approx(6.00625, rel=1e-4)


@pytest.mark.parametrize(
    "times", [(0, 0, 1, 2), (0, 2, 1, 3), (0, 1, 2, 2), (1, 0.5, 2, 3), (0, 1, 2, np.nan), (0, -1, 2, 3)]
)
def test_434_knot_times_out_of_order(times):
    with pytest.raises(InvalidParameter, match="strictly increasing|finite"):
        solve_434(times, [0], [0.1], [0.9], [1])
    with pytest.raises(InvalidParameter):
        check_knot_times(*times)


# ---------------------------------------------------------------- speed profile and path parameter


def test_speed_profile_shape():
    prof = SpeedProfile.for_length(0.6, 0.5, 2.0, 3.0)
    assert prof.c1 == pytest.approx(2 * 0.6 / (2.0 + 3.0 - 0.5))
    np.testing.assert_allclose(prof.speed([0.0, 0.25, 0.5, 1.0, 2.0, 2.5, 3.0]),
                               prof.c1 * np.array([0, 0.5, 1, 1, 1, 0.5, 0]), atol=1e-15)  # fmt: skip
    assert prof.length == pytest.approx(0.6)
    # distance is the integral of the speed
    for tau in (0.3, 1.1, 2.7, 3.0):
        assert prof.distance(tau) == pytest.approx(quad(prof.speed, 0, tau, points=[0.5, 2.0])[0], abs=1e-12)


@pytest.mark.parametrize("c,ti,tf", [(1 / 0.6, 0.0, 1.0), (3.2, 0.3, 4.1)])
def test_path_parameter_eq_4_43_to_4_56(c, ti, tf):
    pp = PathParameter.for_curve(c, ti, tf, 0.4, 2.1, 3.0)
    assert float(pp.f(0.0)) == pytest.approx(ti, abs=1e-14)  # eq. 4.46
    assert pp.t_f == pytest.approx(tf, abs=1e-12)  # eq. 4.55, with eq. 4.56's c1
    taus = np.linspace(0, 3.0, 31)
    ref = [ti + quad(lambda x: c * pp.profile.speed(x), 0, x, points=[0.4, 2.1])[0] for x in taus]
    np.testing.assert_allclose(pp.f(taus), ref, atol=1e-10)
    h = 1e-6
    inner = taus[1:-1] + 0.013  # off the knots, where f is only once differentiable
    np.testing.assert_allclose((pp.f(inner + h) - pp.f(inner - h)) / (2 * h), pp.fd(inner), atol=1e-7)
    # continuity at the knots (eq. 4.49, 4.53)
    for k in (0.4, 2.1):
        assert float(pp.f(k - 1e-12)) == pytest.approx(float(pp.f(k + 1e-12)), abs=1e-9)


@pytest.mark.parametrize("times", [(0.0, 1.0, 2.0), (1.0, 0.5, 2.0), (0.5, 2.0, 2.0), (0.5, 1.0, -1.0)])
def test_speed_profile_bad_times(times):
    with pytest.raises(InvalidParameter, match="0 < tau1 <= tau2 < tauf"):
        SpeedProfile.for_length(1.0, *times)


# ---------------------------------------------------------------- paths


def test_line_geometry():
    line = LinePath([0.1, 0.2, 0.3], [0.4, -0.2, 0.7])
    assert line.c == pytest.approx(1 / np.linalg.norm([0.3, -0.4, 0.4]))  # eq. 4.61
    np.testing.assert_allclose(line.point([0.0, 1.0]), [[0.1, 0.2, 0.3], [0.4, -0.2, 0.7]])
    np.testing.assert_allclose(line.d1(0.3), line.u)
    with pytest.raises(InvalidParameter, match="must differ"):
        LinePath([0, 0, 0], [0, 0, 0])


def test_helix_geometry(rng):
    T = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    hx = HelixPath(0.05, 0.01, 0.2, 7.0, T)
    t = np.linspace(0.2, 7.0, 50)
    local = (hx.point(t) - T.translation) @ T.rotation  # back into the helix frame
    np.testing.assert_allclose(np.hypot(local[:, 0], local[:, 1]), 0.05, atol=1e-14)
    np.testing.assert_allclose(local[:, 2], 0.01 * t, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(hx.d1(t), axis=1), 1 / hx.c, atol=1e-14)  # eq. 4.64
    h = 1e-6
    np.testing.assert_allclose((hx.point(t + h) - hx.point(t - h)) / (2 * h), hx.d1(t), atol=1e-8)
    np.testing.assert_allclose((hx.d1(t + h) - hx.d1(t - h)) / (2 * h), hx.d2(t), atol=1e-8)
    assert hx.length == pytest.approx(np.hypot(0.05, 0.01) * 6.8)
    with pytest.raises(InvalidParameter, match="radius"):
        HelixPath(0.0, 0.01, 0, 1)
    with pytest.raises(InvalidParameter, match="t_end > t_start"):
        HelixPath(0.05, 0.01, 1.0, 1.0)
