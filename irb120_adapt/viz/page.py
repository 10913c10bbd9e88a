"""The static page: a Meshcat window that records the scene, and the self-contained HTML that replays it.

``meshcat.Visualizer(window=_SceneRecorder())`` needs no server: the recorder
keeps the scene tree as Meshcat's server does, and :func:`_page` embeds
Meshcat's JavaScript bundle and the recorded commands in one HTML file that
opens from disk with no network. The template is this package's own.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

from ..exceptions import InvalidInput
from ._common import _ACTUAL_COLOR, _DESIRED_COLOR, _meshcat, _versions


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


def _legend(with_desired: bool) -> str:
    items = [f'<span style="color:#{_ACTUAL_COLOR:06x}">&#9632;</span> actual tool path']
    if with_desired:
        items.append(f'<span style="color:#{_DESIRED_COLOR:06x}">&#9632;</span> desired tool path')
    return '<div id="legend">' + " &nbsp; ".join(items) + "</div>"
