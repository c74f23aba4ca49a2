"""The self-contained HTML page: Meshcat's static export with the animation embedded.

The page is what meshcat-python's ``Visualizer.static_html()`` produces (the
viewer's ``main.min.js`` with three.js inlined, then the scene's drawing
commands), built through the ordinary Meshcat API (``set_object``,
``set_transform``, ``meshcat.animation.Animation``, ``set_animation``) on a
:class:`RecordingWindow`: a stand-in for Meshcat's server connection that keeps
the scene tree the way the server does, so no server process, port or network
is needed.  Compared with the server's export the page differs in three ways:

- the commands are applied synchronously, in order, as soon as the page loads
  (the server's export decodes each one through an asynchronous ``fetch`` of a
  ``data:`` URL), so the first frame drawn is already the requested one;
- the page can open at a given trajectory time, paused: ``write_html(...,
  start_time=T)`` or the URL fragment ``#t=T`` (add ``&play`` to play on from
  there);
- an overlay (top left) shows the trajectory time, the playback speed and, for
  each trajectory, its name, colour and current contact phase.

The animation runs at ``fps`` frames per second of playback; its clock is the
trajectory's time divided by ``speed`` (0.25 plays at a quarter of real time).
Meshcat's own controls (top right, "Open Controls" > Animations) play, pause,
scrub the time and change the time scale.
"""

from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..trajectory import atomic_write

FPS = 60.0


class RecordingWindow:
    """Records Meshcat commands into a scene tree as the Meshcat server would, and writes the static page."""

    def __init__(self):
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.web_url = None
        self.zmq_url = None
        self.page_options: dict = {}

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "set_animation":
            self.animation = packed
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ValueError(f"RecordingWindow: unsupported meshcat command {kind!r}")

    def commands(self) -> list[bytes]:
        """The scene as msgpack command blobs, parents first, the animation last."""
        from meshcat.servers.tree import walk

        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        return static_page(self.commands(), **self.page_options)

    def connect_zmq(self):  # the Visualizer API never needs these here
        pass

    def close(self):
        pass


def _viewer_js() -> str:
    import meshcat

    return (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


def _script_json(obj) -> str:
    return json.dumps(obj).replace("</", "<\\/")


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; background: linear-gradient(#eef3fa, #b9c6d8); }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#ollie-overlay {{ position: absolute; left: 10px; bottom: 8px; font: 14px/1.35 sans-serif; color: #111;
  background: rgba(255,255,255,0.72); padding: 6px 10px; border-radius: 4px; pointer-events: none; }}
#ollie-overlay .sw {{ display: inline-block; width: 10px; height: 10px; margin-right: 6px; border: 1px solid #333; }}
#ollie-overlay .hint {{ font-size: 11px; color: #444; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="ollie-overlay"></div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {commands};
  for (var i = 0; i < commands.length; i++) {{
    var bin = atob(commands[i]);
    var bytes = new Uint8Array(bin.length);
    for (var j = 0; j < bin.length; j++) bytes[j] = bin.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>
<script>
(function () {{
  var O = {options};
  var a = viewer.animator;
  var start = O.start_time, paused = O.paused;
  var m = /(?:^#|[#&])t=([-+0-9.eE]+)/.exec(window.location.hash);
  if (m) {{ start = parseFloat(m[1]); paused = !/(?:^#|[#&])play\\b/.test(window.location.hash); }}
  if (start !== null && a.actions.length) {{
    if (paused) a.pause();
    var tau = Math.max(0, Math.min(O.duration, start)) / O.speed;
    a.seek(tau);
    a.display_progress(tau);
  }}
  window.ollie = {{ options: O, start_time: start, paused: paused }};
  var box = document.getElementById("ollie-overlay");
  function phase(row, t) {{
    t = Math.min(t, row.duration);
    var name = row.phases.length ? row.phases[0][1] : "";
    for (var i = 0; i < row.phases.length; i++) if (row.phases[i][0] <= t + 1e-9) name = row.phases[i][1];
    return name;
  }}
  function esc(s) {{ return String(s).replace(/[&<>"]/g, function (c) {{ return {{"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"}}[c]; }}); }}
  var last = "";
  function tick() {{
    var tau = a.actions.length ? a.actions[0].time : 0;
    var t = Math.min(tau * O.speed, O.duration);
    var lines = ["<b>" + esc(O.title) + "</b> &nbsp; t = " + t.toFixed(3) + " s" + (O.speed !== 1 ? " &nbsp;(&times;" + O.speed + ")" : "")];
    for (var i = 0; i < O.trajectories.length; i++) {{
      var row = O.trajectories[i];
      lines.push('<span class="sw" style="background:' + row.color + '"></span>' + (O.trajectories.length > 1 ? (i + 1) + ": " : "") + esc(row.name) + " &mdash; <b>" + esc(phase(row, t)) + "</b>");
    }}
    lines.push('<span class="hint">' + esc(O.hint) + "</span>");
    var text = lines.join("<br>");
    if (text !== last) {{ box.innerHTML = text; last = text; }}
    window.requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
</body>
</html>
"""


def static_page(commands: list[bytes], title: str = "ollie-mb", options: dict | None = None) -> str:
    """The standalone page: the Meshcat viewer (inlined), ``commands`` applied at load, then the overlay script."""
    opts = {"title": title, "speed": 1.0, "duration": 0.0, "start_time": None, "paused": False, "trajectories": [],
            "hint": "drag: orbit, wheel: zoom; Open Controls > Animations: play / pause / time"}
    opts.update(options or {})
    blobs = [base64.b64encode(c).decode("ascii") for c in commands]
    return _PAGE.format(title=html.escape(title), viewer_js=_viewer_js(), commands=_script_json(blobs),
                        options=_script_json(opts))


def _compress(anim) -> None:
    """Drop keyframes equal to both neighbours (constant stretches keep their ends)."""
    for clip in anim.clips.values():
        for track in clip.tracks.values():
            fr, vals = track.frames, track.values
            if len(fr) < 3:
                continue
            keep_f, keep_v = [fr[0]], [vals[0]]
            for i in range(1, len(fr) - 1):
                if not (vals[i] == vals[i - 1] and vals[i] == vals[i + 1]):
                    keep_f.append(fr[i])
                    keep_v.append(vals[i])
            keep_f.append(fr[-1])
            keep_v.append(vals[-1])
            track.frames, track.values = keep_f, keep_v


def _rounded(values, nd: int = 5) -> list[float]:
    return [round(float(v), nd) for v in values]


def build_animation(scene, vis, speed: float = 1.0, fps: float = FPS):
    """A ``meshcat.animation.Animation`` of ``scene`` at ``fps`` frames per playback second."""
    from meshcat.animation import Animation

    anim = Animation(default_framerate=fps)
    n = check_frames(scene.duration, speed, fps)
    for k in range(n + 1):
        t = min(k * speed / fps, scene.duration)
        frame = anim.at_frame(vis, k)
        for path, kind, value in scene.items(t):
            node = frame[path]
            if kind == "transform":
                m = np.array(value, float)
                m[:3, 3] = np.round(m[:3, 3], 5)
                node.set_transform(m)
            elif kind in ("position", "scale"):
                node.set_property(kind, "vector3", _rounded(value))
            elif kind == "visible":
                node.set_property("visible", "boolean", bool(value))
    for clip in anim.clips.values():
        for track in clip.tracks.values():
            if track.jstype == "quaternion":
                track.values = [_rounded(v, 6) for v in track.values]
    _compress(anim)
    return anim, n


def write_html(trajs, path, schedule=None, speed: float = 1.0, *, overlay: bool = False, names=None,
               start_time: float | None = None, loop: bool = True, fps: float = FPS, title: str | None = None) -> Path:
    """Write one self-contained HTML page animating ``trajs`` (a list of :class:`~ollie_mb.trajectory.Trajectory`,
    or a :class:`~.scene.Scene` already built from them, whose ``schedule``/``overlay``/``names`` then apply).

    ``speed`` scales playback (0.25: a quarter of real time); ``overlay`` draws all
    trajectories in one place instead of side by side; ``start_time`` (s of
    trajectory time) opens the page paused there; ``loop`` repeats the
    animation.  The file is written atomically (a temporary file in the same
    folder, then renamed).  Returns the path.
    """
    import meshcat

    from ..trajectory import Trajectory
    from .scene import Scene

    if isinstance(trajs, Trajectory):
        trajs = [trajs]  # one trajectory: a list of one
    is_scene = hasattr(trajs, "items") and hasattr(trajs, "lanes")
    if not is_scene and (not isinstance(trajs, (list, tuple)) or not trajs
                         or not all(isinstance(t, Trajectory) for t in trajs)):
        raise TypeError(f"write_html: expected a Trajectory or a non-empty list of them; found "
                        f"{type(trajs).__name__}" + (f" of {', '.join(sorted({type(t).__name__ for t in trajs}))}"
                                                     if isinstance(trajs, (list, tuple)) and trajs else ""))
    speed = check_speed(speed)
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"{path}: cannot write the page: the folder {path.parent} does not exist")
    scene = trajs if hasattr(trajs, "items") and hasattr(trajs, "lanes") else Scene(trajs, schedule=schedule, overlay=overlay, names=names)
    check_frames(scene.duration, speed, fps)
    start_time = check_start_time(start_time, scene.duration)
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    scene.setup(vis)
    for p, kind, value in scene.items(0.0 if start_time is None else float(start_time)):
        if kind == "transform":
            vis[p].set_transform(np.asarray(value, float))
        else:
            vis[p].set_property(kind, value)
    anim, frames = build_animation(scene, vis, speed=speed, fps=fps)
    vis.set_animation(anim, play=True, repetitions=math.inf if loop else 1)
    sched = scene.lanes[0].traj.info.get("schedule_name") or "trajectory"
    heading = title or f"ollie-mb · {sched}"
    window.page_options = {
        "title": f"{heading}: " + ", ".join(l.name for l in scene.lanes),
        "options": {"title": heading, "speed": speed, "duration": scene.duration,
                    "start_time": None if start_time is None else float(start_time), "paused": start_time is not None,
                    "frames": frames + 1, "fps": fps, "trajectories": scene.phase_table()},
    }
    text = vis.static_html()
    try:
        atomic_write(path, text)
    except OSError as exc:
        raise InputError(f"{path}: cannot write the page: {exc.strerror or exc}") from None
    return path


MIN_SPEED, MAX_SPEED = 1e-3, 1e3  # playback speed factors (a 2 s trick then plays 33 min .. 2 ms)
MAX_FRAMES = 36_000  # frames of one HTML animation (10 min at 60 frames per second)


def check_speed(speed) -> float:
    try:
        speed = float(speed)
    except (TypeError, ValueError):
        raise InputError(f"--speed: expected a positive number, found {speed!r}") from None
    if not math.isfinite(speed) or speed <= 0:
        raise InputError(f"--speed: expected a positive number, found {speed!r}")
    if not MIN_SPEED <= speed <= MAX_SPEED:
        raise InputError(f"--speed: expected a factor from {MIN_SPEED:g} to {MAX_SPEED:g} times real time, found {speed:g}")
    return speed


def check_start_time(start_time, duration: float) -> float | None:
    """``--at``: a time (s) within the trajectory, or ``None``."""
    if start_time is None:
        return None
    try:
        t = float(start_time)
    except (TypeError, ValueError):
        raise InputError(f"--at: expected a time in seconds, found {start_time!r}") from None
    if not math.isfinite(t) or not 0.0 <= t <= duration:
        raise InputError(f"--at: expected a time from 0 to {duration:.4g} s (the trajectory's duration), found {t:g}")
    return t


def check_frames(duration: float, speed: float, fps: float = FPS) -> int:
    """The number of frames of an animation of ``duration`` s at ``speed``; at most :data:`MAX_FRAMES`."""
    n = duration * fps / speed
    if not math.isfinite(n) or n > MAX_FRAMES:
        raise InputError(f"--speed {speed:g}: the page would hold {n:.3g} frames ({duration:.3g} s played at x{speed:g}, "
                         f"{fps:g} per second); expected at most {MAX_FRAMES}: use --speed >= "
                         f"{duration * fps / MAX_FRAMES:.3g}")
    return max(1, int(math.ceil(n - 1e-9)))
