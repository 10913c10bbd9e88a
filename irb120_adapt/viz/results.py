"""Result files: a motion with its robot and payload in one ``.npz`` (format in the package docstring)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .._io import atomic_path as _atomic_file
from ..exceptions import InvalidInput, InvalidResultFile, MissingFile
from ._common import _versions
from .motion import Playback, playback_from
from .scene import payload_radius


def save_result(
    robot: Any,
    path: Path | str,
    source: Any = None,
    *,
    t: npt.ArrayLike | None = None,
    q: npt.ArrayLike | None = None,
    q_ref: npt.ArrayLike | None = None,
    p_tool: npt.ArrayLike | None = None,
    p_tool_ref: npt.ArrayLike | None = None,
    **extra: npt.ArrayLike | str | float,
) -> Path:
    """Write a playback result ``.npz`` (the format :func:`load_result` reads), atomically.

    Args:
        robot: The Robot that moved: its ``name`` (``irb120`` or an
            :data:`~irb120_adapt.robot.EXAMPLE_ROBOTS` name) and its payload
            (mass, centre of mass, sphere radius) are stored with the motion.
        path: Output file (``.npz`` is appended if missing).
        source: A SimResult, Trajectory, ... (see :func:`playback_from`), or None.
        t, q, q_ref, p_tool, p_tool_ref: Explicit arrays (see :func:`playback_from`).
        **extra: More arrays to store (ignored by the loader), e.g. ``tau``.

    The file also records the package versions that wrote it (``versions``).
    """
    pb = playback_from(robot, source, t=t, q=q, q_ref=q_ref, p_tool=p_tool, p_tool_ref=p_tool_ref)
    arrays: dict[str, Any] = {"t": pb.t, "q": pb.q, "robot": str(robot.name), "versions": _versions()}
    for name in ("q_ref", "p_tool", "p_tool_ref"):
        if getattr(pb, name) is not None:
            arrays[name] = getattr(pb, name)
    payload = getattr(robot, "payload", None)
    if payload is not None and float(payload.mass) > 0.0:
        arrays.update(
            payload_mass=float(payload.mass),
            payload_com=np.asarray(payload.com, dtype=float),
            payload_radius=payload_radius(payload),
        )
    arrays.update(extra)
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    with _atomic_file(path, suffix=".tmp.npz") as tmp:  # np.savez appends .npz to any other name
        np.savez_compressed(tmp, **arrays)
    return path


@dataclass(frozen=True, eq=False)
class _ResultFile:
    playback_arrays: dict[str, np.ndarray]
    robot_name: str
    payload: dict[str, Any]


def _read_result(path: Path | str) -> _ResultFile:
    path = Path(path)
    if not path.exists():
        raise MissingFile(f"result file {str(path)!r} does not exist")
    if path.is_dir():
        raise InvalidResultFile(f"result {str(path)!r} is a folder; expected an .npz file with arrays t and q")
    try:
        loaded = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise InvalidResultFile(f"{str(path)!r} is not an .npz result file (arrays t and q): {exc}") from exc
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise InvalidResultFile(f"{str(path)!r} holds one array; expected an .npz file with arrays t and q")
    try:
        with loaded as archive:
            arrays = {k: np.asarray(archive[k]) for k in archive.files}
    except (ValueError, OSError, EOFError) as exc:
        raise InvalidResultFile(f"{str(path)!r} is not a readable .npz result file: {exc}") from exc
    missing = [k for k in ("t", "q") if k not in arrays]
    if missing:
        raise InvalidResultFile(
            f"{str(path)!r} has no array {' or '.join(missing)}; it holds {sorted(arrays)} "
            "(a result needs t (N,) [s] and q (N, nq) [rad])"
        )
    name = str(arrays["robot"]) if "robot" in arrays else "irb120"
    payload: dict[str, Any] = {k: arrays[k] for k in ("payload_mass", "payload_com", "payload_radius") if k in arrays}
    keep = ("t", "q", "q_ref", "p_tool", "p_tool_ref")
    return _ResultFile({k: arrays[k] for k in keep if k in arrays}, name, payload)


def _result_robot(result: _ResultFile) -> Any:
    from ..robot import load_example_robot, load_irb120

    robot = load_irb120() if result.robot_name == "irb120" else load_example_robot(result.robot_name)
    if "payload_mass" in result.payload and float(result.payload["payload_mass"]) > 0.0:
        from ..robot import Payload

        com = result.payload.get("payload_com", np.zeros(3))
        radius = float(result.payload.get("payload_radius", 0.0))
        robot = robot.with_payload(Payload.sphere(float(result.payload["payload_mass"]), radius, com))
    return robot


def load_result(path: Path | str, robot: Any = None) -> Playback:
    """Read a playback result ``.npz`` and check it against ``robot``.

    Args:
        path: The file (format in :mod:`irb120_adapt.viz`).
        robot: The Robot; default the one the file names (``robot``, default irb120).

    Raises:
        MissingFile: The file does not exist.
        InvalidResultFile: It is not an ``.npz`` with ``t`` and ``q``, or its
            arrays do not fit the robot.
    """
    return _load(path, robot)[1]


def _load(path: Path | str, robot: Any = None) -> tuple[Any, Playback]:
    """:func:`load_result`, with the Robot it was checked against (the file's own by default)."""
    result = _read_result(path)
    robot = _result_robot(result) if robot is None else robot
    try:
        return robot, playback_from(robot, result.playback_arrays)
    except InvalidInput as exc:
        raise InvalidResultFile(f"{str(path)!r}: {exc}") from exc
