"""Live playback in a Meshcat viewer (a local server; open its URL in a browser).

:func:`play` streams a :class:`~.scene.Scene` to a ``meshcat.Visualizer`` in
real time times ``speed``, once or looping; it sends only what changed since the
previous frame.  :func:`serve` starts the viewer, prints its URL, and plays until
Ctrl-C.
"""

from __future__ import annotations

import contextlib
import io
import signal
import time

import numpy as np

FPS = 60.0


class _Sender:
    """Sends scene items to a visualizer, skipping values equal to the last ones sent."""

    def __init__(self, vis):
        self.vis = vis
        self.last: dict = {}

    def send(self, items) -> int:
        sent = 0
        for path, kind, value in items:
            key = (path, kind)
            if kind == "transform":
                value = np.asarray(value, float)
                prev = self.last.get(key)
                if prev is not None and np.array_equal(prev, value):
                    continue
                self.vis[path].set_transform(value)
            else:
                if self.last.get(key) == value:
                    continue
                self.vis[path].set_property(kind, value)
            self.last[key] = value
            sent += 1
        return sent


def play(vis, trajs, speed: float = 1.0, loop: bool = False, *, scene=None, schedule=None, overlay: bool = False,
         names=None, fps: float = FPS, clock=time.monotonic, sleep=time.sleep, max_loops: int | None = None) -> int:
    """Play ``trajs`` in ``vis`` at ``speed`` times real time; returns the number of frames shown.

    ``scene`` (a :class:`~.scene.Scene` already set up in ``vis``) skips building
    and sending the geometry.  With ``loop`` the playback repeats until
    interrupted (or ``max_loops`` times).  ``clock`` and ``sleep`` can be replaced
    to play without waiting (tests).
    """
    from .export import _check_speed
    from .scene import Scene

    speed = _check_speed(speed)
    if scene is None:
        scene = Scene(trajs, schedule=schedule, overlay=overlay, names=names)
        scene.setup(vis)
    sender = _Sender(vis)
    frames = 0
    loops = 0
    while True:
        start = clock()
        k = 0
        while True:
            t = (clock() - start) * speed
            done = t >= scene.duration
            sender.send(scene.items(min(t, scene.duration)))
            frames += 1
            k += 1
            if done:
                break
            wait = start + k / fps - clock()
            if wait > 0:
                sleep(wait)
        loops += 1
        if not loop or (max_loops is not None and loops >= max_loops):
            return frames
        sleep(min(0.5, 1.0 / speed))  # a short pause on the final pose before repeating


def start_viewer():
    """A new ``meshcat.Visualizer`` with its own local server (its banner suppressed; ask ``vis.url()``)."""
    import meshcat

    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer()


def serve(trajs, speed: float = 1.0, loop: bool = True, *, schedule=None, overlay: bool = False, names=None,
          out=print) -> int:
    """Start a viewer, print its URL, play (looping or once) and keep serving until Ctrl-C; returns 0."""
    from .scene import Scene

    scene = Scene(trajs, schedule=schedule, overlay=overlay, names=names)
    vis = start_viewer()
    try:
        scene.setup(vis)
        out(f"Meshcat viewer: {vis.url()}  (open it in a browser; Ctrl-C to stop)", flush=True)
        if loop:
            play(vis, trajs, speed, loop=True, scene=scene)
        else:
            out("waiting for a browser to connect ...", flush=True)
            vis.wait()
            play(vis, trajs, speed, loop=False, scene=scene)
            out("played once; still serving the final pose (Ctrl-C to stop)", flush=True)
            while True:
                time.sleep(3600)
    except KeyboardInterrupt:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not break the clean-up
        try:
            out("stopped", flush=True)
            _stop_server(vis)
        finally:
            signal.signal(signal.SIGINT, previous)
        return 0
    finally:
        _stop_server(vis)


def _stop_server(vis) -> None:
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait()
