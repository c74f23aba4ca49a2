"""Issue 12: nothing lost, nothing silently wrong (the classes that are not plain bad input).

- a solve the verification rejects is not a clean success (exit 3, ``success: false``);
- a signal during the writing leaves no temporary file and a complete folder;
- generic models: every joint plotted with its unit, no ollie keys in solution.json;
- the viewer: meshes through ``package://`` without ROS_PACKAGE_PATH, a translucent
  ground, the live server on 127.0.0.1;
- an installed package: ``ollie-mb model`` writes under the working directory,
  ``ollie-mb schedule`` shows and copies the shipped schedule.

Solves are coarse (6 to 8 knots per phase).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from conftest import run_cli

from ollie_mb.resources import default_schedule

ERD = Path(sys.prefix) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages" / \
    "cmeel.prefix" / "share" / "example-robot-data" / "robots" / "double_pendulum_description" / "urdf"


def _erd_urdf(name: str) -> Path:
    from ollie_mb.resources import _example_robot_data_dirs

    for d in _example_robot_data_dirs():
        p = Path(d) / "example-robot-data" / "robots" / "double_pendulum_description" / "urdf" / name
        if p.is_file():
            return p
    p = ERD / name
    assert p.is_file(), f"example-robot-data's {name} not found (example-robot-data is a dependency)"
    return p


# ----------------------------------------------------------------------------- verification
def test_a_solve_the_verification_rejects_exits_3(tmp_path, capsys):
    out = tmp_path / "o"
    rc, text, err = run_cli(capsys, "solve", "--set", "knots=6", "--out", str(out), "--no-plot")
    info = json.loads((out / "solution.json").read_text())
    assert info["status"] == "Solve_Succeeded" and info["verify"]["ok"] is False  # 6 knots: too coarse to pass
    assert rc == 3, err
    assert info["success"] is False and info["solver_success"] is True
    assert info["failure"].startswith("verification failed: FAIL")
    assert "REJECTED by the verification" in text and "verification rejects the result" in err
    # what to change, in the schedule's words, before the way around the check
    assert "more knots per phase (now 6 per phase)" in err and "transcription.contact_projection: true" in err
    assert err.index("more knots per phase") < err.index("--no-verify")
    rc, _, _ = run_cli(capsys, "solve", "--set", "knots=6", "--out", str(out), "--no-plot", "--no-verify")
    info = json.loads((out / "solution.json").read_text())
    assert rc == 0 and info["success"] is True and "failure" not in info and "verify" not in info


def test_help_and_readme_describe_exit_code_3(capsys, repo):
    rc, text, _ = run_cli(capsys, "solve", "--help")
    assert rc == 0 and "3 (solve) IPOPT solved but the verification by simulation rejects the result" in " ".join(text.split())
    readme = " ".join((repo / "README.md").read_text().split())
    assert "3 the verification rejects the solve" in readme


# ----------------------------------------------------------------------------- signals while writing
def test_sigterm_while_writing_leaves_no_temporary_file(tmp_path):
    seen = []
    for attempt in range(3):
        out = tmp_path / f"o{attempt}"
        p = subprocess.Popen([sys.executable, "-m", "ollie_mb.cli", "solve", "--set", "knots=6", "--no-verify",
                              "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             cwd=tempfile.gettempdir())
        deadline = time.monotonic() + 120
        while not (out / "trajectory.csv").exists() and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.002)
        p.send_signal(signal.SIGTERM)  # during the writing: trajectory.csv is there, the plot is being drawn
        _, err = p.communicate(timeout=120)
        leftovers = [f.name for f in out.iterdir() if "tmp" in f.name or f.name.startswith(".")]
        assert not leftovers, (leftovers, err)
        assert "Traceback" not in err, err
        seen.append(p.returncode)
        if p.returncode == 143:
            # the files were finished first: a complete folder
            assert (out / "solution.json").exists() and (out / "trajectory.png").exists(), err
            assert "finishing the files first" in err
            break
    assert 143 in seen, f"the signal never arrived during the writing: exit codes {seen}"


# ----------------------------------------------------------------------------- generic models
SWING = """name: swing
model: {{path: {urdf}}}
joints:
  joint2: {{control: acceleration, acceleration: [-200, 200]}}
phases:
  - {{name: swing, knots: 8, duration: [0.5, 2.0]}}
initial:
  position: {{joint1: 0, joint2: 0}}
  velocity: {{joint1: 0, joint2: 0}}
final:
  position: {{joint1: 0.3}}
  velocity: {{joint1: 0, joint2: 0}}
objective: [{{term: effort}}]
"""


@pytest.fixture(scope="module")
def swing(tmp_path_factory):
    """A contact-free double pendulum (example-robot-data) swung by its second joint, solved on 8 knots."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import solve

    d = tmp_path_factory.mktemp("swing")
    f = d / "swing.yaml"
    f.write_text(SWING.format(urdf=_erd_urdf("double_pendulum_simple.urdf")))
    sch = load_schedule(f)
    traj = solve(sch)
    assert traj.success, traj.info["status"]
    return sch, traj


def _figure(monkeypatch, traj, **kw):
    from ollie_mb import plots

    figs = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figs.append(fig))
    plots.plot_trajectory(traj, "unused.png", **kw)
    fig = figs[0]
    labels = [ax.get_ylabel() for ax in fig.axes]
    dashed = [sum(1 for l in ax.get_lines() if l.get_linestyle() == "--") for ax in fig.axes]
    return labels, dashed


def test_plot_of_the_skateboard_has_every_joint_efforts_forces_and_impacts(coarse_ollie, monkeypatch):
    sch, traj = coarse_ollie
    labels, dashed = _figure(monkeypatch, traj, model=sch.model)
    assert labels == ["x (m)", "y (m)", "phi (rad)", "theta (rad)", "effort (N m)", "contact force (N)"]
    touchdowns = sum(1 for ph in sch.spec.phases for ev in ph.enter if hasattr(ev, "touchdown"))
    assert dashed == [touchdowns] * len(labels)


def test_plot_of_a_generic_model(swing, monkeypatch):
    sch, traj = swing
    labels, dashed = _figure(monkeypatch, traj)  # joint types from the model recorded in solution.json
    assert labels == ["joint1 (rad)", "joint2 (rad)", "effort (N m)"]
    assert dashed == [0, 0, 0]


def test_prismatic_joints_in_metres_and_newtons(tmp_path, monkeypatch):
    from ollie_mb.model import load_model
    from ollie_mb.plots import joint_units

    f = tmp_path / "slider.urdf"
    f.write_text("""<robot name="s"><link name="world"/><link name="a"><inertial><mass value="1"/>
<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<joint name="s" type="prismatic"><parent link="world"/><child link="a"/><axis xyz="1 0 0"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="h" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/></joint></robot>""")
    assert joint_units(load_model(f), ["s", "h"]) == {"s": ("m", "N"), "h": ("rad", "N m")}


def test_generic_solution_json_has_no_ollie_keys(swing, coarse_ollie, tmp_path):
    _, traj = swing
    info = json.loads((traj.write(tmp_path / "swing") / "solution.json").read_text())
    assert "jump_height" not in info and "apex" not in info
    _, ollie = coarse_ollie
    info = json.loads((ollie.write(tmp_path / "ollie") / "solution.json").read_text())
    for key in ("success", "status", "iterations", "solve_time_s", "build_time_s", "objective", "max_violation",
                "parameters", "jump_height", "apex", "impact_law", "model", "schedule"):  # MODEL.md's keys
        assert key in info
    assert info["jump_height"] == 0.3 and abs(info["apex"] - 0.3) < 1e-6


def test_docs_document_the_generic_layout(repo):
    text = (repo / "docs" / "files.md").read_text()  # the README's reference moved to docs/ (issue 28)
    for word in ("`<joint>`", "`<joint>_dot`", "`<controlled>_ddot`", "`R_<point>`", "`tau_<controlled>`"):
        assert word in text


# ----------------------------------------------------------------------------- the viewer
def _pendulum_folder(tmp_path, q1: float) -> Path:
    """A hand-made trajectory of example-robot-data's mesh double pendulum, swinging below z = 0."""
    import numpy as np

    from ollie_mb.trajectory import Trajectory

    urdf = _erd_urdf("double_pendulum.urdf")
    t = np.linspace(0.0, 1.0, 5)
    q = np.column_stack([np.linspace(np.pi - q1, np.pi + q1, 5), np.zeros(5)])  # hanging down, below the base
    traj = Trajectory(joints=["joint1", "joint2"], controlled=[], t=t, phase=["swing"] * 5, q=q, v=np.zeros_like(q),
                      a=np.zeros_like(q), forces={}, info={"success": True, "status": "hand-made", "knots": 5,
                                                            "model": {"path": str(urdf), "args": {}}})
    return traj.write(tmp_path / "pendulum")


def test_mesh_urdf_renders_without_ros_package_path(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    d = _pendulum_folder(tmp_path, 0.8)
    rc, out, err = run_cli(capsys, "view", str(d), "--html", str(tmp_path / "p.html"))
    assert rc == 0, err
    assert "cannot be drawn" not in err and "warning" not in err, err
    html = (tmp_path / "p.html").read_text()
    assert "_meshfile_geometry" in html or "stl" in html.lower()


def test_ground_is_translucent(tmp_path):
    import meshcat

    from ollie_mb.trajectory import Trajectory
    from ollie_mb.view import RecordingWindow, Scene

    tr = Trajectory.read(_pendulum_folder(tmp_path, 0.3))
    rec = RecordingWindow()
    vis = meshcat.Visualizer(window=rec)
    Scene([tr]).setup(vis)
    import umsgpack

    grounds = [umsgpack.unpackb(c) for c in rec.commands()]
    grounds = [c for c in grounds if c.get("type") == "set_object" and c["path"].endswith("/ground")]
    assert grounds
    mat = grounds[0]["object"]["materials"][0]
    assert mat["transparent"] is True and mat["opacity"] < 1


def test_live_viewer_listens_on_localhost_only():
    import shutil

    from ollie_mb.view.live import _stop_server, start_viewer

    assert shutil.which("ss"), "needs ss (iproute2) to list listening sockets"
    vis = start_viewer()
    try:
        pid = vis.window.server_proc.pid
        lines = [l.split() for l in subprocess.run(["ss", "-ltnp"], capture_output=True, text=True).stdout.splitlines()
                 if f"pid={pid}," in l]
        addrs = [l[3] for l in lines]
        assert addrs and all(a.startswith("127.0.0.1:") for a in addrs), addrs
        assert vis.url().startswith("http://127.0.0.1:")
    finally:
        _stop_server(vis)


def test_view_help_offers_host(capsys):
    rc, text, _ = run_cli(capsys, "view", "--help")
    assert rc == 0 and "--host ADDRESS" in text and "127.0.0.1" in text


# ----------------------------------------------------------------------------- an installed package
def test_model_writes_under_the_working_directory_when_installed(tmp_path, capsys, monkeypatch):
    import shutil

    from ollie_mb import resources

    pkg = tmp_path / "site" / "_data"
    for kind in ("xacro", "urdf", "schedules"):  # the shipped files, from whichever layout this run has
        shutil.copytree(resources.folder(kind), pkg / kind)
    monkeypatch.setattr(resources, "_INSTALLED", pkg)
    before = (pkg / "urdf" / "skateboard.urdf").stat().st_mtime_ns
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    rc, out, err = run_cli(capsys, "model")
    assert rc == 0, err
    target = work / "urdf" / "skateboard.urdf"
    assert target.is_file() and out.strip() == f"wrote {target.resolve()}"
    assert (pkg / "urdf" / "skateboard.urdf").stat().st_mtime_ns == before  # the package is not touched


def test_schedule_show_and_copy(tmp_path, capsys, monkeypatch):
    from ollie_mb.schedule import load_schedule

    rc, out, _ = run_cli(capsys, "schedule", "--show")
    assert rc == 0 and out == default_schedule().read_text()
    monkeypatch.chdir(tmp_path)
    rc, out, err = run_cli(capsys, "schedule", "--copy", "mine.yaml")
    assert rc == 0, err
    assert (tmp_path / "mine.yaml").read_text() == default_schedule().read_text()
    assert load_schedule(tmp_path / "mine.yaml").spec.name == "ollie"  # its model is found from anywhere
    rc, _, err = run_cli(capsys, "schedule", "--copy", "mine.yaml")
    assert rc == 2 and "exists" in err and "Traceback" not in err
    rc, _, err = run_cli(capsys, "schedule", "olie")
    assert rc == 2 and "did you mean 'ollie'" in err
