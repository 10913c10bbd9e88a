"""irb120_adapt: adaptive trajectory tracking control of the ABB IRB120 and other serial arms, on Pinocchio."""

from __future__ import annotations

from .dh import DHChain, dh_angles_from_q, q_from_dh_angles
from .exceptions import (
    InvalidInput,
    InvalidParameter,
    InvalidRotation,
    Irb120AdaptError,
    JointLimitViolation,
    NonPhysicalInertia,
    SimulationDiverged,
    SingularConfiguration,
    UnknownName,
    UnreachablePose,
)
from .inertia import LinkInertiaReport, check_inertias
from .payload import Payload, PayloadComparison, composite_vs_thesis
from .robot import EXAMPLE_ROBOTS, Robot, load_example_robot, load_irb120

__version__ = "0.1.0"

__all__ = [
    "DHChain",
    "dh_angles_from_q",
    "q_from_dh_angles",
    "Irb120AdaptError",
    "InvalidInput",
    "InvalidParameter",
    "InvalidRotation",
    "JointLimitViolation",
    "NonPhysicalInertia",
    "SimulationDiverged",
    "SingularConfiguration",
    "UnknownName",
    "UnreachablePose",
    "LinkInertiaReport",
    "check_inertias",
    "EXAMPLE_ROBOTS",
    "Payload",
    "PayloadComparison",
    "composite_vs_thesis",
    "Robot",
    "load_example_robot",
    "load_irb120",
]
