"""Watch a solved trick: live in a Meshcat viewer, or as one self-contained HTML page.

``ollie-mb view DIR [DIR ...]`` (:mod:`ollie_mb.cli.view`) reads trajectory folders (``trajectory.csv`` +
``solution.json``), loads each one's model from the URDF/xacro the solve used,
and either

- serves a live Meshcat viewer (a local server; the command prints its URL)
  and plays the motion at ``--speed`` times real time, looping, until Ctrl-C; or
- with ``--html FILE``, writes one HTML page that plays the animation in a
  browser with no server and no network (Meshcat's static export).

Several folders are drawn side by side (along x) or, with ``--overlay``, in one
place; each is then tinted with its own colour.  Contact forces are green
arrows (0.5 mm per N), and the current contact phase is written above each
board.  The drawing conventions are in :mod:`ollie_mb.view.scene`, the page in
:mod:`ollie_mb.view.export`, live playback in :mod:`ollie_mb.view.live`.

Library use: :func:`write_html` (also behind ``ollie-mb solve --html FILE``),
:func:`play` (stream to any ``meshcat.Visualizer``), :class:`Scene`.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from .export import RecordingWindow, build_animation, static_page, write_html
from .live import play, serve, start_viewer
from .scene import FORCE_SCALE, Scene

__all__ = ["read_trajectories", "write_html", "play", "serve", "start_viewer", "Scene", "RecordingWindow",
           "build_animation", "static_page", "FORCE_SCALE"]


def read_trajectories(dirs: list[str]):
    """The :class:`~ollie_mb.trajectory.Trajectory` of each folder, with a clear error for a bad one."""
    from ..trajectory import Trajectory

    out = []
    for d in dirs:
        p = Path(d)
        if not p.exists():
            raise InputError(f"{d}: no such folder (expected a trajectory folder holding trajectory.csv and solution.json)")
        if not p.is_dir():
            raise InputError(f"{d}: not a folder (expected a trajectory folder holding trajectory.csv and solution.json)")
        out.append(Trajectory.read(p))
    return out
