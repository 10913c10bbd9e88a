"""The Meshcat scene of one Robot: :class:`RobotViewer` (visuals, tool triad, payload sphere, tool paths)
and :func:`export_html`, its self-contained HTML playback.

Built on Pinocchio's :class:`pinocchio.visualize.MeshcatVisualizer` (it loads
``robot.visual_model`` into Meshcat) and on Meshcat's own animation clips
(three.js keyframe tracks, interpolated by the browser between frames).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ..exceptions import InvalidInput, InvalidParameter
from ._common import (
    _ACTUAL_COLOR,
    _DESIRED_COLOR,
    _OVERLAYS,
    _PAYLOAD_COLOR,
    DEFAULT_FPS,
    MAX_PATH_POINTS,
    STEEL_DENSITY,
    _meshcat,
    _write_atomic,
)
from .meshes import visual_model_from_meshes
from .motion import Playback, _finite_array, _frame_times, _interpolate_q, playback_from, tool_path
from .page import _legend, _SceneRecorder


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
