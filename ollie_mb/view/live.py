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
    from .export import check_speed
    from .scene import Scene

    speed = check_speed(speed)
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


def start_viewer(host: str = "127.0.0.1"):
    """A new ``meshcat.Visualizer`` with its own local server listening on ``host`` only (ask ``vis.url()``).

    The server is :mod:`ollie_mb.view.server` in a subprocess (Meshcat's own
    listens on every interface); :func:`_stop_server` ends it.
    """
    import atexit
    import os
    import subprocess
    import sys

    import meshcat

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(__import__("pathlib").Path(__file__).resolve().parents[2])]
                                        + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    proc = subprocess.Popen([sys.executable, "-u", "-m", "ollie_mb.view.server", "--host", host],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True)
    atexit.register(lambda: proc.poll() is None and (proc.kill(), proc.wait()))
    zmq_url = None
    while zmq_url is None:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        if line.startswith("zmq_url="):
            zmq_url = line.split("=", 1)[1]
        elif proc.poll() is not None:
            err = proc.stderr.read().decode("utf-8", "replace").strip().splitlines()
            from ..errors import InputError

            raise InputError(f"--host {host}: the viewer's server could not start"
                             + (f": {err[-1]}" if err else f" (exit code {proc.returncode})"))
    if zmq_url.startswith("tcp://0.0.0.0:"):
        zmq_url = zmq_url.replace("0.0.0.0", "127.0.0.1", 1)
    with contextlib.redirect_stdout(io.StringIO()):
        vis = meshcat.Visualizer(zmq_url=zmq_url)
    vis.window.server_proc = proc
    return vis


def serve(trajs, speed: float = 1.0, loop: bool = True, *, schedule=None, overlay: bool = False, names=None,
          out=print, host: str = "127.0.0.1") -> int:
    """Start a viewer, print its URL, play (looping or once) and keep serving until Ctrl-C; returns 0."""
    from .scene import Scene

    scene = Scene(trajs, schedule=schedule, overlay=overlay, names=names)
    vis = start_viewer(host)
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
