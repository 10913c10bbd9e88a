"""Trajectories on the IRB120: joint 4-3-4, Cartesian line and helix, checks, defaults."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from irb120_adapt import Payload
from irb120_adapt.exceptions import (
    InvalidInput,
    InvalidParameter,
    JointLimitViolation,
    SingularConfiguration,
    UnreachablePose,
)
from irb120_adapt.kinematics import fk
from irb120_adapt.trajectory import (
    HelixPath,
    IKBranchFlip,
    Trajectory,
    cartesian_helix,
    cartesian_line,
    check_trajectory,
    derivative_gap,
    joint_trajectory_434,
    joint_trajectory_434_between_poses,
    numerical_derivatives,
    thesis_cartesian_line,
    thesis_joint_start_pose,
    thesis_joint_trajectory,
    thesis_line_poses,
)
from irb120_adapt.trajectory._kin import fk_matrix

R_DOWN = np.diag([-1.0, 1.0, -1.0])
Q_A = np.array([-0.6, 0.3, -0.2, 0.4, 0.9, -0.5])
Q_B = np.array([0.7, 0.6, -0.6, -0.5, 0.6, 1.2])


def _fk_all(robot, q):
    return np.array([fk(robot, qk).homogeneous for qk in q])


# ---------------------------------------------------------------- joint 4-3-4


def test_joint_434_ends_knots_and_evaluation(irb120):
    tr = joint_trajectory_434(irb120, Q_A, Q_B, duration=2.0, dt=0.01)
    np.testing.assert_allclose(tr.q[0], Q_A, atol=1e-12)
    np.testing.assert_allclose(tr.q[-1], Q_B, atol=1e-9)
    for x in (tr.qd[0], tr.qd[-1], tr.qdd[0], tr.qdd[-1]):
        np.testing.assert_allclose(x, 0.0, atol=1e-9)
    poly = tr.info["poly"]
    _, tl, ts, _ = tr.info["knot_times"]
    assert (tl, ts) == pytest.approx((0.4, 1.6))
    for knot, a, b in ((tl, 0, 1), (ts, 1, 2)):
        for x, y in zip(poly.evaluate_segment(a, knot), poly.evaluate_segment(b, knot), strict=True):
            np.testing.assert_allclose(x, y, atol=1e-9)
    # exact at half steps, and the derivatives are the derivatives
    h = 1e-5
    for t in (0.005, 0.395, 1.005, 1.995):
        q, qd, qdd = tr.at(t)
        qp, qdp, _ = tr.at(t + h)
        qm, qdm, _ = tr.at(t - h)
        np.testing.assert_allclose((qp - qm) / (2 * h), qd, atol=1e-8)
        np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-6)
    # the Cartesian reference is FK
    np.testing.assert_allclose(tr.T_ref, _fk_all(irb120, tr.q), atol=1e-12)
    np.testing.assert_allclose(tr.pose_at(0.733).homogeneous, fk(irb120, tr.at(0.733)[0]).homogeneous, atol=1e-12)


def test_joint_434_explicit_lift_off(irb120):
    lift, down = Q_A + 0.05, Q_B - 0.05
    tr = joint_trajectory_434(irb120, Q_A, Q_B, duration=2.0, t_lift=0.3, t_set=1.5, lift_off=lift, set_down=down)
    np.testing.assert_allclose(tr.at(0.3)[0], lift, atol=1e-9)
    np.testing.assert_allclose(tr.at(1.5)[0], down, atol=1e-9)


def test_joint_434_between_poses(irb120):
    Ts, Te = fk(irb120, Q_A), fk(irb120, Q_B)
    tr = joint_trajectory_434_between_poses(irb120, Ts, Te, duration=2.0)
    np.testing.assert_allclose(tr.T_ref[0], Ts.homogeneous, atol=1e-9)
    np.testing.assert_allclose(tr.T_ref[-1], Te.homogeneous, atol=1e-9)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"duration": 0.0}, "duration"),
        ({"duration": -1.0}, "duration"),
        ({"duration": 1.0, "dt": 0.0}, "dt"),
        ({"duration": 1.0, "dt": 0.3}, "whole number of steps"),
        ({"duration": 2.0, "t_lift": 1.5, "t_set": 1.0}, "strictly increasing"),
        ({"duration": 2.0, "t_lift": 0.0}, "strictly increasing"),
        ({"duration": 2.0, "t_set": 2.5}, "strictly increasing"),
    ],
)
def test_joint_434_bad_times(irb120, kwargs, match):
    with pytest.raises(InvalidParameter, match=match):
        joint_trajectory_434(irb120, Q_A, Q_B, **kwargs)


def test_joint_434_outside_limits_and_too_fast(irb120):
    q_bad = Q_B.copy()
    q_bad[2] = 1.5  # joint 3 upper limit is 70 deg = 1.22 rad
    with pytest.raises(JointLimitViolation, match="joint 3 position") as exc:
        joint_trajectory_434(irb120, Q_A, q_bad, duration=2.0)
    assert exc.value.joint == 2 and exc.value.value > 1.22 and 0.0 < exc.value.time <= 2.0
    with pytest.raises(JointLimitViolation, match="velocity") as exc:
        joint_trajectory_434(irb120, Q_A, Q_B, duration=0.3)
    assert exc.value.time is not None and abs(exc.value.value) > irb120.v_max[exc.value.joint]


def test_end_pose_out_of_reach(irb120):
    T_far = pin.SE3(R_DOWN, np.array([0.9, 0.0, 0.4]))
    with pytest.raises(UnreachablePose, match="end pose") as exc:
        joint_trajectory_434_between_poses(irb120, fk(irb120, Q_A), T_far, duration=2.0)
    assert exc.value.distance > 0.1
    with pytest.raises(UnreachablePose, match="end pose"):
        cartesian_line(irb120, fk(irb120, Q_A), T_far, duration=2.0)


def test_at_rejects_times_outside_span(irb120):
    tr = joint_trajectory_434(irb120, Q_A, Q_B, duration=1.0)
    with pytest.raises(InvalidParameter, match="within the trajectory span"):
        tr.at(1.01)


def test_at_many_is_at_for_every_time(irb120, rng):
    # The vectorized 4-3-4 path against at() one time at a time: on and off the grid, knots, both ends.
    tr = joint_trajectory_434(irb120, Q_A, Q_B, duration=1.0)
    times = np.concatenate([[0.0, 0.2, 0.8, 1.0, 1.0 + 1e-10], tr.t[::7], rng.uniform(0.0, 1.0, 200)])
    many = tr.at_many(times)
    for k, t in enumerate(times):
        for got, want in zip((m[k] for m in many), tr.at(float(t)), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert all(m.shape == (times.size, 6) for m in many)
    with pytest.raises(InvalidParameter, match="within the trajectory span"):
        tr.at_many([0.5, 1.01])
    with pytest.raises(InvalidParameter, match="within the trajectory span"):
        tr.at_many([np.nan])
    slow = tr.with_samples(tr.qd, tr.qdd, "joint_434+numerical")  # no evaluator: grid only, time by time
    np.testing.assert_array_equal(slow.at_many(tr.t[:5])[0], tr.q[:5])
    with pytest.raises(InvalidParameter, match="samples only"):
        slow.at_many([0.005])


# ---------------------------------------------------------------- Cartesian


@pytest.fixture(scope="module")
def line_poses(irb120):
    return thesis_line_poses(irb120)


def _distance_to_line(p, a, b):
    u = (b - a) / np.linalg.norm(b - a)
    d = p - a
    return np.linalg.norm(d - np.outer(d @ u, u), axis=1)


@pytest.mark.parametrize("mode", ["thesis", "pose"])
def test_line_stays_on_line_and_follows_speed_profile(irb120, line_poses, mode):
    T0, Tf = line_poses
    tr = cartesian_line(irb120, T0, Tf, duration=3.0, accel_time=0.6, decel_time=0.6, dt=0.01, orientation=mode)
    p_fk = _fk_all(irb120, tr.q)[:, :3, 3]  # independent of the trajectory's own T_ref
    assert _distance_to_line(p_fk, T0.translation, Tf.translation).max() < 1e-9
    np.testing.assert_allclose(p_fk[0], T0.translation, atol=1e-9)
    np.testing.assert_allclose(p_fk[-1], Tf.translation, atol=1e-9)
    # speed of the tool point from the exact joint velocities vs eq. 4.38
    L = np.linalg.norm(Tf.translation - T0.translation)
    c1 = 2 * L / (2.4 + 3.0 - 0.6)
    tau = tr.t
    v_438 = np.where(tau <= 0.6, c1 * tau / 0.6, np.where(tau <= 2.4, c1, c1 * (tau - 3.0) / (2.4 - 3.0)))
    v = np.array([np.linalg.norm(pin.computeFrameJacobian(irb120.model, irb120.data, q, irb120.tool_frame_id,
                  pin.LOCAL_WORLD_ALIGNED)[:3] @ qd) for q, qd in zip(tr.q, tr.qd, strict=True)])  # fmt: skip
    np.testing.assert_allclose(v, v_438, atol=1e-9)
    # orientation at the ends is the requested one
    R = _fk_all(irb120, tr.q)[:, :3, :3]
    np.testing.assert_allclose(R[0], T0.rotation, atol=1e-9)
    np.testing.assert_allclose(R[-1], Tf.rotation, atol=1e-9)
    if mode == "pose":  # full pose: FK reproduces the interpolated pose at every sample
        np.testing.assert_allclose(_fk_all(irb120, tr.q), tr.info["T_target"], atol=1e-9)
        w = pin.log3(T0.rotation.T @ Tf.rotation)
        s = np.clip((tau - 0.0), 0, None)
        sigma = tr.info["path_parameter"].f(s)  # line parameter = sigma
        for k in range(0, len(tau), 37):
            np.testing.assert_allclose(R[k], T0.rotation @ pin.exp3(sigma[k] * w), atol=1e-9)


@pytest.mark.parametrize("mode", ["thesis", "pose"])
def test_exact_vs_numerical_derivatives_second_order(irb120, line_poses, mode):
    T0, Tf = line_poses
    gaps = []
    for dt in (0.01, 0.005):
        tr = cartesian_line(irb120, T0, Tf, duration=3.0, accel_time=0.6, decel_time=0.6, dt=dt, orientation=mode)
        gaps.append(derivative_gap(tr, exclude_knots=int(round(0.02 / dt))))
    ratio_v = gaps[0]["qd_max"] / gaps[1]["qd_max"]
    ratio_a = gaps[0]["qdd_max"] / gaps[1]["qdd_max"]
    assert 3.0 < ratio_v < 5.0  # O(dt^2): halving dt divides the gap by 4
    assert 3.0 < ratio_a < 5.0
    assert gaps[1]["qd_max"] < 1e-4


@pytest.mark.parametrize("mode", ["thesis", "pose"])
def test_cartesian_at_half_steps_is_exact(irb120, line_poses, mode):
    T0, Tf = line_poses
    kw = {"duration": 3.0, "accel_time": 0.6, "decel_time": 0.6, "orientation": mode}
    coarse = cartesian_line(irb120, T0, Tf, dt=0.01, **kw)
    fine = cartesian_line(irb120, T0, Tf, dt=0.005, **kw)
    for k in (1, 57, 121, 299, 480, 599):  # odd samples of the fine grid = half steps of the coarse
        q, qd, qdd = coarse.at(float(fine.t[k]))
        np.testing.assert_allclose(q, fine.q[k], atol=1e-9)
        np.testing.assert_allclose(qd, fine.qd[k], atol=1e-8)
        np.testing.assert_allclose(qdd, fine.qdd[k], atol=1e-7)
        np.testing.assert_allclose(coarse.pose_at(float(fine.t[k])).homogeneous, fine.T_ref[k], atol=1e-9)


@pytest.mark.parametrize("mode", ["thesis", "pose"])
def test_helix(irb120, mode):
    frame = pin.SE3(np.eye(3), np.array([0.40, 0.0, 0.35]))
    hx = HelixPath(0.06, 0.01, 0.0, 2 * np.pi, frame)
    R1 = R_DOWN @ pin.exp3(np.array([0.0, 0.0, 0.8]))
    tr = cartesian_helix(irb120, hx, R_DOWN, R1, duration=4.0, dt=0.01, orientation=mode)
    local = _fk_all(irb120, tr.q)[:, :3, 3] - frame.translation
    np.testing.assert_allclose(np.hypot(local[:, 0], local[:, 1]), 0.06, atol=1e-9)
    ang = np.unwrap(np.arctan2(local[:, 1], local[:, 0]))
    np.testing.assert_allclose(local[:, 2], 0.01 * ang, atol=1e-9)
    v = np.linalg.norm(tr.V_ref[:, :3], axis=1)
    assert v.max() == pytest.approx(tr.info["path_parameter"].profile.c1, rel=1e-12)


def test_numerical_mode_is_grid_only(irb120, line_poses):
    T0, Tf = line_poses
    tr = cartesian_line(irb120, T0, Tf, duration=3.0, dt=0.01, derivatives="numerical")
    assert tr.kind == "cartesian_thesis+numerical"
    np.testing.assert_allclose(tr.qd, numerical_derivatives(tr)[0])
    tr.at(0.5)
    with pytest.raises(InvalidParameter, match="samples only"):
        tr.at(0.505)


def test_path_through_wrist_singularity(irb120):
    qa = np.array([0.0, 0.3, -0.2, 0.5, 0.25, 0.1])
    qb = qa.copy()
    qb[4] = -0.25
    with pytest.raises(SingularConfiguration) as exc:
        cartesian_line(irb120, fk_matrix(irb120, qa), fk_matrix(irb120, qb), duration=2.0, orientation="pose",
                       q_near=qa)  # fmt: skip
    assert exc.value.time is not None and 0.0 < exc.value.time < 2.0


def test_path_near_shoulder_singularity(irb120):
    T0 = pin.SE3(R_DOWN, np.array([0.02, -0.1, 0.6]))
    T1 = pin.SE3(R_DOWN, np.array([0.02, 0.1, 0.6]))
    with pytest.raises((SingularConfiguration, JointLimitViolation)) as exc:
        cartesian_line(irb120, T0, T1, duration=2.0, singularity_threshold=0.1)
    assert exc.value.time is not None and 0.0 < exc.value.time < 2.0


def test_bad_cartesian_times_and_modes(irb120, line_poses):
    T0, Tf = line_poses
    with pytest.raises(InvalidParameter, match="accel_time"):
        cartesian_line(irb120, T0, Tf, duration=1.0, accel_time=0.6, decel_time=0.6)
    with pytest.raises(InvalidParameter, match="duration"):
        cartesian_line(irb120, T0, Tf, duration=-1.0)
    with pytest.raises(InvalidParameter, match="orientation"):
        cartesian_line(irb120, T0, Tf, duration=1.0, orientation="euler")


def test_solve3_is_linalg_solve(rng):
    from irb120_adapt.trajectory.cartesian import _solve3

    for _ in range(200):
        J = rng.normal(size=(6, 6))  # _solve3 reads the upper-left 3 x 3 only
        e = rng.normal(size=3)
        if np.linalg.cond(J[:3, :3]) > 1e6:
            continue
        np.testing.assert_allclose(_solve3(J, e), np.linalg.solve(J[:3, :3], e), rtol=1e-9, atol=1e-9)


@pytest.fixture(scope="module")
def tilted(irb120):
    """The IRB120 on a tilted base (no analytic IK): J[2, 0] != 0, unlike an arm on a floor."""
    from dataclasses import replace

    model = pin.Model(irb120.model)
    model.jointPlacements[1] = pin.SE3(pin.exp3(np.array([0.4, -0.3, 0.0])), np.zeros(3)) * model.jointPlacements[1]
    return replace(irb120, model=model, data=model.createData(), dh=None)


@pytest.mark.parametrize("mode", ["thesis", "pose"])
def test_line_on_a_tilted_base(tilted, mode, monkeypatch):
    from irb120_adapt.trajectory import cartesian

    qa, qb = np.array([-0.6, 0.3, -0.2, 0.4, 0.9, -0.5]), np.array([-0.2, 0.5, -0.4, 0.2, 0.7, -0.1])
    Ta, Tb = fk_matrix(tilted, qa), fk_matrix(tilted, qb)
    calls = []
    jacobian = cartesian._Solver._jacobian
    monkeypatch.setattr(cartesian._Solver, "_jacobian", lambda self, q: calls.append(1) or jacobian(self, q))
    tr = cartesian_line(tilted, Ta, Tb, duration=2.0, dt=0.01, orientation=mode, q_near=qa)
    assert len(calls) <= 3 * len(tr.t)  # Newton from the extrapolated guess: one step and the check
    p_fk = _fk_all(tilted, tr.q)[:, :3, 3]
    assert _distance_to_line(p_fk, Ta[:3, 3], Tb[:3, 3]).max() < 1e-12
    np.testing.assert_allclose(tr.q[-1], qb, atol=1e-9)
    J = np.array([pin.computeFrameJacobian(tilted.model, tilted.data, q, tilted.tool_frame_id,
                  pin.LOCAL_WORLD_ALIGNED) for q in tr.q])  # fmt: skip
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J[:, :3], tr.qd), tr.V_ref[:, :3], atol=1e-9)


def test_divergence_diagnosis(irb120, ur5, monkeypatch):
    from irb120_adapt.trajectory import cartesian, ik

    T = pin.SE3(R_DOWN, np.array([0.4, 0.0, 0.4]))
    # no analytic IK and no q_near: the diagnosis cannot run, the error says what is known
    with pytest.raises(SingularConfiguration, match="did not converge at t = 0.5000 s"):
        cartesian._Solver(ur5, "pose", None)._diverged(0.5, 1e-3, T.homogeneous)
    far = pin.SE3(R_DOWN, np.array([2.0, 0.0, 0.4]))
    with pytest.raises(UnreachablePose, match="leaves the workspace at t = 0.5000 s"):
        cartesian._Solver(irb120, "pose", None)._diverged(0.5, 1e-3, far.homogeneous)

    def broken(*args, **kwargs):
        raise RuntimeError("a bug in the IK")

    monkeypatch.setattr(ik, "solve_pose", broken)  # a bug is not swallowed as a singularity
    with pytest.raises(RuntimeError, match="a bug in the IK"):
        cartesian._Solver(irb120, "pose", None)._diverged(0.5, 1e-3, T.homogeneous)


# ---------------------------------------------------------------- checks


def _fake(q, qd=None, dt=0.01):
    n = len(q)
    qd = np.zeros_like(q) if qd is None else qd
    return Trajectory(t=dt * np.arange(n), q=q, qd=qd, qdd=np.zeros_like(q), kind="test")


def test_check_names_time_joint_value(irb120):
    q = np.tile(Q_A, (5, 1))
    q[3, 4] = 2.5  # joint 5 beyond 120 deg, and a jump
    with pytest.raises(JointLimitViolation, match=r"joint 5 position .* t = 0.0300 s") as exc:
        check_trajectory(irb120, _fake(q))
    assert (exc.value.joint, exc.value.value, exc.value.time) == (4, 2.5, pytest.approx(0.03))
    q = np.tile(Q_A, (5, 1))
    q[2:, 0] += 0.3  # a jump no velocity limit allows
    with pytest.raises(IKBranchFlip, match="joint 1 jumps") as exc2:
        check_trajectory(irb120, _fake(q))
    assert exc2.value.joint == 0 and exc2.value.time == pytest.approx(0.02)


@pytest.mark.parametrize("margin", [0.0, -0.5, 1.01, np.nan, "0.5", None])
def test_velocity_margin_is_checked(irb120, margin):
    with pytest.raises(InvalidParameter, match=r"velocity_margin must be in \(0, 1\]"):
        check_trajectory(irb120, _fake(np.tile(Q_A, (3, 1))), velocity_margin=margin)


def test_velocity_margin_scales_the_limit(irb120):
    qd = np.tile(0.6 * irb120.v_max, (3, 1))
    check_trajectory(irb120, _fake(np.tile(Q_A, (3, 1)), qd), velocity_margin=0.7, branch_flips=False)
    with pytest.raises(JointLimitViolation, match="velocity"):
        check_trajectory(irb120, _fake(np.tile(Q_A, (3, 1)), qd), velocity_margin=0.5, branch_flips=False)


def test_torque_check(irb120):
    heavy = irb120.with_payload(Payload.thesis("3kg"))
    q = np.tile(Q_A, (3, 1))
    tr = Trajectory(t=[0, 0.01, 0.02], q=q, qd=np.zeros_like(q), qdd=np.full_like(q, 200.0), kind="test")
    with pytest.raises(JointLimitViolation, match="torque"):
        check_trajectory(irb120, tr, torque_robot=heavy, branch_flips=False)


# ---------------------------------------------------------------- thesis defaults


def test_thesis_joint_trajectory_is_feasible(irb120):
    tr = thesis_joint_trajectory(irb120)
    np.testing.assert_allclose(tr.T_ref[0], thesis_joint_start_pose(irb120).homogeneous, atol=1e-9)
    # eq. 6.4 converted: thesis frame 0 is 166 mm above the base, turned -90 deg about z
    np.testing.assert_allclose(tr.T_ref[0][:3, 3], [0.010, -0.250, 0.666], atol=1e-12)
    np.testing.assert_allclose(tr.q[-1] % (2 * np.pi), np.radians([30, 45, -60, 90, 30, 150]) % (2 * np.pi),
                               atol=1e-9)  # fmt: skip
    rep = check_trajectory(irb120, tr, torque_robot=irb120.with_payload(Payload.thesis("3kg")))
    assert np.all(rep.velocity_ratio < 0.5) and np.all(rep.torque_ratio < 0.5)
    assert np.ptp(tr.q[:, 1]) > 0.7 and np.ptp(tr.q[:, 5]) > 2.0  # joint 2 and wrist rotation move


def test_thesis_line_is_as_documented(irb120):
    from irb120_adapt.trajectory import defaults

    T0, Tf = thesis_line_poses(irb120)
    d = Tf.translation - T0.translation
    assert np.linalg.norm(d) == pytest.approx(0.589, abs=5e-4) and d[2] == pytest.approx(0.15)
    assert "0.589 m line" in defaults.__doc__ and "rising 0.15 m" in defaults.__doc__
    # the start turn is in degrees: -60 deg about the tool axis from pointing down
    R_down = thesis_joint_start_pose(irb120).rotation
    np.testing.assert_allclose(pin.log3(R_down.T @ T0.rotation), [0.0, 0.0, np.radians(-60.0)], atol=1e-12)


@pytest.mark.parametrize("mode", ["thesis", "pose"])
def test_thesis_line_is_feasible(irb120, mode):
    tr = thesis_cartesian_line(irb120, orientation=mode)
    rep = check_trajectory(irb120, tr, torque_robot=irb120.with_payload(Payload.thesis("3kg")),
                           singularity_threshold=0.1, arm_only=mode == "thesis")  # fmt: skip
    assert np.all(rep.velocity_ratio < 0.5) and np.all(rep.torque_ratio < 0.5)
    assert tr.dt == pytest.approx(0.01) and tr.duration == pytest.approx(3.0)


def test_plots(irb120):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from irb120_adapt.trajectory import plot_joint_trajectory, plot_tool_path

    tr = thesis_joint_trajectory(irb120)
    fig = plot_joint_trajectory(tr, v_max=irb120.v_max)
    assert len(fig.axes) == 3
    fig2 = plot_tool_path(tr, frames=5)
    x, y, _ = fig2.axes[0].lines[0].get_data_3d()
    np.testing.assert_allclose(x, tr.T_ref[:, 0, 3] * 1000.0)
    with pytest.raises(InvalidInput, match="quantities must be among"):
        plot_joint_trajectory(tr, ("tau",))
    with pytest.raises(InvalidInput, match="quantities must be among"):
        plot_joint_trajectory(tr, ())
    with pytest.raises(InvalidInput, match="'test' trajectory has no Cartesian reference"):
        plot_tool_path(_fake(np.tile(Q_A, (3, 1))))
    plt.close("all")
