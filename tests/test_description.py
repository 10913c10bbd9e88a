"""The generated URDF: reproducible from thesis.py, kinematically the ROS-I IRB120, thesis inertias."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from irb120_adapt import dh_angles_from_q, q_from_dh_angles, thesis
from irb120_adapt.description import (
    IRB120_DH,
    T_LINK_DH,
    URDF_PATH,
    irb120_urdf_string,
    link_inertias_in_urdf,
)
from irb120_adapt.dh import dh_forward


def test_committed_urdf_is_the_generated_one():
    assert URDF_PATH.read_text() == irb120_urdf_string(), "run `python -m irb120_adapt.description`"


def test_urdf_parses_with_yourdfpy_and_has_the_frames():
    u = yourdfpy.URDF.load(str(URDF_PATH), build_scene_graph=True, load_meshes=False)
    assert u.actuated_joint_names == [f"joint_{i}" for i in range(1, 7)]
    for name in ("base_link", "flange", "tool0", "dh6"):
        assert name in u.link_map


def test_tool0_at_zero_is_the_ros_industrial_pose(irb120):
    data = irb120.model.createData()
    pin.framesForwardKinematics(irb120.model, data, np.zeros(6))
    T = data.oMf[irb120.tool_frame_id]
    np.testing.assert_allclose(T.translation, [0.374, 0.0, 0.630], atol=1e-15)
    # tool0 = link_6 turned +90 deg about y: its z axis points along base x.
    np.testing.assert_allclose(T.rotation, pin.utils.rotate("y", math.pi / 2), atol=1e-15)


def test_limits_come_from_the_thesis_and_the_data_sheet(irb120):
    np.testing.assert_allclose(np.degrees(irb120.q_lower), [r[0] for r in thesis.JOINT_RANGES_DEG], atol=1e-12)
    np.testing.assert_allclose(np.degrees(irb120.q_upper), [r[1] for r in thesis.JOINT_RANGES_DEG], atol=1e-12)
    np.testing.assert_allclose(irb120.tau_max, thesis.TORQUE_LIMITS)
    np.testing.assert_allclose(np.degrees(irb120.v_max), [250, 250, 250, 320, 320, 420])


def test_dh_angle_conversion_round_trips(rng):
    q = rng.uniform(-3, 3, (50, 6))
    np.testing.assert_allclose(q_from_dh_angles(IRB120_DH, dh_angles_from_q(IRB120_DH, q)), q, atol=1e-15)
    np.testing.assert_allclose(np.degrees(dh_angles_from_q(IRB120_DH, np.zeros(6))), [90, -90, 0, 0, 0, 0])


def test_dh_frames_are_fixed_in_the_urdf_links(irb120, rng):
    """T_base_link_i(q) @ T_link_dh_i == T_base_dh0 @ 0T_i(theta(q)) for random q: the inertia transform is right."""
    data = irb120.model.createData()
    for _ in range(200):
        q = irb120.random_configuration(rng)
        pin.forwardKinematics(irb120.model, data, q)
        T_dh = IRB120_DH.T_base_dh0 @ dh_forward(IRB120_DH, dh_angles_from_q(IRB120_DH, q))
        for i in range(6):
            np.testing.assert_allclose(data.oMi[i + 1].homogeneous @ T_LINK_DH[i], T_dh[i + 1], atol=1e-12)
        # ... and the tool: T_base_tool0 = X 0T6 Rz(180).
        pin.updateFramePlacements(irb120.model, data)
        np.testing.assert_allclose(
            data.oMf[irb120.tool_frame_id].homogeneous, T_dh[6] @ IRB120_DH.T_dhn_tool, atol=1e-12
        )
        np.testing.assert_allclose(data.oMf[irb120.payload_frame_id].homogeneous, T_dh[6], atol=1e-12)


def test_link_inertias_keep_the_thesis_masses_and_centres(irb120):
    """Table 1.1 read back from the model, in D-H frames: same masses, same COM."""
    for i, row in enumerate(thesis.LINK_INERTIALS):
        I_dh = pin.SE3(T_LINK_DH[i]).actInv(irb120.model.inertias[i + 1])
        assert I_dh.mass == pytest.approx(row.mass)
        np.testing.assert_allclose(I_dh.lever, row.com, atol=1e-15)
        c = np.array(row.com)
        if row.moments_about == "origin":
            I_origin = I_dh.inertia + row.mass * (c @ c * np.eye(3) - np.outer(c, c))
            np.testing.assert_allclose(I_origin, np.diag(row.moments), atol=1e-15)
        else:
            np.testing.assert_allclose(I_dh.inertia, np.diag(row.moments), atol=1e-15)


def test_origin_reading_of_link_2_matches_the_public_cad_values():
    """Digest section 2: link 2's centre-of-mass moments under the origin reading are within
    ~2 % of the ROS-Industrial CAD-derived values (0.0603, 0.0416, 0.0260)."""
    I = link_inertias_in_urdf()[1]
    ros = np.array([0.0603, 0.0416, 0.0260])
    np.testing.assert_allclose(np.diag(I.inertia), ros, rtol=0.02)


def test_load_irb120_does_not_import_the_urdf_writers():
    """yourdfpy (with trimesh) and lxml cost ~0.4 s to import; loading the committed URDF needs neither."""
    import subprocess
    import sys

    code = (
        "import sys, irb120_adapt; irb120_adapt.load_irb120(); "
        "print(sorted(m for m in ('yourdfpy', 'trimesh', 'lxml') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
