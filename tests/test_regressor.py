"""Payload parameter sets and their regressors (eq. 5.27-5.41)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from _support import random_states, rel_error

from irb120_adapt import (
    InvalidInput,
    InvalidParameter,
    NonPhysicalInertia,
    Payload,
    UnknownName,
    load_example_robot,
    load_irb120,
)
from irb120_adapt import dynamics as dy
from irb120_adapt import regressor as rg
from irb120_adapt.thesis import PARAMETERS_TRUE

N_STATES = 1000


def _general_payload(seed):
    """A payload with an off-axis centre of mass and a full inertia tensor."""
    rng = np.random.default_rng(seed)
    R = pin.exp3(rng.normal(size=3))
    I_C = R @ np.diag([0.004, 0.006, 0.008]) @ R.T
    return Payload(1.7, rng.uniform(-0.05, 0.05, 3), I_C)


# ---- building blocks ---------------------------------------------------------------------


def test_inertia_transform_matrix_matches_pinocchio():
    for seed in range(30):
        pin.seed(seed)
        T, I = pin.SE3.Random(), pin.Inertia.Random()
        A = rg.inertia_transform_matrix(T)
        np.testing.assert_allclose(A @ I.toDynamicParameters(), T.act(I).toDynamicParameters(), atol=1e-12)
        np.testing.assert_allclose(
            rg.inertia_transform_matrix(T.inverse()) @ A, np.eye(10), atol=1e-12
        )  # the inverse transform undoes it


@pytest.mark.parametrize("name", ["irb120", "irb120+3kg", "ur5"])
def test_full_regressor_times_parameters_is_rnea(name):
    """Y(q, qd, qdd) pi = rnea(q, qd, qdd), Pinocchio's own unit test, on 1,000 states."""
    robot = load_example_robot("ur5") if name == "ur5" else load_irb120()
    if name.endswith("3kg"):
        robot = robot.with_payload(Payload.thesis("3kg"))
    pi = rg.dynamic_parameters(robot)
    assert pi.shape == (60,)
    Q, V, A = random_states(robot, N_STATES, 20)
    worst = max(
        rel_error(rg.joint_torque_regressor(robot, q, v, a) @ pi, dy.rnea(robot, q, v, a))
        for q, v, a in zip(Q, V, A, strict=True)
    )
    assert worst < 1e-12, worst


# ---- the sets reproduce the payload's torque ----------------------------------------------


def _plants(robot):
    """(plant, sets it must be exact for) pairs."""
    spheres = [
        robot.with_payload(Payload.sphere(m, r, (0.0, 0.0, z))) for m, r, z in ((1.5, 0.0361, 0.0), (3.0, 0.045, 0.03))
    ]
    return (
        [(robot, ("thesis5", "full10"))]
        + [(p, ("thesis5", "full10")) for p in spheres]
        + [(robot.with_payload(_general_payload(1)), ("full10",))]
    )


@pytest.mark.parametrize("robot_name", ["irb120", "ur5"])
def test_sets_reproduce_the_torque_exactly(robot_name):
    robot = load_irb120() if robot_name == "irb120" else load_example_robot("ur5")
    sets = {name: rg.parameter_set(robot, name) for name in rg.PARAMETER_SETS}
    Q, V, A = random_states(robot, N_STATES, 21)
    for plant, exact_for in _plants(robot):
        for name in exact_for:
            ps = sets[name]
            theta = ps.theta_of(plant)
            d_theta = theta - ps.theta_of(robot)
            worst = worst_payload = 0.0
            for q, v, a in zip(Q, V, A, strict=True):
                W = ps.regressor(q, v, a)
                tau = dy.rnea(plant, q, v, a)
                worst = max(worst, rel_error(ps.known_torque(q, v, a) + W @ theta, tau))
                if plant is not robot:
                    worst_payload = max(worst_payload, rel_error(W @ d_theta, tau - dy.rnea(robot, q, v, a)))
            assert worst < 1e-12, (name, worst)
            assert worst_payload < 1e-11, (name, worst_payload)


def test_thesis5_cannot_represent_an_off_axis_payload(irb120):
    ps = rg.parameter_set(irb120, "thesis5")
    plant = irb120.with_payload(_general_payload(2))
    q, v, a = (x[0] for x in random_states(irb120, 1, 22))
    assert (
        rel_error(ps.known_torque(q, v, a) + ps.regressor(q, v, a) @ ps.theta_of(plant), dy.rnea(plant, q, v, a)) > 1e-3
    )


def test_known_torque_is_robot_without_last_link(irb120):
    ps = rg.parameter_set(irb120, "thesis5")
    model = pin.Model(irb120.model)
    model.inertias[6] = pin.Inertia.Zero()
    data = model.createData()
    for q, v, a in zip(*random_states(irb120, 20, 23), strict=True):
        np.testing.assert_allclose(ps.known_torque(q, v, a), pin.rnea(model, data, q, v, a), rtol=1e-13, atol=1e-13)


def test_set_outside_part_stays_in_known_torque(ur5):
    """ee_link's x axis is wrist_3's y: the nominal centre of mass is off F's z axis, not in thesis5."""
    ps = rg.parameter_set(ur5, "thesis5", frame="ee_link")
    plant = ur5.with_payload(Payload.sphere(2.0, 0.04, (0.0, 0.0, 0.05)), frame="ee_link")
    for q, v, a in zip(*random_states(ur5, 50, 24), strict=True):
        for r in (ur5, plant):
            tau = ps.known_torque(q, v, a) + ps.regressor(q, v, a) @ ps.theta_of(r)
            assert rel_error(tau, dy.rnea(r, q, v, a)) < 1e-12
    assert np.abs(ps.known_torque(q, v, a) - dy.rnea(dataclasses.replace(ur5), q, v, a)).max() > 0  # not trivial


# ---- coordinates -------------------------------------------------------------------------


def test_thesis5_nominal_is_table_6_2(irb120):
    ps = rg.parameter_set(irb120, "thesis5")
    assert ps.names == ("m6", "m6_r6z", "I6xx_o", "I6yy_o", "I6zz_o")
    assert ps.physical_names == ("m6", "I6xx", "I6yy", "I6zz", "r6z")
    assert ps.frame == "dh6" and ps.size == 5
    np.testing.assert_allclose(ps.to_physical(ps.theta_of(irb120)), PARAMETERS_TRUE["none"], atol=1e-15)
    # the exact composite of the 3 kg sphere (digest section 6): m, r6z as Table 6.2, moments shifted
    p3 = ps.to_physical(ps.theta_of(irb120.with_payload(Payload.thesis("3kg"))))
    np.testing.assert_allclose(p3[:4], [3.844, 0.00984, 0.00861, 0.00368], atol=5e-6)
    np.testing.assert_allclose(p3[4], -0.019, atol=5e-4)
    np.testing.assert_allclose(p3[[0, 3, 4]], np.array(PARAMETERS_TRUE["3kg"])[[0, 3, 4]], atol=1e-3)


@pytest.mark.parametrize("name", rg.PARAMETER_SETS)
def test_physical_round_trip_and_jacobian(irb120, name):
    ps = rg.parameter_set(irb120, name)
    rng = np.random.default_rng(30)
    for _ in range(50):
        theta = ps.theta_of(
            irb120.with_payload(Payload(rng.uniform(0.1, 5), rng.uniform(-0.05, 0.05, 3), np.eye(3) * 1e-3))
        )
        p = ps.to_physical(theta)
        np.testing.assert_allclose(ps.from_physical(p), theta, rtol=1e-12, atol=1e-15)
        # analytic d theta / d p against central differences
        eps = 1e-7
        G = np.stack(
            [(ps.from_physical(p + eps * e) - ps.from_physical(p - eps * e)) / (2 * eps) for e in np.eye(ps.size)], 1
        )
        np.testing.assert_allclose(ps.physical_jacobian(p), G, rtol=1e-6, atol=1e-9)


def test_from_physical_thesis5_formula(irb120):
    ps = rg.parameter_set(irb120, "thesis5")
    m, Ixx, Iyy, Izz, rz = 2.0, 0.001, 0.002, 0.003, -0.05
    np.testing.assert_allclose(
        ps.from_physical([m, Ixx, Iyy, Izz, rz]), [m, m * rz, Ixx + m * rz**2, Iyy + m * rz**2, Izz], rtol=1e-15
    )


# ---- the estimated model -------------------------------------------------------------------


@pytest.mark.parametrize("name", rg.PARAMETER_SETS)
def test_estimated_model_is_exact(irb120, name):
    ps = rg.parameter_set(irb120, name)
    plant = irb120.with_payload(Payload.thesis("1.5kg"))
    theta = ps.theta_of(plant)
    I = ps.last_link_inertia(theta)
    np.testing.assert_allclose(I.toDynamicParameters(), plant.model.inertias[6].toDynamicParameters(), atol=1e-14)
    twin = ps.robot_with(theta)
    for q, v, _ in zip(*random_states(irb120, 50, 31), strict=True):
        M, H = ps.estimated_terms(q, v, theta)
        np.testing.assert_allclose(M, dy.mass_matrix(plant, q), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(H, dy.nonlinear_effects(plant, q, v), rtol=1e-13, atol=1e-13)
        model, data = ps.model_with(theta)
        np.testing.assert_allclose(pin.crba(model, data, q), M, atol=0)
        np.testing.assert_allclose(dy.mass_matrix(twin, q), M, rtol=1e-13, atol=1e-15)
    # robot_with is independent of later model_with calls; the nominal robot is untouched
    ps.model_with(ps.theta_of(irb120))
    np.testing.assert_allclose(twin.model.inertias[6].mass, 0.844 + 1.5)
    assert irb120.model.inertias[6].mass == pytest.approx(0.844)


def test_zero_mass_is_allowed_without_first_moment(irb120):
    ps = rg.parameter_set(irb120, "thesis5")
    assert ps.last_link_inertia([0.0, 0.0, 1e-3, 1e-3, 1e-3]).mass == 0.0
    with pytest.raises(NonPhysicalInertia, match="mass 0 kg with first moment"):
        ps.last_link_inertia([0.0, 0.01, 1e-3, 1e-3, 1e-3])
    with pytest.raises(NonPhysicalInertia, match="not those of a rigid body"):
        ps.model_with([-1.0, 0.0, 1e-3, 1e-3, 1e-3])


# ---- the thesis's zero/one regressor --------------------------------------------------------


def test_finite_regressor_differs_only_in_r6z(irb120):
    """Eq. 5.30's zero/one columns equal the analytic dtau/dP for m6 and the moments and differ
    for r6z by exactly m6 (1 - 2 r6z) (W_Ixx_o + W_Iyy_o)."""
    ps = rg.parameter_set(irb120, "thesis5")
    plant = irb120.with_payload(Payload.thesis("3kg"))
    for p in (None, ps.to_physical(ps.theta_of(plant))):
        pp = ps.to_physical(ps.theta_nominal) if p is None else p
        m, rz = pp[0], pp[4]
        rel_r6z = []
        for q, v, a in zip(*random_states(irb120, 100, 40), strict=True):
            W = ps.regressor(q, v, a)
            analytic = W @ ps.physical_jacobian(pp)
            finite = ps.finite_regressor(q, v, a, p)
            np.testing.assert_allclose(finite[:, :4], analytic[:, :4], rtol=1e-9, atol=1e-11)
            np.testing.assert_allclose(
                finite[:, 4] - analytic[:, 4], m * (1 - 2 * rz) * (W[:, 2] + W[:, 3]), atol=1e-11
            )
            rel_r6z.append(rel_error(finite[:, 4], analytic[:, 4]))
        assert np.median(rel_r6z) > 0.3  # not a rounding effect: the r6z column is off by tens of percent


def test_finite_regressor_full10_differs_in_the_centre_of_mass(irb120):
    ps = rg.parameter_set(irb120, "full10")
    q, v, a = (x[0] for x in random_states(irb120, 1, 41))
    p = ps.to_physical(ps.theta_nominal)
    analytic = ps.regressor(q, v, a) @ ps.physical_jacobian(p)
    finite = ps.finite_regressor(q, v, a)
    np.testing.assert_allclose(
        finite[:, [0, 4, 5, 6, 7, 8, 9]], analytic[:, [0, 4, 5, 6, 7, 8, 9]], rtol=1e-9, atol=1e-11
    )
    assert rel_error(finite[:, 1:4], analytic[:, 1:4]) > 0.1


# ---- bad input -------------------------------------------------------------------------------


def test_unknown_set_name(irb120):
    with pytest.raises(UnknownName, match="unknown parameter set 'thesis6'; expected one of: thesis5, full10"):
        rg.parameter_set(irb120, "thesis6")


def test_unknown_or_wrong_frame(irb120):
    with pytest.raises(UnknownName, match="unknown frame 'gripper'; expected one of: universe"):
        rg.parameter_set(irb120, "thesis5", frame="gripper")
    with pytest.raises(InvalidInput, match="expected a frame of the last link"):
        rg.parameter_set(irb120, "thesis5", frame="link_3")
    ps = rg.parameter_set(irb120, "full10", frame="tool0")  # any frame of link 6 works
    assert ps.frame == "tool0"


def test_bad_states_and_parameters(irb120, ur5):
    ps = rg.parameter_set(irb120, "thesis5")
    z = np.zeros(6)
    with pytest.raises(InvalidInput, match=r"^q must have shape \(6,\), got shape \(5,\)"):
        ps.regressor(np.zeros(5), z, z)
    with pytest.raises(InvalidInput, match="^v must be finite"):
        ps.regressor(z, [np.nan] + [0.0] * 5, z)
    with pytest.raises(InvalidInput, match="^q must be finite"):
        ps.regressor([np.inf] + [0.0] * 5, z, z)
    with pytest.raises(InvalidInput, match="^a must be finite"):
        ps.known_torque(z, z, [0.0] * 5 + [np.nan])
    with pytest.raises(InvalidInput, match="^a must be finite"):
        ps.finite_regressor(z, z, [0.0] * 5 + [np.nan])
    with pytest.raises(InvalidInput, match="^v must be finite"):
        ps.regressor(z, np.array([0.0] * 5 + [np.nan]), z)  # through the result check
    with pytest.raises(InvalidInput, match=r"theta must have shape \(5,\)"):
        ps.model_with(np.zeros(10))
    with pytest.raises(InvalidInput, match="theta must be finite"):
        ps.estimated_terms(z, z, [1.0, np.nan, 0, 0, 0])
    with pytest.raises(InvalidInput, match=r"p must have shape \(5,\)"):
        ps.from_physical([1.0, 2.0])
    with pytest.raises(NonPhysicalInertia, match="mass must be >= 0 kg"):
        ps.from_physical([-1.0, 0, 0, 0, 0])
    with pytest.raises(InvalidParameter, match="needs a mass > 0 kg"):
        ps.to_physical([0.0, 0, 0, 0, 0])
    ur5_like = dataclasses.replace(ur5)
    assert ur5_like.nv == 6  # same size: accepted (same structure)
    with pytest.raises(InvalidInput, match="q must have shape"):
        rg.joint_torque_regressor(irb120, z[:3], z, z)


def test_parameter_set_is_frozen(irb120):
    ps = rg.parameter_set(irb120)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ps.name = "full10"  # type: ignore[misc]
    with pytest.raises(ValueError):
        ps.theta_nominal[0] = 1.0
