"""The exported page in a real browser: headless Chromium renders it from a file:// URL, offline.

Skipped when no Chromium is installed, unless ``CI`` is set: under CI the test
must run (and fails when Chromium is missing).  Install it with
``apt-get install -y chromium``.

The screenshots are checked for: not blank, the deck's red present, and the
scene different at two times of the animation, with the board higher in
flight than at rest.  Two times come from one page: ``write_html(...,
start_time=T)`` opens it paused mid-flight, and the URL fragment ``#t=0``
overrides that to the start.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
import subprocess

import numpy as np
import pytest

PIL = pytest.importorskip("PIL.Image")

# meshcat's import of its (unused here) zmq server warns about a pyzmq deprecation
pytestmark = pytest.mark.filterwarnings("ignore:zmq.eventloop.ioloop is deprecated:DeprecationWarning")

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def chromium_path() -> str | None:
    for name in CHROMIUM_NAMES:
        p = shutil.which(name)
        if p:
            return p
    return None


@pytest.fixture(scope="module")
def chromium():
    path = chromium_path()
    if path is None:
        if os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no"):
            pytest.fail("CI is set but no Chromium is installed (apt-get install -y chromium)")
        pytest.skip("no Chromium installed (apt-get install -y chromium)")
    return path


def screenshot(chromium: str, url: str, png, tmp_path, size=(800, 600), budget_ms: int = 3000) -> np.ndarray:
    """Render ``url`` headless (software WebGL, no network) and return the screenshot as an RGB array."""
    profile = tmp_path / f"profile-{png.stem}"
    profile.mkdir()
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-default-apps", "--mute-audio", f"--user-data-dir={profile}", f"--screenshot={png}",
           f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={budget_ms}", url]
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=180, env=env)
    assert r.returncode == 0 and png.exists(), f"chromium failed ({r.returncode}):\n{r.stderr[-3000:]}"
    return np.asarray(PIL.open(png).convert("RGB")).astype(int)


def _outside_overlay(mask: np.ndarray) -> np.ndarray:
    """Ignore the page's text overlay (bottom left; its colour swatch is the deck's red)."""
    mask = mask.copy()
    h, w = mask.shape
    mask[h - 120:, : w // 2 + 50] = False
    return mask


def red_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the deck's red (URDF 0.80 0.16 0.10, lit): red well above green and blue."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return _outside_overlay((r > 120) & (r > 2 * g) & (r > 2 * b))


def blue_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the rider's blue (0.13 0.40 0.85)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return _outside_overlay((b > 110) & (b > r + 60) & (b > g + 25))


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import solve
    from ollie_mb.view import write_html

    sch = load_schedule(None, {"knots": 10})
    traj = solve(sch)
    assert traj.success, traj.info.get("status")
    t_fly = 0.5 * (traj.phase_start_time("flight") + traj.phase_start_time("front_only")) - traj.t[0]
    out = tmp_path_factory.mktemp("page") / "ollie.html"
    write_html([traj], out, schedule=sch, start_time=t_fly)
    return out


def test_page_renders_the_board_and_moves(chromium, page, tmp_path):
    url = page.resolve().as_uri()
    fly = screenshot(chromium, url, tmp_path / "fly.png", tmp_path)
    rest = screenshot(chromium, url + "#t=0", tmp_path / "rest.png", tmp_path)
    for img in (fly, rest):
        assert img.shape == (600, 800, 3)
        # not blank: many colours, real contrast
        assert img.std() > 10
        assert len(np.unique(img.reshape(-1, 3) // 8, axis=0)) > 50
        # the deck's red and the rider's blue are drawn
        assert red_mask(img).sum() > 150, red_mask(img).sum()
        assert blue_mask(img).sum() > 300, blue_mask(img).sum()
    # the two times differ, and the board and rider are higher (smaller row) in flight than at rest
    changed = (np.abs(fly - rest).sum(axis=2) > 60).mean()
    assert changed > 0.003, changed
    rows = lambda mask: np.nonzero(mask)[0].mean()  # noqa: E731
    assert rows(red_mask(fly)) < rows(red_mask(rest)) - 15
    assert rows(blue_mask(fly)) < rows(blue_mask(rest)) - 15


@pytest.fixture(scope="module")
def pendulum_page(tmp_path_factory):
    """example-robot-data's mesh double pendulum swinging below z = 0 (no ROS_PACKAGE_PATH), paused at the start."""
    import numpy as np

    from ollie_mb.resources import _example_robot_data_dirs
    from ollie_mb.trajectory import Trajectory
    from ollie_mb.view import write_html

    urdf = next((Path(d) / "example-robot-data/robots/double_pendulum_description/urdf/double_pendulum.urdf"
                 for d in _example_robot_data_dirs()
                 if (Path(d) / "example-robot-data/robots/double_pendulum_description/urdf/double_pendulum.urdf").is_file()),
                None)
    assert urdf is not None, "example-robot-data (a dependency) has no double_pendulum.urdf here"
    os.environ.pop("ROS_PACKAGE_PATH", None)
    t = np.linspace(0.0, 1.0, 5)
    q = np.column_stack([np.linspace(np.pi - 1.0, np.pi + 1.0, 5), np.zeros(5)])  # hanging below its base at z = 0
    traj = Trajectory(joints=["joint1", "joint2"], controlled=[], t=t, phase=["swing"] * 5, q=q, v=np.zeros_like(q),
                      a=np.zeros_like(q), forces={}, info={"success": True, "status": "hand-made", "knots": 5,
                                                            "model": {"path": str(urdf), "args": {}}})
    out = tmp_path_factory.mktemp("pendulum") / "pendulum.html"
    write_html([traj], out, start_time=0.0)
    return out


def test_a_model_below_the_ground_shows_through_it(chromium, pendulum_page, tmp_path):
    """The ground is translucent: the pendulum hanging below z = 0 is seen to swing (an opaque ground hid it)."""
    url = pendulum_page.resolve().as_uri()
    start = screenshot(chromium, url, tmp_path / "start.png", tmp_path)
    end = screenshot(chromium, url + "#t=1", tmp_path / "end.png", tmp_path)
    changed = _outside_overlay(np.abs(start - end).sum(axis=2) > 25).sum()
    assert changed > 400, changed  # the rods (about 1000 pixels here); with GROUND_OPACITY = 1: none
