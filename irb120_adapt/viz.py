"""Meshcat playback of a Robot: live in the browser or as one self-contained HTML file.

Built on Pinocchio's :class:`pinocchio.visualize.MeshcatVisualizer` (it loads
``robot.visual_model`` into Meshcat) and on Meshcat's own animation clips
(three.js keyframe tracks, interpolated by the browser between frames).

* :class:`RobotViewer` shows a configuration (``show``) or plays a motion
  (``play``) with its real time stamps, draws the desired and actual tool
  paths as lines, the tool frame as a triad and ``robot.payload`` as a sphere.
* :func:`export_html` writes a static HTML file: the Meshcat JavaScript
  bundle shipped inside the ``meshcat`` package and every scene command are
  embedded, so the file opens from disk in any browser, with no server and no
  network. Append ``#t=1.25`` to its URL to open it paused at t = 1.25 s.
* :func:`serve` starts Meshcat's ZeroMQ/websocket server on localhost and
  returns a :class:`LiveViewer` (``.url``) that mirrors the same commands.
* :func:`playback` / :func:`playback_main` are the ``irb120-adapt playback
  RESULT [--serve] [--html OUT]`` command.

Frame rate: a motion sampled faster than ``fps`` (default 30 frames/s) is
resampled to ``fps`` (linear interpolation of q, plus the final sample), one
keyframe per frame; a slower one keeps its own time stamps. The tool paths are
drawn from the full-rate samples (at most ``MAX_PATH_POINTS`` points).

Real meshes: :func:`visual_model_from_meshes` builds the visual model from a
folder with one mesh per link named after the link (the public ROS-Industrial
``abb_irb120_support`` meshes ``meshes/irb120_3_58/visual/base_link.stl``,
``link_1.stl`` ... ``link_6.stl``); without it the URDF's primitives are used.

``meshcat`` is imported only inside the functions that need it; a missing
install raises :class:`MissingDependency` with the pip command.

Result files (written by :func:`save_result`, read by :func:`load_result`)
are ``.npz`` archives with ``t`` (N,) [s] and ``q`` (N, nq) [rad], optionally
``q_ref`` (N, nq) [rad], ``p_tool`` (N, 3) and ``p_tool_ref`` (M, 3) [m, base
frame], ``robot`` (``irb120`` or an example-robot-data name; default irb120),
``payload_mass`` [kg], ``payload_com`` (3,) [m, payload frame],
``payload_radius`` [m] and ``versions``; other arrays are ignored.

Only the library calls of Meshcat and Pinocchio are used; the page template
and the recorder that replaces Meshcat's server for the static file are this
module's own.
"""

from __future__ import annotations

import argparse
import atexit
import base64
import contextlib
import io
import json
import math
import os
import queue
import socket
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ._validation import as_array
from .exceptions import InvalidInput, InvalidParameter, Irb120AdaptError

__all__ = [
    "MissingDependency",
    "MissingFile",
    "InvalidResultFile",
    "PortInUse",
    "Playback",
    "RobotViewer",
    "LiveViewer",
    "playback_from",
    "tool_path",
    "payload_radius",
    "visual_model_from_meshes",
    "export_html",
    "serve",
    "load_result",
    "save_result",
    "add_playback_arguments",
    "playback",
    "run_playback",
    "playback_main",
    "DEFAULT_FPS",
    "MAX_PATH_POINTS",
    "IRB120_MESH_SUBDIR",
]

#: Animation frame rate of the exported playback [frames/s].
DEFAULT_FPS = 30.0
#: Most points drawn per tool path (longer paths are decimated uniformly).
MAX_PATH_POINTS = 2000
#: Where the visual meshes sit inside a checkout of ``abb_irb120_support``.
IRB120_MESH_SUBDIR = Path("meshes") / "irb120_3_58" / "visual"
#: Density of a payload sphere whose size is not otherwise known (steel) [kg/m^3].
STEEL_DENSITY = 7850.0

_MESH_SUFFIXES = (".stl", ".dae", ".obj")
_DESIRED_COLOR = 0x00A000
_ACTUAL_COLOR = 0xD000D0
_PAYLOAD_COLOR = 0x606070
_OVERLAYS = "overlays"


class MissingDependency(Irb120AdaptError, ImportError):
    """An optional package (meshcat) is not installed; the message has the pip command."""


class MissingFile(Irb120AdaptError, FileNotFoundError):
    """A file or folder the caller named (result file, mesh folder) does not exist."""


class InvalidResultFile(InvalidInput):
    """A file exists but is not a playback result (wrong format or missing arrays)."""


class PortInUse(Irb120AdaptError, OSError):
    """The requested TCP port of the live viewer is already taken.

    Attributes:
        port: The port asked for.
    """

    def __init__(self, message: str, port: int):
        super().__init__(message)
        self.port = int(port)

    def __str__(self) -> str:
        return str(self.args[0])


def _meshcat() -> Any:
    try:
        with warnings.catch_warnings():  # meshcat 0.3 imports pyzmq's deprecated ioloop module
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation  # noqa: F401
            import meshcat.geometry  # noqa: F401
    except ImportError as exc:
        raise MissingDependency("irb120_adapt.viz needs meshcat (>= 0.3.2): pip install meshcat") from exc
    return meshcat


# --- the data shown -------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Playback:
    """A motion to show, in the robot's base frame.

    Attributes:
        t: Time stamps [s], shape (N,), strictly increasing.
        q: Actual (or planned) configurations [rad], shape (N, nq).
        q_ref: Reference configurations [rad], shape (N, nq), or None.
        p_tool: Actual tool-frame positions [m], shape (N, 3), or None
            (computed from ``q`` when drawn).
        p_tool_ref: Desired tool-frame positions [m], shape (M, 3), or None
            (computed from ``q_ref`` when drawn and ``q_ref`` is given).
    """

    t: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray | None = None
    p_tool: np.ndarray | None = None
    p_tool_ref: np.ndarray | None = None

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])


def _finite_array(x: npt.ArrayLike, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    """as_array, with the index of the first non-finite entry in the message."""
    try:
        raw = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} must be a numeric array, got {type(x).__name__}") from exc
    finite = np.isfinite(raw)
    if np.all(finite):
        return as_array(raw, shape, name)
    as_array(np.where(finite, raw, 0.0), shape, name)  # a wrong shape is reported first
    bad = tuple(int(i) for i in np.argwhere(~finite)[0])
    raise InvalidInput(f"{name} must be finite (no NaN or inf), got {raw[bad]} at index {bad}")


def _checked(robot: Any, t: Any, q: Any, q_ref: Any, p_tool: Any, p_tool_ref: Any) -> Playback:
    try:
        t_arr = np.asarray(t, dtype=float)
        q_arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"t and q must be numeric arrays: {exc}") from exc
    if t_arr.ndim != 1 or t_arr.size < 1:
        raise InvalidInput(f"t must have shape (N,) with N >= 1, got shape {t_arr.shape}")
    n = t_arr.size
    nq = int(robot.model.nq)
    if q_arr.ndim == 1 and n == 1:
        q_arr = q_arr[None, :]
    t_arr = _finite_array(t_arr, (n,), "t")
    q_arr = _finite_array(q_arr, (n, nq), "q")
    dt = np.diff(t_arr)
    if np.any(dt <= 0.0):
        i = int(np.argmax(dt <= 0.0))
        raise InvalidInput(
            f"t must be strictly increasing, got t[{i}] = {t_arr[i]:g} s, t[{i + 1}] = {t_arr[i + 1]:g} s"
        )
    qr = None if q_ref is None else _finite_array(q_ref, (n, nq), "q_ref")
    pt = None if p_tool is None else _finite_array(p_tool, (n, 3), "p_tool")
    ptr = None if p_tool_ref is None else _finite_array(p_tool_ref, (None, 3), "p_tool_ref")
    return Playback(t_arr, q_arr, qr, pt, ptr)


_REF_NAMES = ("q_ref", "q_des", "q_desired", "q_d", "qr")
_REF_OBJECTS = ("reference", "ref", "desired", "trajectory")
_TOOL_NAMES = ("p_tool", "p", "tool_path")  # SimResult.p: FK of q
_TOOL_REF_NAMES = ("p_tool_ref", "p_ref", "tool_path_ref", "p_tool_des")  # SimResult.p_ref: FK of q_ref


def _get(source: Any, name: str) -> Any:
    if isinstance(source, dict):
        return source.get(name)
    if hasattr(source, "files") and hasattr(source, "__getitem__"):  # an open np.load archive
        return source[name] if name in source.files else None
    return getattr(source, name, None)


def _first(source: Any, names: Sequence[str]) -> Any:
    for name in names:
        value = _get(source, name)
        if value is not None:
            return value
    return None


def _resample_reference(ref: Any, t: np.ndarray) -> np.ndarray | None:
    """A reference object with its own ``.t`` and ``.q``, interpolated onto t."""
    rt, rq = _get(ref, "t"), _get(ref, "q")
    if rt is None or rq is None:
        return None
    rt = np.asarray(rt, dtype=float)
    rq = np.asarray(rq, dtype=float)
    if rq.ndim != 2 or rt.shape != (rq.shape[0],):
        raise InvalidInput(f"reference t and q must have shapes (M,) and (M, nq), got {rt.shape} and {rq.shape}")
    if rt.shape == t.shape and np.allclose(rt, t):
        return rq
    return np.stack([np.interp(t, rt, rq[:, j]) for j in range(rq.shape[1])], axis=1)


def playback_from(
    robot: Any,
    source: Any = None,
    *,
    t: npt.ArrayLike | None = None,
    q: npt.ArrayLike | None = None,
    q_ref: npt.ArrayLike | None = None,
    p_tool: npt.ArrayLike | None = None,
    p_tool_ref: npt.ArrayLike | None = None,
) -> Playback:
    """Check a motion and return it as a :class:`Playback`.

    Args:
        robot: The Robot shown (gives nq).
        source: Anything with ``t`` (N,) and ``q`` (N, nq) as attributes or
            keys: a Trajectory, a SimResult, a dict, an ``np.load`` archive, a
            Playback. A reference is taken from ``q_ref`` / ``q_des`` /
            ``q_desired`` / ``q_d``, or from a ``reference`` / ``desired`` /
            ``trajectory`` attribute with its own ``t`` and ``q``
            (interpolated onto ``t``); tool paths from ``p_tool`` / ``p``
            (SimResult) and ``p_tool_ref`` / ``p_ref`` (SimResult) or the
            positions of ``T_ref`` (Trajectory). Keyword arrays override
            what ``source`` has.
        t: Time stamps [s], shape (N,), strictly increasing.
        q: Configurations [rad], shape (N, nq).
        q_ref: Reference configurations [rad], shape (N, nq).
        p_tool: Actual tool positions [m], shape (N, 3).
        p_tool_ref: Desired tool positions [m], shape (M, 3).

    Raises:
        InvalidInput: Missing t or q, wrong shapes, non-finite values, or t not
            strictly increasing.
    """
    if isinstance(source, Playback) and all(x is None for x in (t, q, q_ref, p_tool, p_tool_ref)):
        return _checked(robot, source.t, source.q, source.q_ref, source.p_tool, source.p_tool_ref)
    if source is not None:
        t = _get(source, "t") if t is None else t
        q = _get(source, "q") if q is None else q
    if t is None or q is None:
        what = "source" if source is not None else "arguments"
        raise InvalidInput(
            f"a playback needs t (N,) and q (N, nq); the {what} gave t={t is not None}, q={q is not None}"
        )
    try:
        t_arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"t must be a numeric array of shape (N,), got {t!r}") from exc
    if source is not None:
        if q_ref is None:
            q_ref = _first(source, _REF_NAMES)
        if q_ref is None:
            ref_obj = _first(source, _REF_OBJECTS)
            if ref_obj is not None and ref_obj is not source and t_arr.ndim == 1:
                q_ref = _resample_reference(ref_obj, t_arr)
        p_tool = _first(source, _TOOL_NAMES) if p_tool is None else p_tool
        p_tool_ref = _first(source, _TOOL_REF_NAMES) if p_tool_ref is None else p_tool_ref
        T_ref = _get(source, "T_ref")  # Trajectory: the Cartesian reference poses, (N, 4, 4)
        if p_tool_ref is None and T_ref is not None and np.ndim(T_ref) == 3:
            p_tool_ref = np.asarray(T_ref, dtype=float)[:, :3, 3]
    return _checked(robot, t, q, q_ref, p_tool, p_tool_ref)


def _frame_times(t: np.ndarray, fps: float) -> np.ndarray:
    """Keyframe times: t itself if it is no denser than fps, else a uniform fps grid plus t[-1]."""
    if t.size == 1:
        return t.copy()
    duration = t[-1] - t[0]
    if (t.size - 1) / duration <= fps * (1.0 + 1e-9):
        return t.copy()
    k = np.arange(0, int(math.floor(duration * fps + 1e-9)) + 1)
    grid = t[0] + k / fps
    if t[-1] - grid[-1] > 1e-9:
        grid = np.append(grid, t[-1])
    return grid


def _interpolate_q(model: Any, t: np.ndarray, q: np.ndarray, times: np.ndarray) -> np.ndarray:
    if times.shape == t.shape and np.array_equal(times, t):
        return q
    if model.nq == model.nv:
        return np.stack([np.interp(times, t, q[:, j]) for j in range(q.shape[1])], axis=1)
    # Quaternion (or other) joints: Pinocchio's interpolate on the Lie group.
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    s = np.clip((times - t[idx]) / (t[idx + 1] - t[idx]), 0.0, 1.0)
    return np.stack([pin.interpolate(model, q[i], q[i + 1], float(si)) for i, si in zip(idx, s, strict=True)])


def tool_path(robot: Any, q: npt.ArrayLike, frame_id: int | None = None) -> np.ndarray:
    """Positions of the tool frame (or ``frame_id``) in the base frame [m], shape (N, 3).

    Args:
        robot: The Robot.
        q: Configurations [rad], shape (N, nq).
        frame_id: Pinocchio frame id; default ``robot.tool_frame_id``.
    """
    qa = _finite_array(q, (None, int(robot.model.nq)), "q")
    fid = robot.tool_frame_id if frame_id is None else int(frame_id)
    data = robot.model.createData()
    out = np.empty((qa.shape[0], 3))
    for i, qi in enumerate(qa):
        pin.framesForwardKinematics(robot.model, data, qi)
        out[i] = data.oMf[fid].translation
    return out


def payload_radius(payload: Any, radius: float | None = None, density: float | None = None) -> float:
    """Radius of the sphere drawn for a payload [m].

    Args:
        payload: A Payload (``mass`` [kg], ``inertia`` (3, 3) [kg m^2]).
        radius: Use this radius [m] if given.
        density: Else a solid sphere of this density [kg/m^3] and the payload's mass.

    Without either, the solid sphere with the payload's mass and the mean
    principal moment (exact for ``Payload.sphere``: I = 2/5 m r^2), or, for a
    point mass, a steel sphere (:data:`STEEL_DENSITY`).
    """
    if radius is not None:
        r = float(radius)
        if not math.isfinite(r) or r <= 0.0:
            raise InvalidParameter(f"payload radius must be finite and > 0 m, got {radius!r}")
        return r
    mass = float(payload.mass)
    if density is not None:
        rho = float(density)
        if not math.isfinite(rho) or rho <= 0.0:
            raise InvalidParameter(f"payload density must be finite and > 0 kg/m^3, got {density!r}")
    else:
        inertia = np.asarray(getattr(payload, "inertia", np.zeros((3, 3))), dtype=float)
        mean_moment = float(np.trace(inertia)) / 3.0
        if mass > 0.0 and mean_moment > 0.0:
            return math.sqrt(2.5 * mean_moment / mass)
        rho = STEEL_DENSITY
    return (3.0 * mass / (4.0 * math.pi * rho)) ** (1.0 / 3.0)


_sphere_radius = payload_radius  # RobotViewer's arguments shadow the name


# --- real meshes ------------------------------------------------------------------------


def _find_mesh_folder(mesh_dir: Path, names: Sequence[str]) -> Path:
    for folder in (mesh_dir, mesh_dir / IRB120_MESH_SUBDIR):
        if any((folder / f"{n}{s}").is_file() for n in names for s in _MESH_SUFFIXES):
            return folder
    raise MissingFile(
        f"no link meshes in {str(mesh_dir)!r}: expected files named after the links "
        f"({', '.join(n + '.stl' for n in names)}) there or in {str(IRB120_MESH_SUBDIR)!r} below it "
        "(abb_irb120_support layout)"
    )


def visual_model_from_meshes(robot: Any, mesh_dir: Path | str, scale: float = 1.0) -> Any:
    """A ``pin.GeometryModel`` with one mesh per link, read from ``mesh_dir``.

    Every body of ``robot.model`` named ``N`` gets ``N.stl`` (or ``.dae``,
    ``.obj``) from the folder, placed at the link frame, coloured like the
    link's first primitive in ``robot.visual_model``. ``mesh_dir`` is the
    folder of the meshes or a checkout of ``abb_irb120_support`` (then
    ``meshes/irb120_3_58/visual`` is used).

    Args:
        robot: The Robot.
        mesh_dir: Folder of the meshes.
        scale: Mesh units to metres (1.0 for the ROS-Industrial meshes).

    Raises:
        MissingFile: The folder does not exist or has no mesh named after a link.
    """
    import coal  # a dependency of pin's Python wheels

    mesh_dir = Path(mesh_dir)
    if not mesh_dir.is_dir():
        raise MissingFile(f"mesh folder {str(mesh_dir)!r} does not exist")
    model = robot.model
    bodies = [(i, f) for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    folder = _find_mesh_folder(mesh_dir, [f.name for _, f in bodies])
    colors: dict[int, np.ndarray] = {}
    if robot.visual_model is not None:
        for go in robot.visual_model.geometryObjects:
            colors.setdefault(int(go.parentFrame), np.array(go.meshColor))
    loader = coal.MeshLoader()
    geom = pin.GeometryModel()
    for fid, frame in bodies:
        candidates = [folder / f"{frame.name}{suffix}" for suffix in _MESH_SUFFIXES]
        path = next((c for c in candidates if c.is_file()), None)
        if path is None:
            continue
        mesh = loader.load(str(path), np.full(3, float(scale)))
        go = pin.GeometryObject(f"{frame.name}_mesh", int(frame.parentJoint), fid, pin.SE3(frame.placement), mesh)
        go.meshPath = str(path)
        go.meshScale = np.full(3, float(scale))
        go.meshColor = colors.get(fid, np.array([0.93, 0.45, 0.13, 1.0]))
        geom.addGeometryObject(go)
    return geom


# --- the Meshcat window that records every command ----------------------------------------


class _SceneRecorder:
    """A meshcat window that keeps the scene (as the meshcat server does) and forwards commands.

    ``meshcat.Visualizer(window=recorder)`` then needs no server; ``static_html``
    embeds the recorded commands in one page.
    """

    def __init__(self, forward: Any = None):
        from meshcat.servers.tree import SceneTree

        self._new_tree = SceneTree
        self.tree = SceneTree()
        self.forward = forward
        self.web_url = getattr(forward, "web_url", None)
        self.page_options: dict[str, Any] = {}

    def send(self, command: Any) -> None:
        import umsgpack
        from meshcat.servers.tree import find_node

        lowered = command.lower()
        kind = lowered["type"]
        path = [p for p in lowered.get("path", "").split("/") if p]
        data = umsgpack.packb(lowered)
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = data
        elif kind == "set_object":
            node.object = data
            node.properties = []
        elif kind == "set_property":
            node.properties.append(data)
        elif kind == "set_animation":
            node.animation = data
        elif kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = self._new_tree()
        if self.forward is not None:
            self.forward.send(command)

    def commands(self) -> list[bytes]:
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def get_scene(self) -> str:
        return _page(self.commands(), **self.page_options)

    def get_image(self) -> Any:  # pragma: no cover - meshcat API completeness
        raise InvalidInput("images need a live viewer with a connected browser")


def _page(
    commands: list[bytes],
    title: str = "irb120_adapt playback",
    t0: float = 0.0,
    legend: str = "",
    camera: dict[str, list[float]] | None = None,
) -> str:
    """The static page: Meshcat's bundle inline, then the commands decoded synchronously in order."""
    bundle_path = Path(_meshcat().__file__).parent / "viewer" / "dist" / "main.min.js"
    bundle = bundle_path.read_text(encoding="utf-8").replace("</script", "<\\/script")
    encoded = json.dumps([base64.b64encode(c).decode("ascii") for c in commands])
    safe_title = title.replace("&", "&amp;").replace("<", "&lt;")
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<meta name="generator" content="{_versions()}">
<title>{safe_title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#legend {{ position: absolute; left: 8px; bottom: 8px; font: 13px sans-serif; color: #fff;
  background: rgba(0, 0, 0, 0.35); padding: 4px 8px; border-radius: 4px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{legend}
<script>
{bundle}
</script>
<script id="meshcat-commands" type="application/json">{encoded}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  const commands = JSON.parse(document.getElementById("meshcat-commands").textContent);
  for (const b64 of commands) {{
    const raw = atob(b64);
    const bytes = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }}
  const CAMERA = {json.dumps(camera)};
  if (CAMERA) {{
    // Meshcat rotates its scene to z up and its camera back to y up, so the camera and its
    // orbit controls work in three.js coordinates: (x, y, z) -> (x, z, -y).
    const t = CAMERA.target, e = CAMERA.eye;
    viewer.controls.target.set(t[0], t[2], -t[1]);
    viewer.camera.position.set(e[0], e[2], -e[1]);
    viewer.controls.update();
    viewer.set_dirty();
  }}
  const T0 = {t0!r};
  // "#t=1.5" pauses the animation at t = 1.5 s (time of the result).
  function seekFromHash() {{
    const m = /(?:^#|[#&])t=([-+0-9.eE]+)/.exec(window.location.hash);
    if (m && viewer.animator.actions.length > 0) {{
      const s = parseFloat(m[1]) - T0;
      viewer.animator.pause();
      viewer.animator.seek(s);
      viewer.animator.display_progress(s);
    }}
  }}
  window.addEventListener("hashchange", seekFromHash);
  seekFromHash();
}})();
</script>
</body>
</html>
"""


def _versions() -> str:
    """The package versions that make a file, for its header."""
    import importlib.metadata

    out = []
    for dist in ("irb120_adapt", "meshcat", "pin", "numpy"):
        try:
            out.append(f"{dist} {importlib.metadata.version(dist)}")
        except importlib.metadata.PackageNotFoundError:
            out.append(f"{dist} (not installed)")
    return ", ".join(out)


def _write_atomic(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


# --- the viewer -------------------------------------------------------------------------


def _reach(model: Any) -> float:
    return float(sum(np.linalg.norm(model.jointPlacements[j].translation) for j in range(1, model.njoints)))


class RobotViewer:
    """A Meshcat scene of one Robot: its visuals, tool triad, payload and tool paths.

    Without ``window`` the scene is only recorded (for :meth:`static_html`);
    :func:`serve` passes a live Meshcat window.

    Args:
        robot: The Robot (``model``, ``visual_model``, ``tool_frame_id``,
            ``payload`` and ``payload_frame_id``).
        mesh_dir: Folder of real link meshes (see :func:`visual_model_from_meshes`);
            default the robot's own visual model.
        payload_radius: Radius of the payload sphere [m] (default: see :func:`payload_radius`).
        payload_density: Density for the payload sphere [kg/m^3].
        triad_length: Length of the tool triad axes [m].
        camera_target: Point the camera orbits [m, base frame]; default
            0.4 reach above the base (reach: sum of the joint offsets).
        camera_eye: Camera position [m, base frame]; default in front and
            to the side, 0.9 reach away.
        window: A meshcat window to forward the commands to (internal).

    Raises:
        InvalidInput: The robot has no visual model.
        MissingDependency: meshcat is not installed.
    """

    def __init__(
        self,
        robot: Any,
        *,
        mesh_dir: Path | str | None = None,
        payload_radius: float | None = None,
        payload_density: float | None = None,
        triad_length: float = 0.08,
        camera_target: npt.ArrayLike | None = None,
        camera_eye: npt.ArrayLike | None = None,
        window: Any = None,
    ):
        meshcat = _meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        visual = visual_model_from_meshes(robot, mesh_dir) if mesh_dir is not None else robot.visual_model
        if visual is None:
            raise InvalidInput(f"robot {robot.name!r} has no visual_model to show")
        self.robot = robot
        self.recorder = _SceneRecorder(forward=window)
        self.meshcat = meshcat.Visualizer(window=self.recorder)
        self.pin_viz = MeshcatVisualizer(robot.model, None, visual)
        self.pin_viz.initViewer(viewer=self.meshcat)
        self.pin_viz.loadViewerModel(rootNodeName=robot.name)
        self._nodes = [
            (self.pin_viz.getViewerNodeName(go, pin.GeometryType.VISUAL), np.array(go.meshScale))
            for go in visual.geometryObjects
        ]
        self._overlay = self.meshcat[_OVERLAYS]
        self._overlay["tool_triad"].set_object(meshcat.geometry.triad(float(triad_length)))
        self._payload_offset: np.ndarray | None = None
        payload = getattr(robot, "payload", None)
        if payload is not None and float(payload.mass) > 0.0:
            r = _sphere_radius(payload, payload_radius, payload_density)
            material = meshcat.geometry.MeshPhongMaterial(color=_PAYLOAD_COLOR)
            self._overlay["payload"].set_object(meshcat.geometry.Sphere(r), material)
            self._payload_offset = np.array(payload.com, dtype=float)
        reach = _reach(robot.model)
        target = np.array([0.0, 0.0, 0.4 * reach]) if camera_target is None else np.asarray(camera_target, float)
        eye = target + reach * np.array([0.62, -0.58, 0.3]) if camera_eye is None else np.asarray(camera_eye, float)
        self.set_camera(target, eye)
        self.show(pin.neutral(robot.model))

    def set_camera(self, target: npt.ArrayLike, eye: npt.ArrayLike) -> None:
        """Place the camera at ``eye`` looking at ``target`` (both [m], base frame, z up)."""
        target = _finite_array(target, (3,), "camera target")
        eye = _finite_array(eye, (3,), "camera eye")
        # Meshcat 0.3's camera works in three.js's y-up frame, (x, y, z) -> (x, z, -y), and its
        # commands cannot move the orbit target off the origin: a live viewer looks at the
        # origin from eye - target; the static page also re-aims the orbit controls (see _page).
        d = eye - target
        camera = self.meshcat["/Cameras/default/rotated/<object>"]
        camera.set_property("position", [float(d[0]), float(d[2]), float(-d[1])])
        self.recorder.page_options["camera"] = {"target": target.tolist(), "eye": eye.tolist()}

    def _poses(self, q: np.ndarray, data: Any, gdata: Any) -> Iterator[tuple[str, np.ndarray, np.ndarray]]:
        """(node, T (4, 4), scale) of every animated node at configuration q."""
        model = self.robot.model
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, self.pin_viz.visual_model, gdata)
        for (name, scale), M in zip(self._nodes, gdata.oMg, strict=True):
            yield name, M.homogeneous, scale
        yield f"{_OVERLAYS}/tool_triad", data.oMf[self.robot.tool_frame_id].homogeneous, np.ones(3)
        if self._payload_offset is not None:
            T = data.oMf[self.robot.payload_frame_id] * pin.SE3(np.eye(3), self._payload_offset)
            yield f"{_OVERLAYS}/payload", T.homogeneous, np.ones(3)

    def show(self, q: npt.ArrayLike) -> None:
        """Show the robot at configuration q [rad], shape (nq,)."""
        qa = _finite_array(q, (int(self.robot.model.nq),), "q")
        data = self.robot.model.createData()
        gdata = self.pin_viz.visual_model.createData()
        for name, T, scale in self._poses(qa, data, gdata):
            M = T.copy()
            M[:3, :3] = M[:3, :3] * scale  # Meshcat takes mesh scale in the transform, as Pinocchio does
            self.meshcat[name].set_transform(M)

    def draw_path(self, name: str, points: npt.ArrayLike, color: int) -> None:
        """Draw a polyline through ``points`` [m], shape (N, 3), as overlay ``name``."""
        mg = _meshcat().geometry
        p = _finite_array(points, (None, 3), f"{name} points")
        if p.shape[0] > MAX_PATH_POINTS:
            keep = np.unique(np.linspace(0, p.shape[0] - 1, MAX_PATH_POINTS).round().astype(int))
            p = p[keep]
        if p.shape[0] < 2:
            return
        line = mg.Line(mg.PointsGeometry(p.T.astype(np.float32)), mg.LineBasicMaterial(color=color, linewidth=2))
        self._overlay[name].set_object(line)

    def play(
        self,
        source: Any = None,
        *,
        t: npt.ArrayLike | None = None,
        q: npt.ArrayLike | None = None,
        q_ref: npt.ArrayLike | None = None,
        p_tool: npt.ArrayLike | None = None,
        p_tool_ref: npt.ArrayLike | None = None,
        fps: float = DEFAULT_FPS,
        paths: bool = True,
        repetitions: int = 1,
    ) -> Playback:
        """Load a motion as a Meshcat animation with its real time stamps.

        Args:
            source: A Trajectory, SimResult, Playback, dict or npz archive
                (see :func:`playback_from`), or None with ``t`` and ``q``.
            t, q, q_ref, p_tool, p_tool_ref: Explicit arrays (see :func:`playback_from`).
            fps: Animation frame rate [frames/s], in (0, 240]; denser motions
                are resampled to it.
            paths: Draw the desired (green) and actual (magenta) tool paths.
            repetitions: How many times the browser plays it on load.

        Returns:
            The checked Playback.
        """
        fps = float(fps)
        if not math.isfinite(fps) or not 0.0 < fps <= 240.0:
            raise InvalidParameter(f"fps must be in (0, 240] frames/s, got {fps!r}")
        if int(repetitions) < 1:
            raise InvalidParameter(f"repetitions must be >= 1, got {repetitions!r}")
        pb = playback_from(self.robot, source, t=t, q=q, q_ref=q_ref, p_tool=p_tool, p_tool_ref=p_tool_ref)
        if paths:
            actual = pb.p_tool if pb.p_tool is not None else tool_path(self.robot, pb.q)
            self.draw_path("tool_path_actual", actual, _ACTUAL_COLOR)
            desired = pb.p_tool_ref
            if desired is None and pb.q_ref is not None:
                desired = tool_path(self.robot, pb.q_ref)
            if desired is not None:
                self.draw_path("tool_path_desired", desired, _DESIRED_COLOR)
            self.recorder.page_options["legend"] = _legend(desired is not None)
        self.recorder.page_options["t0"] = float(pb.t[0])
        self.show(pb.q[0])
        if pb.t.size > 1:
            self.meshcat.set_animation(self._animation(pb, fps), play=True, repetitions=int(repetitions))
        return pb

    def _animation(self, pb: Playback, fps: float) -> Any:
        anim_mod = _meshcat().animation
        times = _frame_times(pb.t, fps)
        qs = _interpolate_q(self.robot.model, pb.t, pb.q, times)
        frames = ((times - pb.t[0]) * fps).tolist()  # three.js keys are in frames, time = frame / fps
        data = self.robot.model.createData()
        gdata = self.pin_viz.visual_model.createData()
        positions: dict[str, list[list[float]]] = {}
        quaternions: dict[str, list[list[float]]] = {}
        scales: dict[str, np.ndarray] = {}
        for qk in qs:
            for name, T, scale in self._poses(qk, data, gdata):
                positions.setdefault(name, []).append(T[:3, 3].tolist())
                quaternions.setdefault(name, []).append(pin.Quaternion(T[:3, :3]).coeffs().tolist())  # x y z w
                scales[name] = scale
        anim = anim_mod.Animation(default_framerate=fps)
        for name in positions:
            tracks = {
                "position": anim_mod.AnimationTrack("position", "vector3", list(frames), positions[name]),
                "quaternion": anim_mod.AnimationTrack("quaternion", "quaternion", list(frames), quaternions[name]),
            }
            if not np.allclose(scales[name], 1.0):
                s = scales[name].tolist()
                tracks["scale"] = anim_mod.AnimationTrack("scale", "vector3", [frames[0], frames[-1]], [s, s])
            anim.clips[self.meshcat[name].path] = anim_mod.AnimationClip(tracks=tracks, fps=fps)
        return anim

    def static_html(self, title: str | None = None) -> str:
        """The scene as one self-contained HTML page (Meshcat's ``static_html``)."""
        self.recorder.page_options["title"] = title or f"{self.robot.name} playback (irb120_adapt)"
        return str(self.meshcat.static_html())

    def save_html(self, path: Path | str, title: str | None = None) -> Path:
        """Write :meth:`static_html` to ``path`` atomically and return the path."""
        return _write_atomic(Path(path), self.static_html(title))


def _legend(with_desired: bool) -> str:
    items = [f'<span style="color:#{_ACTUAL_COLOR:06x}">&#9632;</span> actual tool path']
    if with_desired:
        items.append(f'<span style="color:#{_DESIRED_COLOR:06x}">&#9632;</span> desired tool path')
    return '<div id="legend">' + " &nbsp; ".join(items) + "</div>"


def export_html(
    robot: Any,
    source: Any = None,
    path: Path | str = "playback.html",
    *,
    t: npt.ArrayLike | None = None,
    q: npt.ArrayLike | None = None,
    q_ref: npt.ArrayLike | None = None,
    p_tool: npt.ArrayLike | None = None,
    p_tool_ref: npt.ArrayLike | None = None,
    fps: float = DEFAULT_FPS,
    mesh_dir: Path | str | None = None,
    title: str | None = None,
    **viewer_options: Any,
) -> Path:
    """Write a self-contained HTML playback of a motion (no server, no network needed).

    Args:
        robot: The Robot.
        source: A Trajectory, SimResult, Playback, dict or npz archive, or None.
        path: Output file.
        t, q, q_ref, p_tool, p_tool_ref: Explicit arrays (see :func:`playback_from`);
            a single configuration (N = 1) gives a still scene.
        fps: Animation frame rate [frames/s].
        mesh_dir: Folder of real link meshes, or None for the URDF primitives.
        title: Page title.
        **viewer_options: Passed to :class:`RobotViewer` (camera, payload radius, ...).

    Returns:
        The path written. Open it with ``#t=SECONDS`` appended to the URL to
        show one instant, paused.
    """
    viewer = RobotViewer(robot, mesh_dir=mesh_dir, **viewer_options)
    viewer.play(source, t=t, q=q, q_ref=q_ref, p_tool=p_tool, p_tool_ref=p_tool_ref, fps=fps)
    return viewer.save_html(path, title)


# --- live server ------------------------------------------------------------------------

# Runs Meshcat's own bridge (tornado file server + websocket + ZeroMQ); tornado's
# listen() binds every interface by default, so it is pinned to the host asked for.
# The server stops by itself when the Python process that started it is gone.
_BRIDGE_SCRIPT = """
import sys
import tornado.web
host, port, zmq_port = sys.argv[1], sys.argv[2], sys.argv[3]
_listen = tornado.web.Application.listen
tornado.web.Application.listen = lambda self, p, address=host, **kw: _listen(self, p, address=address, **kw)
from meshcat.servers.zmqserver import ZMQWebSocketBridge
bridge = ZMQWebSocketBridge(
    zmq_url=("tcp://%s:%s" % (host, zmq_port)) if zmq_port else None,
    host=host,
    port=int(port) if port else None,
)
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
import os
import tornado.ioloop
parent = os.getppid()
def stop_if_orphaned():
    if os.getppid() != parent:
        bridge.ioloop.stop()
tornado.ioloop.PeriodicCallback(stop_if_orphaned, 1000).start()
bridge.run()
"""


def _check_port_free(host: str, port: int, what: str) -> None:
    if not 0 < int(port) < 65536:
        raise InvalidParameter(f"{what} port must be in 1..65535, got {port!r}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as tornado does, so TIME_WAIT is no conflict
        try:
            s.bind((host, int(port)))
        except OSError as exc:
            raise PortInUse(
                f"{what} port {port} on {host} is already in use ({exc.strerror}); "
                "choose another port or stop the program using it",
                int(port),
            ) from exc


class LiveViewer:
    """A running Meshcat server (a child process) with a :class:`RobotViewer` on it.

    Attributes:
        url: Address to open in a browser.
        zmq_url: ZeroMQ address the commands go to.
        viewer: The RobotViewer whose commands reach the browser.
    """

    def __init__(self, process: subprocess.Popen[bytes], url: str, zmq_url: str, viewer: RobotViewer):
        self.process = process
        self.url = url
        self.zmq_url = zmq_url
        self.viewer = viewer
        self._stderr: Any = None

    def show(self, q: npt.ArrayLike) -> None:
        """Show configuration q [rad] in the browser."""
        self.viewer.show(q)

    def play(self, source: Any = None, **kwargs: Any) -> Playback:
        """Play a motion in the browser (arguments of :meth:`RobotViewer.play`)."""
        return self.viewer.play(source, **kwargs)

    def save_html(self, path: Path | str) -> Path:
        """Write the current scene as a self-contained HTML file."""
        return self.viewer.save_html(path)

    def wait(self) -> None:
        """Block until Ctrl-C or until the server stops, then close."""
        try:
            while self.process.poll() is None:
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        """Stop the server process."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:  # pragma: no cover
                self.process.kill()
                self.process.wait()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _forward_lines(stream: Any, lines: queue.Queue[str]) -> None:
    """Pass the server's output lines on, and keep reading so it never blocks on a full pipe."""
    for raw in stream:
        lines.put(raw.decode("utf-8", "replace").strip())


def _start_bridge(host: str, port: int | None, zmq_port: int | None, timeout: float) -> tuple[Any, Any, str, str]:
    args = [sys.executable, "-u", "-c", _BRIDGE_SCRIPT, host, str(port or ""), str(zmq_port or "")]
    err = tempfile.TemporaryFile()
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=err, start_new_session=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=_forward_lines, args=(proc.stdout, lines), daemon=True).start()
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    while len(urls) < 2 and proc.poll() is None and time.monotonic() < deadline:
        with contextlib.suppress(queue.Empty):
            key, _, value = lines.get(timeout=0.05).partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
    if len(urls) == 2:
        return proc, err, urls["zmq_url"], urls["web_url"]
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    err.seek(0)
    message = err.read().decode("utf-8", "replace").strip()
    err.close()
    if "Address already in use" in message or "EADDRINUSE" in message:
        last = message.splitlines()[-1]
        raise PortInUse(f"a port of the Meshcat server on {host} is already in use: {last}", port or zmq_port or 0)
    why = message or f"no URL within {timeout:g} s"
    raise Irb120AdaptError(f"the Meshcat server did not start: {why}")


def serve(
    robot: Any,
    *,
    host: str = "127.0.0.1",
    port: int | None = None,
    zmq_port: int | None = None,
    open_browser: bool = False,
    timeout: float = 20.0,
    **viewer_options: Any,
) -> LiveViewer:
    """Start Meshcat's server on ``host`` and return a LiveViewer showing ``robot``.

    Args:
        robot: The Robot.
        host: Interface to listen on (default localhost only).
        port: HTTP port of the page; default the first free from 7000.
        zmq_port: ZeroMQ port of the commands; default the first free from 6000.
        open_browser: Open ``url`` in the default browser.
        timeout: How long to wait for the server to start [s].
        **viewer_options: Passed to :class:`RobotViewer` (``mesh_dir``, camera, ...).

    Raises:
        PortInUse: ``port`` or ``zmq_port`` is taken.
        MissingDependency: meshcat is not installed.
    """
    meshcat = _meshcat()
    for value, what in ((port, "HTTP"), (zmq_port, "ZeroMQ")):
        if value is not None:
            _check_port_free(host, value, what)
    proc, stderr, zmq_url, web_url = _start_bridge(host, port, zmq_port, timeout)
    try:
        from meshcat.visualizer import ViewerWindow

        with contextlib.redirect_stdout(io.StringIO()):  # ViewerWindow prints the URL itself
            window = ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
        window.web_url = web_url
        viewer = RobotViewer(robot, window=window, **viewer_options)
    except BaseException:
        proc.kill()
        proc.wait()
        stderr.close()
        raise
    live = LiveViewer(proc, web_url, zmq_url, viewer)
    live._stderr = stderr
    atexit.register(live.close)  # never leave the server behind
    if open_browser:
        meshcat.Visualizer.open(viewer.meshcat)
    return live


_serve = serve  # playback's ``serve`` flag shadows the name


# --- result files and the CLI -------------------------------------------------------------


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
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp.npz", dir=path.parent)
    os.close(fd)
    try:
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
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
    from .robot import load_example_robot, load_irb120

    robot = load_irb120() if result.robot_name == "irb120" else load_example_robot(result.robot_name)
    if "payload_mass" in result.payload and float(result.payload["payload_mass"]) > 0.0:
        from .robot import Payload

        com = result.payload.get("payload_com", np.zeros(3))
        radius = float(result.payload.get("payload_radius", 0.0))
        robot = robot.with_payload(Payload.sphere(float(result.payload["payload_mass"]), radius, com))
    return robot


def load_result(path: Path | str, robot: Any = None) -> Playback:
    """Read a playback result ``.npz`` and check it against ``robot``.

    Args:
        path: The file (format in the module docstring).
        robot: The Robot; default the one the file names (``robot``, default irb120).

    Raises:
        MissingFile: The file does not exist.
        InvalidResultFile: It is not an ``.npz`` with ``t`` and ``q``, or its
            arrays do not fit the robot.
    """
    result = _read_result(path)
    robot = _result_robot(result) if robot is None else robot
    try:
        return playback_from(robot, result.playback_arrays)
    except InvalidInput as exc:
        raise InvalidResultFile(f"{str(path)!r}: {exc}") from exc


def add_playback_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``playback`` arguments to ``parser`` (for a CLI sub-command)."""
    add = parser.add_argument
    add("result", type=Path, help="result file: .npz with t [s] and q [rad]; optional q_ref, p_tool, p_tool_ref")
    add("--html", type=Path, metavar="OUT", help="write a self-contained HTML playback to OUT")
    add("--serve", action="store_true", help="start the live Meshcat server, print its URL, run until Ctrl-C")
    add("--port", type=int, default=None, help="HTTP port of the live server (default: first free from 7000)")
    add("--host", default="127.0.0.1", help="interface of the live server (default 127.0.0.1)")
    add("--open", action="store_true", help="open the live viewer in the default browser")
    add("--fps", type=float, default=DEFAULT_FPS, help=f"animation frame rate [frames/s] (default {DEFAULT_FPS:g})")
    add("--mesh-dir", type=Path, default=None, help="folder of real link meshes (abb_irb120_support)")
    return parser


def playback(
    result: Path | str,
    *,
    html: Path | str | None = None,
    serve: bool = False,
    port: int | None = None,
    host: str = "127.0.0.1",
    open_browser: bool = False,
    fps: float = DEFAULT_FPS,
    mesh_dir: Path | str | None = None,
    out: Any = None,
) -> int:
    """Play a result file: write a static HTML file and/or serve it live until Ctrl-C.

    Args:
        result: The ``.npz`` result (format in the module docstring).
        html: Write a self-contained HTML playback here. Without ``html`` and
            ``serve`` it goes next to the result (``RESULT.html``).
        serve: Start the live Meshcat server, print its URL, block until Ctrl-C.
        port: HTTP port of the live server (default the first free from 7000).
        host: Interface of the live server.
        open_browser: Open the live viewer in the default browser.
        fps: Animation frame rate [frames/s].
        mesh_dir: Folder of real link meshes.
        out: Stream for the messages (default stdout).

    Returns:
        0. Errors are raised as typed exceptions (MissingFile, InvalidResultFile,
        PortInUse, MissingDependency).
    """
    out = sys.stdout if out is None else out
    result = Path(result)
    contents = _read_result(result)
    robot = _result_robot(contents)
    try:
        pb = playback_from(robot, contents.playback_arrays)
    except InvalidInput as exc:
        raise InvalidResultFile(f"{str(result)!r}: {exc}") from exc
    target = Path(html) if html is not None else (None if serve else result.with_suffix(".html"))
    if target is not None:
        start = time.perf_counter()
        written = export_html(robot, pb, target, fps=fps, mesh_dir=mesh_dir)
        kb = written.stat().st_size / 1024
        took = time.perf_counter() - start
        print(f"wrote {written} ({kb:.0f} kB, {pb.duration:.2f} s of motion, in {took:.2f} s)", file=out)
    if serve:
        live = _serve(robot, host=host, port=port, open_browser=open_browser, mesh_dir=mesh_dir)
        live.play(pb, fps=fps)
        print(f"Meshcat playback at {live.url}  (Ctrl-C to stop)", file=out, flush=True)
        live.wait()
    return 0


def run_playback(args: argparse.Namespace, out: Any = None) -> int:
    """:func:`playback` for arguments parsed by :func:`add_playback_arguments`."""
    return playback(
        args.result,
        html=args.html,
        serve=args.serve,
        port=args.port,
        host=args.host,
        open_browser=args.open,
        fps=args.fps,
        mesh_dir=args.mesh_dir,
        out=out,
    )


def playback_main(argv: Sequence[str] | str | os.PathLike[str] | None = None, **options: Any) -> int:
    """``irb120-adapt playback RESULT [--serve] [--html OUT] ...``; returns the exit status.

    Args:
        argv: Command-line arguments (default ``sys.argv[1:]``); they are
            parsed by :func:`add_playback_arguments`, and a typed error is
            printed as ``error: ...`` with exit status 2. A single path
            instead, with keyword ``options``, calls :func:`playback` directly
            and lets its typed errors propagate.
        **options: Keyword arguments of :func:`playback` (with a path only).
    """
    if isinstance(argv, (str, os.PathLike)):
        return playback(Path(argv), **options)
    if options:
        raise InvalidInput(f"playback_main takes keyword options only with a result path, got {sorted(options)}")
    parser = argparse.ArgumentParser(prog="irb120-adapt playback", description="Play a result in Meshcat.")
    add_playback_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run_playback(args)
    except Irb120AdaptError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(playback_main())
