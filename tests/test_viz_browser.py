"""The exported playback in a real browser: headless Debian chromium takes
screenshots of playback.html opened from disk with every host name unresolvable.

The time shown is set through the page's ``#t=SECONDS`` hash, which pauses
Meshcat's animator and seeks it (``viewer.animator.seek``) before the first
frame is drawn. The arm is found by its orange colour, which neither the blue
gradient background, the grey grid nor the path colours have.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from irb120_adapt import Payload, viz

pytestmark = pytest.mark.browser

SIZE = (640, 480)
T0, T1 = 0.5, 2.5  # the motion's time stamps do not start at zero
Q_START = np.array([-0.7, 0.0, 0.0, 0.0, 0.6, 0.0])
Q_END = np.array([0.9, 0.5, -0.4, 0.5, 0.9, 1.0])


def _chromium() -> str | None:
    for name in ("/usr/bin/chromium", shutil.which("chromium"), shutil.which("chromium-browser")):
        if name and Path(name).is_file():
            return str(name)
    return None


CHROMIUM = _chromium()
if CHROMIUM is None:
    pytest.skip("Debian's chromium is not installed (apt-get install -y chromium)", allow_module_level=True)
Image = pytest.importorskip("PIL.Image", reason="Pillow is needed to read the screenshots")


def screenshot(url: str, out: Path, profile: Path, budget_ms: int = 3000, allow: str = "") -> np.ndarray:
    """Render ``url`` in headless chromium and return the picture as (H, W, 3) uint8.

    Every host name but ``allow`` resolves to nothing, so any network fetch fails.
    """
    rules = "MAP * ~NOTFOUND" + (f", EXCLUDE {allow}" if allow else "")
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--host-resolver-rules={rules}",
        f"--user-data-dir={profile}",
        f"--window-size={SIZE[0]},{SIZE[1]}",
        f"--virtual-time-budget={budget_ms}",
        f"--screenshot={out}",
        url,
    ]
    proc = subprocess.run(cmd, capture_output=True, timeout=25)
    assert out.is_file(), f"chromium wrote no screenshot (exit {proc.returncode}): {proc.stderr[-2000:]!r}"
    return np.asarray(Image.open(out).convert("RGB"))


def arm_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the orange (0.93, 0.45, 0.13) links under Meshcat's lights."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r > 110) & (g > 0.25 * r) & (g < 0.75 * r) & (b < 0.45 * r)


def _motion() -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(T0, T1, 201)  # 100 Hz
    s = (t - T0) / (T1 - T0)
    return t, Q_START + np.outer(s, Q_END - Q_START)


@pytest.fixture(scope="module")
def shots(irb120, tmp_path_factory):
    """Screenshots of the animation at its start and middle, and of a still scene at the middle pose."""
    folder = tmp_path_factory.mktemp("browser")
    t, q = _motion()
    anim = viz.RobotViewer(irb120)
    anim.play(t=t, q=q, paths=False)
    anim_html = anim.save_html(folder / "playback.html")
    t_mid = 0.5 * (T0 + T1)
    q_mid = np.array([np.interp(t_mid, t, q[:, j]) for j in range(6)])
    still = viz.RobotViewer(irb120)
    still.play(t=[0.0], q=[q_mid], paths=False)
    still_html = still.save_html(folder / "still.html")
    out = {}
    for key, url in (
        ("start", f"{anim_html.as_uri()}#t={T0}"),
        ("mid", f"{anim_html.as_uri()}#t={t_mid}"),
        ("still_mid", still_html.as_uri()),
    ):
        out[key] = screenshot(url, folder / f"{key}.png", folder / f"profile-{key}")
    return out


def test_the_arm_is_drawn(shots):
    img = shots["start"]
    assert img.shape == (SIZE[1], SIZE[0], 3)
    mask = arm_mask(img)
    assert mask.sum() > 3000, f"only {mask.sum()} arm pixels"
    rows, cols = np.nonzero(mask)
    # The arm stands in the middle of the default view and is a good part of its height.
    assert 0.25 * SIZE[0] < cols.mean() < 0.75 * SIZE[0]
    assert 0.1 * SIZE[1] < rows.mean() < 0.7 * SIZE[1]
    assert rows.max() - rows.min() > 0.25 * SIZE[1]


def test_two_times_give_different_pictures(shots):
    a, b = arm_mask(shots["start"]), arm_mask(shots["mid"])
    changed = (a ^ b).sum()
    assert changed > 0.2 * a.sum(), f"the arm moved by only {changed} pixels"


def test_the_paused_animation_shows_the_pose_of_that_time(shots):
    # The animation seeked to the middle of [T0, T1] and a still scene of q(t_mid) look the same.
    a, b = arm_mask(shots["mid"]), arm_mask(shots["still_mid"])
    assert (a ^ b).sum() < 0.03 * b.sum(), f"{(a ^ b).sum()} of {b.sum()} arm pixels differ"
    start = arm_mask(shots["start"])
    assert (start ^ b).sum() > 10 * max(1, (a ^ b).sum())


def test_the_full_scene_with_paths_and_payload_renders(irb120, tmp_path):
    robot = irb120.with_payload(Payload.sphere(1.5, 0.04))
    t, q = _motion()
    html = viz.export_html(robot, t=t, q=q, q_ref=q + 0.03 * np.sin(4 * t)[:, None], path=tmp_path / "p.html")
    img = screenshot(f"{html.as_uri()}#t={T1}", tmp_path / "p.png", tmp_path / "profile")
    assert arm_mask(img).sum() > 3000
    r, g, b = (img[..., i].astype(int) for i in range(3))
    magenta = (r > 150) & (b > 150) & (g < 80)  # the actual tool path
    assert magenta.sum() > 20


def test_the_live_server_shows_the_arm(irb120, tmp_path):
    with viz.serve(irb120) as live:
        live.show(Q_END)
        img = screenshot(live.url, tmp_path / "live.png", tmp_path / "profile", budget_ms=4000, allow="127.0.0.1")
    assert arm_mask(img).sum() > 3000
