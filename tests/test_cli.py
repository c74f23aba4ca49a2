"""The command line: help texts, progress, requests that cannot be met, and nothing lost.

Solves here are coarse (8 knots per phase, or 2) so that each ends in a few
seconds; a request that cannot be met must end in bounded time with exit code
1, say why in words (infeasible / did not converge, the largest violated
constraint), and write its files marked ``success: false``.
"""

from __future__ import annotations

import copy
import json
import os
import selectors
import signal
import subprocess
import tempfile
import sys
import time
from pathlib import Path

import pytest
from conftest import run_cli
import yaml

from ollie_mb import cli
from ollie_mb.cli import main
from ollie_mb.solve.summary import failure_text
from ollie_mb.resources import default_schedule
from ollie_mb.trajectory import JSON_NAME, Trajectory, atomic_write

BASE = yaml.safe_load(default_schedule().read_text())
FAST = ["--no-plot", "--no-verify"]


run = run_cli  # shared with the other CLI tests (conftest.py)


def schedule(tmp_path: Path, mutate, name="s.yaml") -> Path:
    d = copy.deepcopy(BASE)
    d["parameters"]["knots"] = 8
    mutate(d)
    f = tmp_path / name
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    return f


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


# ----------------------------------------------------------------------------- help
def _commands() -> list[str]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return list(sub.choices)


def test_top_level_help(capsys):
    rc, out, _ = run(capsys, "--help")
    assert rc == 0
    for word in ("model", "solve", "exit codes", "2 bad input", "1 the solver", "--help"):
        assert word in out, word


@pytest.mark.parametrize("command", _commands())
def test_every_subcommand_has_help(capsys, command):
    rc, out, _ = run(capsys, command, "--help")
    assert rc == 0
    assert "usage: ollie-mb " + command in out
    assert "default" in out.lower() or command not in ("model", "solve")


def test_solve_help_gives_units_and_defaults(capsys):
    _, out, _ = run(capsys, "solve", "--help")
    flat = " ".join(out.split())
    for text in ("--height METRES", "height at the middle knot, m", "0.3 m", "(default: ./out)", "--verbose",
                 "jump_height=0.3 (m)", "theta_ddot_max=25.0 (rad/s^2)", "t_min=0.01 (s)", "m_r=65.0 (kg)",
                 "L=0.50 (m)", "knots=100 (knots per phase)", "exit codes"):
        assert text in flat, text


def test_model_help_gives_units(capsys):
    _, out, _ = run(capsys, "model", "--help")
    flat = " ".join(out.split())
    for text in ("m_r=55 (kg)", "L=0.45 (m)", "masses (kg)", "frames (m)", "(rad)", "default"):
        assert text in flat, text


def test_console_script_help():
    exe = Path(sys.executable).with_name("ollie-mb")
    if not exe.exists():
        pytest.skip("the ollie-mb console script is not installed beside this Python")
    p = subprocess.run([str(exe), "solve", "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "--height METRES" in p.stdout


# ----------------------------------------------------------------------------- a solve that works
def test_solve_shows_progress_and_verbose_iterations(tmp_path, capfd):
    out = tmp_path / "run"
    rc = main(["solve", "--set", "knots=8", "--out", str(out), "--verbose", *FAST])
    text = capfd.readouterr().out
    assert rc == 0, text
    assert "building the NLP ... done (" in text and "running IPOPT" in text
    assert "iter" in text and "inf_pr" in text  # IPOPT's own log (print_level 5)
    info = json.loads((out / JSON_NAME).read_text())
    assert info["success"] is True and info["max_violation"] <= 1e-6
    mode = 0o666 & ~_umask()
    for name in ("trajectory.csv", "effort.csv", JSON_NAME):
        assert (out / name).stat().st_mode & 0o777 == mode, name
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left

    # warm start from the same folder it overwrites: read before the old files are removed
    rc = main(["solve", "--set", "knots=8", "--warm", str(out), "--out", str(out), *FAST])
    text = capfd.readouterr().out
    assert rc == 0, text
    info = json.loads((out / JSON_NAME).read_text())
    assert info["success"] is True and info["warm_start"] is True


# ----------------------------------------------------------------------------- requests that cannot be met
def _assert_failed(rc, out, err, folder: Path, *words):
    assert rc == 1, out + err
    assert "NOT solved" in out and "Traceback" not in err
    assert "last iterate, NOT a solution" in out  # the iterate's figures do not read as a solved motion's
    info = json.loads((folder / JSON_NAME).read_text())
    assert info["success"] is False
    assert info["worst_constraint"] and info["worst_constraint"] in err  # the largest violation, named in words
    assert "not solved:" in err and "marked success: false" in err
    assert any(w in err for w in words), err
    assert (folder / "trajectory.csv").exists()
    Trajectory.read(folder)  # the folder is complete and readable, only marked failed


def test_jump_far_beyond_reach(tmp_path, capsys):
    t0 = time.monotonic()
    rc, out, err = run(capsys, "solve", "--set", "knots=8", "--height", "2", "--out", str(tmp_path / "o"), *FAST)
    _assert_failed(rc, out, err, tmp_path / "o", "infeasible", "did not converge")
    assert time.monotonic() - t0 < 90
    assert "jump height 2.0000 m requested" in out


def test_knot_count_too_small(tmp_path, capsys):
    rc, out, err = run(capsys, "solve", "--set", "knots=2", "--out", str(tmp_path / "o"), *FAST)
    _assert_failed(rc, out, err, tmp_path / "o", "infeasible", "did not converge")


def test_contradictory_final_condition(tmp_path, capsys):
    """Both wheels down at the end fix y = d; asking y = 0.5 there cannot be met."""
    def mutate(d):
        d["final"]["position"]["y"] = 0.5
        d["solver"].update(max_iter=300, max_wall_time=60)

    f = schedule(tmp_path, mutate)
    rc, out, err = run(capsys, "solve", "--schedule", str(f), "--out", str(tmp_path / "o"), *FAST)
    _assert_failed(rc, out, err, tmp_path / "o", "infeasible", "did not converge")


def test_iteration_limit_is_reported(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["solver"].update(max_iter=5))
    rc, out, err = run(capsys, "solve", "--schedule", str(f), "--out", str(tmp_path / "o"), *FAST)
    _assert_failed(rc, out, err, tmp_path / "o", "did not converge within 5 iterations",
                   "more iterations may (the schedule's solver: max_iter")


def test_failure_text_for_each_status():
    info = {"status": "Maximum_WallTime_Exceeded", "max_violation": 0.5, "worst_constraint": "phase flight: x"}
    opts = type("O", (), {"max_iter": 10, "max_wall_time": 2.0})()
    assert "did not converge within its time limit (2 s)" in failure_text(info, opts)
    assert "solver." not in failure_text(info, opts)  # what to change in the schedule's words, not option names
    assert "phase flight: x" in failure_text(info, opts)
    info["status"] = "Solve_Succeeded"  # IPOPT says yes, the check of the violation says no
    assert "does not meet the schedule" in failure_text(info, opts)
    info["status"] = "Something_New"
    assert "Something_New" in failure_text(info, opts)


# ----------------------------------------------------------------------------- nothing lost
def test_atomic_write_permissions(tmp_path):
    f = tmp_path / "a.txt"
    atomic_write(f, "one\n")
    assert f.stat().st_mode & 0o777 == 0o666 & ~_umask()
    f.chmod(0o640)  # an existing file keeps its own permissions
    atomic_write(f, "two\n")
    assert f.read_text() == "two\n" and f.stat().st_mode & 0o777 == 0o640


def test_atomic_write_leaves_nothing_on_failure(tmp_path, monkeypatch):
    f = tmp_path / "a.txt"
    f.write_text("old\n")

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write(f, "new\n")
    assert f.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_interrupted_solve_removes_the_stale_solution(tmp_path, capsys, monkeypatch):
    """Ctrl-C during the solve: exit 130, and the earlier run's solution.json is gone (it would claim success)."""
    from ollie_mb.solve import solver as solve_mod

    out = tmp_path / "o"
    out.mkdir()
    (out / JSON_NAME).write_text(json.dumps({"success": True, "stale": True}))
    (out / "trajectory.csv").write_text("t,phase\n")
    (out / "keep.txt").write_text("the user's own file")

    def interrupted(self, *a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(solve_mod.Solver, "run", interrupted)
    rc, _, err = run(capsys, "solve", "--set", "knots=8", "--out", str(out), *FAST)
    assert rc == 130 and "interrupted" in err
    assert not (out / JSON_NAME).exists() and not (out / "trajectory.csv").exists()
    assert (out / "keep.txt").exists()


def _start(argv, **kw):
    # run outside the source tree: `python -m` puts the working directory first on
    # sys.path, and the source tree has no compiled bridge (the installed package has)
    kw.setdefault("cwd", tempfile.gettempdir())
    return subprocess.Popen([sys.executable, "-m", "ollie_mb.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def _wait_for(p, text, timeout=90.0) -> str:
    sel = selectors.DefaultSelector()
    sel.register(p.stdout, selectors.EVENT_READ)
    seen, deadline = "", time.monotonic() + timeout
    while text not in seen and time.monotonic() < deadline and p.poll() is None:
        if sel.select(timeout=0.5):
            line = p.stdout.readline()
            if not line:
                break
            seen += line
    return seen


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_solve_leaves_no_solution(tmp_path, sig, code):
    out = tmp_path / "D"
    out.mkdir()
    (out / JSON_NAME).write_text(json.dumps({"success": True, "stale": True}))  # from an "earlier run"
    # 300 knots at an unreachable height: the coarse grid's solve alone runs for seconds
    p = _start(["solve", "--set", "knots=60", "--height", "0.55", "--out", str(out), *FAST],
               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        seen = _wait_for(p, "running IPOPT")
        time.sleep(0.5)
        t0 = time.monotonic()
        p.send_signal(sig)
        rest, err = p.communicate(timeout=30)
        elapsed = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert "Traceback" not in err, err
    if (out / JSON_NAME).exists():  # the solve ended before the signal: then the folder is complete and new
        info = json.loads((out / JSON_NAME).read_text())
        assert "stale" not in info and "status" in info
        Trajectory.read(out)
        assert p.returncode in (0, 1, code, -sig)  # the signal may land after the files, while the process exits
    else:
        assert p.returncode == code, (seen + rest, err)
        assert elapsed < 10  # at once, not after the solver finishes
        assert not [f for f in out.iterdir() if f.name.endswith(".tmp")]
