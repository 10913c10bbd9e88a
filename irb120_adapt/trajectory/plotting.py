"""Figures of a trajectory like the thesis's: joints (Figs 6.6-6.8, 6.10-6.12), tool path (6.5, 6.9).

matplotlib is imported inside the functions, so the package works without it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import InvalidInput, MissingDependency
from .base import Trajectory

__all__ = ["plot_joint_trajectory", "plot_tool_path"]

_QUANTITIES = {
    "q": ("q", "joint position [rad]", "positions"),
    "qd": ("qd", "joint velocity [rad/s]", "velocities"),
    "qdd": ("qdd", "joint acceleration [rad/s$^2$]", "accelerations"),
}


def _pyplot() -> Any:
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
        raise MissingDependency("plotting needs matplotlib: pip install matplotlib") from exc
    return plt


def plot_joint_trajectory(
    traj: Trajectory,
    quantities: tuple[str, ...] = ("q", "qd", "qdd"),
    *,
    v_max: np.ndarray | None = None,
    title: str | None = None,
) -> Any:
    """Joint positions, velocities and accelerations against time, one panel each.

    Args:
        traj: The trajectory.
        quantities: Any of ``"q"``, ``"qd"``, ``"qdd"``, in panel order.
        v_max: Velocity limits [rad/s] to draw as dashed lines on the velocity panel.
        title: Figure title.

    Returns:
        The ``matplotlib.figure.Figure``.
    """
    bad = [x for x in quantities if x not in _QUANTITIES]
    if bad or not quantities:
        raise InvalidInput(f"quantities must be among {sorted(_QUANTITIES)}, got {list(quantities)}")
    plt = _pyplot()
    fig, axes = plt.subplots(len(quantities), 1, sharex=True, figsize=(8, 2.6 * len(quantities)), squeeze=False)
    for ax, name in zip(axes[:, 0], quantities, strict=True):
        attr, label, _ = _QUANTITIES[name]
        data = getattr(traj, attr)
        for j in range(traj.nv):
            ax.plot(traj.t, data[:, j], label=f"joint {j + 1}")
        if name == "qd" and v_max is not None:
            for j, v in enumerate(np.asarray(v_max)):
                ax.axhline(v, ls="--", lw=0.6, color=f"C{j}")
                ax.axhline(-v, ls="--", lw=0.6, color=f"C{j}")
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
    axes[0, 0].legend(ncol=min(traj.nv, 6), fontsize="small", loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title or f"{traj.kind} trajectory: joint " + ", ".join(_QUANTITIES[x][2] for x in quantities))
    fig.tight_layout()
    return fig


def plot_tool_path(traj: Trajectory, *, title: str | None = None, frames: int = 0) -> Any:
    """The 3-D path of the tool0 origin in the base frame [mm], like Figs 6.5 and 6.9.

    Args:
        traj: A trajectory with a Cartesian reference (``T_ref``).
        title: Figure title.
        frames: Draw this many tool z axes along the path (0 for none).

    Returns:
        The ``matplotlib.figure.Figure``.
    """
    if traj.T_ref is None:
        raise InvalidInput(f"this {traj.kind!r} trajectory has no Cartesian reference to plot")
    plt = _pyplot()
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    p = traj.T_ref[:, :3, 3] * 1000.0
    ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.5)
    ax.scatter(*p[0], marker="o", color="g", label="start")
    ax.scatter(*p[-1], marker="s", color="r", label="end")
    if frames > 0:
        for k in np.linspace(0, len(p) - 1, frames).astype(int):
            z = traj.T_ref[k, :3, 2] * 40.0
            ax.quiver(*p[k], *z, color="k", lw=0.6)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.legend(loc="best")
    ax.set_title(title or f"{traj.kind}: tool0 path in the base frame")
    return fig
