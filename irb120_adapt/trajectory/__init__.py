"""Trajectories of the thesis's ch. 4: 4-3-4 joint trajectories, Cartesian lines and helices.

- :mod:`.polynomial`: the 4-3-4 polynomials, eq. 4.1-4.35;
- :mod:`.profile`: the speed profile and path parameter, eq. 4.38-4.56;
- :mod:`.paths`: line and helix, eq. 4.57-4.65;
- :mod:`.joint`, :mod:`.cartesian`: trajectories for a Robot;
- :mod:`.checks`: limits, torques, singularities, IK branch flips;
- :mod:`.defaults`: the thesis scenarios' trajectories;
- :mod:`.plotting`: figures like the thesis's Figs 6.5-6.12.
"""

from __future__ import annotations

from .base import Trajectory
from .cartesian import (
    RAMP_FRACTION,
    cartesian_helix,
    cartesian_line,
    cartesian_trajectory,
    derivative_gap,
    numerical_derivatives,
    with_numerical_derivatives,
)
from .checks import (
    SINGULARITY_THRESHOLD,
    IKBranchFlip,
    TrajectoryReport,
    check_trajectory,
    inverse_dynamics_torques,
    singularity_measure,
    singularity_measures,
)
from .defaults import (
    THESIS_JOINT_DURATION,
    THESIS_JOINT_END_Q_DEG,
    THESIS_LINE_DURATION,
    THESIS_LINE_END,
    THESIS_LINE_RAMP,
    THESIS_LINE_START,
    thesis_cartesian_line,
    thesis_joint_end_pose,
    thesis_joint_start_pose,
    thesis_joint_trajectory,
    thesis_line_poses,
    thesis_pose_in_base,
)
from .joint import KNOT_FRACTIONS, LIFT_FRACTION, joint_trajectory_434, joint_trajectory_434_between_poses, sample_times
from .paths import HelixPath, LinePath, ParametricPath
from .plotting import plot_joint_trajectory, plot_tool_path
from .polynomial import Poly434, solve_434
from .profile import PathParameter, SpeedProfile

__all__ = [
    "Trajectory",
    "Poly434",
    "solve_434",
    "SpeedProfile",
    "PathParameter",
    "ParametricPath",
    "LinePath",
    "HelixPath",
    "joint_trajectory_434",
    "joint_trajectory_434_between_poses",
    "sample_times",
    "KNOT_FRACTIONS",
    "LIFT_FRACTION",
    "cartesian_trajectory",
    "cartesian_line",
    "cartesian_helix",
    "RAMP_FRACTION",
    "numerical_derivatives",
    "derivative_gap",
    "with_numerical_derivatives",
    "check_trajectory",
    "TrajectoryReport",
    "IKBranchFlip",
    "singularity_measure",
    "singularity_measures",
    "inverse_dynamics_torques",
    "SINGULARITY_THRESHOLD",
    "thesis_joint_trajectory",
    "thesis_cartesian_line",
    "thesis_pose_in_base",
    "thesis_joint_start_pose",
    "thesis_joint_end_pose",
    "thesis_line_poses",
    "THESIS_JOINT_END_Q_DEG",
    "THESIS_JOINT_DURATION",
    "THESIS_LINE_START",
    "THESIS_LINE_END",
    "THESIS_LINE_DURATION",
    "THESIS_LINE_RAMP",
    "plot_joint_trajectory",
    "plot_tool_path",
]
