"""The physical-consistency check flags exactly the thesis's link 4."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from irb120_adapt import Payload, check_inertias
from irb120_adapt.inertia import principal_moments_violation, pseudo_inertia_min_eigenvalue


def test_link_4_is_the_only_non_physical_link(irb120):
    reports = check_inertias(irb120)
    assert [r.name for r in reports if not r.physical] == ["joint_4"]
    r4 = reports[3]
    assert not r4.triangle_ok and r4.pseudo_inertia_min_eig < 0
    assert "triangle inequality" in r4.problem
    for r in reports:
        if r.physical:
            assert r.pseudo_inertia_min_eig >= 0 and r.triangle_margin >= 0


def test_pseudo_inertia_eigenvalue_of_a_box_is_its_smallest_second_moment():
    """A solid box a x b x c of mass m about its centre: J = diag(m a^2/12, m b^2/12, m c^2/12, m)."""
    m, a, b, c = 2.0, 0.3, 0.2, 0.1
    I = pin.Inertia.FromBox(m, a, b, c)
    assert np.isclose(pseudo_inertia_min_eigenvalue(I), m * c * c / 12, rtol=1e-12)
    assert principal_moments_violation(I.inertia) == ""


def test_a_thin_rod_is_on_the_boundary_and_passes():
    I = np.diag([0.0, 0.01, 0.01])
    assert principal_moments_violation(I) == ""
    assert Payload(1.0, inertia=I).mass == 1.0
