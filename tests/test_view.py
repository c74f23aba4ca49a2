"""``ollie-mb view`` without a browser: the static page, the scene, live playback, the command line.

A real (small) trajectory is solved once per module (10 knots per phase, about
a second) and written to a temporary folder, so the tests need no sample files.
"""

from __future__ import annotations

import base64
import json
import math
import os
import re
import stat

import numpy as np
import pytest

from ollie_mb import cli
from ollie_mb.trajectory import Trajectory

meshcat = pytest.importorskip("meshcat")
umsgpack = pytest.importorskip("umsgpack")

from ollie_mb.view import FORCE_SCALE, RecordingWindow, Scene, play, write_html  # noqa: E402
from ollie_mb.view.scene import ROOT  # noqa: E402

# meshcat's import of its zmq server warns about a pyzmq deprecation
pytestmark = pytest.mark.filterwarnings("ignore:zmq.eventloop.ioloop is deprecated:DeprecationWarning")


@pytest.fixture(scope="module")
def solved():
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import solve

    sch = load_schedule(None, {"knots": 10})
    traj = solve(sch)
    assert traj.success, traj.info.get("status")
    return sch, traj


@pytest.fixture(scope="module")
def folder(solved, tmp_path_factory):
    _, traj = solved
    return traj.write(tmp_path_factory.mktemp("traj") / "ollie10")


def page_commands(text: str) -> list[dict]:
    """The Meshcat commands embedded in a page written by write_html, decoded."""
    m = re.search(r"var commands = (\[.*?\]);", text, re.S)
    assert m, "no embedded commands"
    return [umsgpack.unpackb(base64.b64decode(b)) for b in json.loads(m.group(1))]


def page_options(text: str) -> dict:
    m = re.search(r"var O = (\{.*?\});\n", text, re.S)
    assert m, "no page options"
    return json.loads(m.group(1))


def animation(cmds: list[dict]) -> dict:
    """path -> {track name: (times in frames, values)} of the page's animation."""
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1
    out = {}
    for a in anims[0]["animations"]:
        out[a["path"]] = {t["name"]: ([k["time"] for k in t["keys"]], [k["value"] for k in t["keys"]]) for t in a["clip"]["tracks"]}
    return out


def board_path(lane: int = 0) -> str:
    return f"/meshcat/{ROOT}/traj{lane}/links/phi"


# ----------------------------------------------------------------------------- the page
def test_page_is_self_contained(solved, tmp_path):
    sch, traj = solved
    out = write_html([traj], tmp_path / "o.html", schedule=sch)
    assert out == tmp_path / "o.html"
    text = out.read_text()
    assert text.startswith("<!DOCTYPE html>")
    # nothing to fetch: no external script, stylesheet, image or frame
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)\s*=", text, re.I)
    assert not re.search(r"url\(\s*['\"]?https?:", text, re.I)
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", text))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls  # the only URL is an XML namespace name
    assert "MeshCat.Viewer" in text and "handle_command_bytearray" in text
    # written atomically: no temporary file left, readable like an ordinary file
    assert [p.name for p in tmp_path.iterdir()] == ["o.html"]
    assert out.stat().st_mode & stat.S_IRUSR


def test_page_embeds_the_animation(solved, tmp_path):
    sch, traj = solved
    text = write_html([traj], tmp_path / "o.html", schedule=sch, speed=1.0).read_text()
    cmds = page_commands(text)
    anim = animation(cmds)
    times, pos = anim[board_path()][".position"]
    fps = 60
    assert times[-1] / fps == pytest.approx(traj.duration, abs=1.5 / fps)
    z = np.array(pos)[:, 2]
    # the board pops from resting (CoM at d = 0.1 m) to the requested height at the middle knot
    assert z.max() - z.min() == pytest.approx(traj.info["apex"] - 0.1, abs=0.02)
    assert ".quaternion" in anim[board_path()]
    # the pole moves too, and the force arrows and phase labels are animated
    assert f"/meshcat/{ROOT}/traj0/links/theta" in anim
    assert anim[f"/meshcat/{ROOT}/traj0/force/front"][".visible"][1][0] is True
    assert any(v is False for v in anim[f"/meshcat/{ROOT}/traj0/force/front"][".visible"][1])
    labels = [p for p in anim if "/label/" in p]
    assert len(labels) == len(traj.phase_names)
    opts = page_options(text)
    assert [row[1] for row in opts["trajectories"][0]["phases"]] == traj.phase_names
    assert opts["speed"] == 1.0 and opts["start_time"] is None and opts["paused"] is False


def test_speed_stretches_the_timeline(solved, tmp_path):
    sch, traj = solved
    slow = animation(page_commands(write_html([traj], tmp_path / "s.html", schedule=sch, speed=0.25).read_text()))
    times = slow[board_path()][".position"][0]
    assert times[-1] / 60 == pytest.approx(traj.duration / 0.25, abs=2 / 60)


def test_start_time_opens_paused(solved, tmp_path):
    sch, traj = solved
    t = traj.phase_start_time("flight") + 0.05
    opts = page_options(write_html([traj], tmp_path / "o.html", schedule=sch, start_time=t).read_text())
    assert opts["start_time"] == pytest.approx(t) and opts["paused"] is True


def test_single_trajectory_keeps_the_urdf_colours(solved, tmp_path):
    sch, traj = solved
    cmds = page_commands(write_html([traj], tmp_path / "o.html", schedule=sch).read_text())
    colours = {c["path"].split("/")[-1]: c["object"]["materials"][0]["color"] for c in cmds
               if c["type"] == "set_object" and "/links/" in c["path"]}
    deck = (round(0.80 * 255) << 16) | (round(0.16 * 255) << 8) | round(0.10 * 255)
    assert colours["board_0"] == deck
    assert colours["rider_0"] == (round(0.13 * 255) << 16) | (round(0.40 * 255) << 8) | round(0.85 * 255)


def _lane_colours_and_offsets(cmds):
    colour, offset = {}, {}
    for c in cmds:
        m = re.fullmatch(rf"/meshcat/{ROOT}/traj(\d+)(/links/phi/board_0)?", c["path"])
        if not m:
            continue
        lane = int(m.group(1))
        if m.group(2) and c["type"] == "set_object":
            colour[lane] = c["object"]["materials"][0]["color"]
        if not m.group(2) and c["type"] == "set_transform":
            offset[lane] = np.array(c["matrix"]).reshape(4, 4).T[:3, 3]
    return colour, offset


def test_several_trajectories_side_by_side_and_tinted(solved, tmp_path):
    sch, traj = solved
    text = write_html([traj, traj, traj], tmp_path / "o.html", schedule=sch).read_text()
    cmds = page_commands(text)
    colour, offset = _lane_colours_and_offsets(cmds)
    assert sorted(colour) == [0, 1, 2]
    assert len(set(colour.values())) == 3  # each board its own tint
    assert (round(0.80 * 255) << 16) | (round(0.16 * 255) << 8) | round(0.10 * 255) not in colour.values()
    xs = sorted(o[0] for o in offset.values())
    assert min(np.diff(xs)) > 1.0  # lanes apart along x, wider than a deck
    anim = animation(cmds)
    assert all(board_path(i) in anim for i in range(3))
    opts = page_options(text)
    assert len(opts["trajectories"]) == 3 and len({r["color"] for r in opts["trajectories"]}) == 3


def test_overlay_draws_in_one_place(solved, tmp_path):
    sch, traj = solved
    cmds = page_commands(write_html([traj, traj], tmp_path / "o.html", schedule=sch, overlay=True).read_text())
    colour, offset = _lane_colours_and_offsets(cmds)
    assert len(set(colour.values())) == 2
    assert np.allclose(offset[0], offset[1])


def test_page_from_a_folder_finds_model_and_schedule(folder, tmp_path):
    """Without a schedule object, the model and the contact frames come from solution.json."""
    traj = Trajectory.read(folder)
    cmds = page_commands(write_html([traj], tmp_path / "o.html").read_text())
    anim = animation(cmds)
    assert f"/meshcat/{ROOT}/traj0/force/back" in anim


# ----------------------------------------------------------------------------- the scene
def test_scene_items_forces_and_phases(solved):
    sch, traj = solved
    scene = Scene([traj], schedule=sch)
    items = {(p, k): v for p, k, v in scene.items(0.0)}
    base = f"{ROOT}/traj0"
    front = f"{base}/force/front"
    assert items[(front, "visible")] is True
    assert items[(f"{front}/shaft", "scale")][2] == pytest.approx(traj.forces["front"][0] * FORCE_SCALE, rel=1e-6)
    assert items[(f"{front}/head", "position")][2] == pytest.approx(traj.forces["front"][0] * FORCE_SCALE, rel=1e-6)
    # the arrow starts on the ground under the axle (the frame lowered by the contact height)
    assert items[(front, "position")][2] == pytest.approx(0.0, abs=1e-9)
    assert items[(f"{base}/label/0", "visible")] is True
    # the deck's shadow lies on the ground under the board, as long as the whole deck (L + 2 w) when flat
    shadow = items[(f"{base}/shadow", "transform")]
    assert shadow[2, 3] == pytest.approx(0.0, abs=1e-3) and shadow[0, 3] == pytest.approx(traj.q[0, 0], abs=1e-9)
    assert items[(f"{base}/shadow/body", "scale")][0] == pytest.approx(1.0)
    # at the kick-off impact (two knots at one time) the scene shows the flight phase, no wheel force
    t_flight = traj.phase_start_time("flight") - traj.t[0]
    items = {(p, k): v for p, k, v in scene.items(t_flight)}
    k = traj.phase_names.index("flight")
    assert items[(f"{base}/label/{k}", "visible")] is True
    assert sum(items[(f"{base}/label/{i}", "visible")] for i in range(len(traj.phase_names))) == 1
    assert items[(front, "visible")] is False and items[(f"{base}/force/back", "visible")] is False
    # the board's placement is the model's at the interpolated state
    mid = 0.5 * (t_flight + traj.phase_start_time("front_only") - traj.t[0])
    q, _ = traj.state(traj.t[0] + mid)
    board = {(p, k): v for p, k, v in scene.items(mid)}[(f"{base}/links/phi", "transform")]
    assert board[0, 3] == pytest.approx(q[0]) and board[2, 3] == pytest.approx(q[1])
    assert math.atan2(board[0, 2], board[0, 0]) == pytest.approx(-q[2])  # phi: nose-up about -y


# ----------------------------------------------------------------------------- live playback
class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now

    def sleep(self, dt):
        self.now += max(dt, 0.0)


def test_play_streams_frames_without_blocking(solved):
    sch, traj = solved
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    clock = FakeClock()
    frames = play(vis, [traj], speed=1.0, schedule=sch, clock=clock, sleep=clock.sleep)
    assert frames == pytest.approx(traj.duration * 60, abs=3)
    # the last pose sent is the trajectory's final state
    from meshcat.servers.tree import find_node

    node = find_node(window.tree, ["meshcat", ROOT, "traj0", "links", "phi"])
    m = np.array(umsgpack.unpackb(node.transform)["matrix"]).reshape(4, 4).T
    assert m[0, 3] == pytest.approx(traj.q[-1, 0], abs=1e-9) and m[2, 3] == pytest.approx(traj.q[-1, 1], abs=1e-9)
    # looping repeats until told to stop
    clock2 = FakeClock()
    assert play(vis, [traj], speed=2.0, loop=True, max_loops=3, schedule=sch, clock=clock2, sleep=clock2.sleep) \
        == pytest.approx(3 * traj.duration * 30, abs=6)


def test_play_in_a_live_meshcat_server(solved):
    """A real Meshcat server (local zmq + web ports): playback at 20x finishes in about duration/20 s."""
    import time

    from ollie_mb.view import start_viewer

    sch, traj = solved
    vis = start_viewer()
    try:
        assert vis.url().startswith("http://127.0.0.1:")
        t0 = time.monotonic()
        frames = play(vis, [traj], speed=20.0, schedule=sch)
        elapsed = time.monotonic() - t0
        assert frames >= 2
        assert elapsed < traj.duration / 20 + 10
        html = vis.static_html()  # the server's own export holds the scene we sent
        assert "MeshCat" in html and len(html) > 100_000
    finally:
        vis.window.server_proc.kill()
        vis.window.server_proc.wait()


def test_cli_live_serves_until_ctrl_c(folder):
    """`ollie-mb view DIR` prints the viewer's URL, serves the Meshcat page, and exits 0 on Ctrl-C."""
    import selectors
    import signal
    import subprocess
    import sys
    import time
    import urllib.request

    # cwd outside the source tree: `python -m` puts it first on sys.path
    p = subprocess.Popen([sys.executable, "-m", "ollie_mb.cli", "view", str(folder), "--speed", "2"],
                         stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         cwd=str(folder.parent))
    try:
        sel = selectors.DefaultSelector()
        sel.register(p.stdout, selectors.EVENT_READ)
        line, deadline = "", time.monotonic() + 60
        while "http" not in line and time.monotonic() < deadline and p.poll() is None:
            if sel.select(timeout=1):
                line = p.stdout.readline()
        url = re.search(r"http://\S+", line)
        assert url, f"no URL printed: {line!r} {p.stderr.read() if p.poll() is not None else ''}"
        opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # local: never through a proxy
        with opener.open(url.group(0), timeout=10) as resp:  # the local viewer page
            assert b"MeshCat.Viewer" in resp.read()
        time.sleep(1.0)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 0, err
    assert "stopped" in out and "Traceback" not in err


# ----------------------------------------------------------------------------- the command line
def test_cli_writes_the_page(folder, tmp_path, capsys):
    out = tmp_path / "view.html"
    assert cli.main(["view", str(folder), str(folder), "--html", str(out), "--speed", "0.5", "--at", "1.2"]) == 0
    assert "wrote" in capsys.readouterr().out
    opts = page_options(out.read_text())
    assert opts["speed"] == 0.5 and opts["start_time"] == 1.2 and len(opts["trajectories"]) == 2


def test_cli_help_lists_the_options(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["view", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for opt in ("--speed", "--html", "--loop", "--no-loop", "--overlay"):
        assert opt in text


@pytest.mark.parametrize("args, words", [
    (["/nonexistent"], ["/nonexistent", "no such folder"]),
    (["{folder}", "--speed", "0", "--html", "{tmp}/o.html"], ["--speed", "positive"]),
    (["{folder}", "--speed", "nan", "--html", "{tmp}/o.html"], ["--speed", "positive"]),
    (["{folder}", "--html", "{tmp}/missing/o.html"], ["does not exist"]),
    (["{empty}"], ["solution.json", "missing"]),
    (["{file}"], ["not a folder"]),
])
def test_cli_bad_input_exits_2(args, words, folder, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    (tmp_path / "file").write_text("x")
    subst = {"folder": str(folder), "tmp": str(tmp_path), "empty": str(tmp_path / "empty"), "file": str(tmp_path / "file")}
    argv = ["view"] + [a.format(**subst) for a in args]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ollie-mb: error:") and "Traceback" not in err
    for w in words:
        assert w in err
    assert not os.path.exists(tmp_path / "o.html")


def test_view_draws_a_codesign_of_a_plain_urdf(tmp_path, capsys):
    """A plain URDF's design variables are numbers in the file: view once refused the folder ("a plain URDF takes
    no arguments, got: m2") that verify and track accept."""
    from conftest import run_cli
    from test_design import _pendulum_schedule

    path = _pendulum_schedule(tmp_path, "[{term: effort}]", 'design:\n  m2: {urdf: "link link2 mass", bounds: [0.2, 2.0]}\n')
    rc, out, err = run_cli(capsys, "solve", "--schedule", str(path), "--out", str(tmp_path / "o"), "--no-plot", "--no-verify")
    assert rc == 0, out + err
    rc, out, err = run_cli(capsys, "view", str(tmp_path / "o"), "--html", str(tmp_path / "v.html"))
    assert rc == 0 and (tmp_path / "v.html").stat().st_size > 10_000, out + err
