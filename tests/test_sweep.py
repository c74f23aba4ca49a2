"""``ollie-mb sweep``: folders, summary, reuse on a rerun, bad input, a failing value among good ones.

Coarse grids (8 knots per phase) keep the whole file within ~30 s.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import psutil  # with dask.distributed, a dependency
import pytest

from ollie_mb.cli import main
from ollie_mb.errors import InputError
from ollie_mb.sweep import folder_name, parse_values, read_summary


def test_parse_values():
    assert parse_values("0.15:0.55:0.05") == [0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55]
    assert parse_values("0.25:0.55:0.1") == [0.25, 0.35, 0.45, 0.55]
    assert parse_values("0.3:0.3:0.1") == [0.3]
    assert parse_values("10:40:10") == [10, 20, 30, 40] and all(type(v) is int for v in parse_values("10:40:10"))
    assert parse_values("0.5:0.3:-0.1") == [0.5, 0.4, 0.3]
    assert parse_values("0.3, 0.4,0.5") == [0.3, 0.4, 0.5]
    assert parse_values("newton,guard") == ["newton", "guard"]
    assert folder_name("jump_height", 0.35) == "jump_height=0.35"
    for bad in ("", "1:2", "0.3:0.2:0.05", "0:1:0", "a:b:c", "0.3,,0.4", "nan,0.3"):
        with pytest.raises(InputError):
            parse_values(bad)


def test_bad_param_exit_2(tmp_path, capsys):
    rc = main(["sweep", "--param", "jump_hieght", "--values", "0.3,0.4", "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "did you mean 'jump_height'" in err and "Traceback" not in err
    assert not (tmp_path / "s").exists()
    # a xacro argument is a valid NAME; a value the schedule rejects is bad input too
    assert main(["sweep", "--param", "knots", "--values", "1,8", "--out", str(tmp_path / "k")]) == 2
    assert "knots" in capsys.readouterr().err
    assert main(["sweep", "--param", "m_r", "--values", "60", "--set", "m_r=50", "--out", str(tmp_path / "m")]) == 2


def test_sweep_writes_reuses_and_reports_failures(tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = ["sweep", "--param", "jump_height", "--values", "0.3,0.35,3.0", "--set", "knots=8", "--jobs", "2",
            "--out", str(out), "--no-progress"]
    rc = main(argv)
    capsys.readouterr()
    assert rc == 1  # one value is out of reach; the others are solved all the same
    for v in ("0.3", "0.35", "3"):
        folder = out / f"jump_height={v}"
        assert (folder / "trajectory.csv").is_file() and (folder / "solution.json").is_file(), v
    rows = {r["value"]: r for r in read_summary(out / "summary.csv")}
    assert set(rows) == {"0.3", "0.35", "3.0"}
    assert rows["0.3"]["success"] == rows["0.35"]["success"] == "true"
    assert rows["3.0"]["success"] == "false" and rows["3.0"]["why"] and rows["3.0"]["status"]
    assert abs(float(rows["0.35"]["apex"]) - 0.35) < 1e-6
    for col in ("iterations", "solve_time_s", "kickoff", "duration_s", "peak_force_front_N", "peak_effort_theta",
                "start", "worst_constraint"):
        assert col in rows["0.3"], col
    assert {rows["0.3"]["start"], rows["0.35"]["start"]} <= {"cold", "warm", "warm>cold"}
    assert "cold" in {rows["0.3"]["start"], rows["0.35"]["start"]}  # the seed
    assert all(r["reused"] == "false" for r in rows.values())
    info = json.loads((out / "jump_height=0.3" / "solution.json").read_text())
    assert info["sweep"]["param"] == "jump_height" and info["parameters"]["jump_height"] == 0.3
    assert (out / "family_y.png").is_file() and (out / "family_theta.png").is_file()

    mtimes = {p: p.stat().st_mtime_ns for p in out.glob("*/solution.json")}
    rc = main(argv)
    capsys.readouterr()
    assert rc == 1
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/solution.json")} == mtimes
    rows = {r["value"]: r for r in read_summary(out / "summary.csv")}
    assert all(r["reused"] == "true" for r in rows.values())

    # a changed parameter is not the same result: that value is solved again, the others reused
    (out / "jump_height=0.35" / "solution.json").unlink()  # an interrupted run leaves no solution.json
    rc = main(["sweep", "--param", "jump_height", "--values", "0.3,0.35", "--set", "knots=8", "--jobs", "2",
               "--out", str(out), "--no-progress"])
    capsys.readouterr()
    assert rc == 0
    rows = {r["value"]: r for r in read_summary(out / "summary.csv")}
    assert rows["0.3"]["reused"] == "true" and rows["0.35"]["reused"] == "false"
    assert rows["0.35"]["start"] in ("warm", "warm>cold") and rows["0.35"]["warm_from"] == "0.3"
    assert (out / "jump_height=0.3" / "solution.json").stat().st_mtime_ns == mtimes[out / "jump_height=0.3" / "solution.json"]


def test_other_schedule_values_are_not_reused(tmp_path, capsys):
    out = tmp_path / "s"
    base = ["sweep", "--param", "jump_height", "--values", "0.3", "--jobs", "1", "--out", str(out), "--no-progress"]
    assert main(base + ["--set", "knots=8"]) == 0
    first = (out / "jump_height=0.3" / "solution.json").stat().st_mtime_ns
    assert main(base + ["--set", "knots=9"]) == 0  # other parameters: solved again
    capsys.readouterr()
    info = json.loads((out / "jump_height=0.3" / "solution.json").read_text())
    assert info["parameters"]["knots"] == 9 and info["knots"] == 45
    assert (out / "jump_height=0.3" / "solution.json").stat().st_mtime_ns != first
    assert os.path.isfile(out / "summary.csv")


def test_workers_end_when_the_sweep_process_is_killed(tmp_path):
    # SIGKILL (or the out-of-memory killer) gives the sweep no chance to end its pool: its workers must notice
    env = dict(os.environ, OLLIE_MB_CACHE="off")
    err = open(tmp_path / "err", "w")
    p = subprocess.Popen([sys.executable, "-m", "ollie_mb.cli", "sweep", "--param", "jump_height", "--values",
                          "0.25:0.45:0.01", "--set", "knots=8", "--jobs", "2", "--out", str(tmp_path / "s"),
                          "--no-progress"], stdout=subprocess.DEVNULL, stderr=err, env=env,
                         cwd=tmp_path)  # the installed package, not the source tree (no compiled bridge there)
    workers = []
    try:
        deadline = time.monotonic() + 120
        while len(workers) < 2:  # both pool processes started (they are spawned with the first jobs)
            assert p.poll() is None and time.monotonic() < deadline, (tmp_path / "err").read_text()
            workers = [c for c in psutil.Process(p.pid).children()
                       if any("multiprocessing.spawn" in a for a in c.cmdline())]
            time.sleep(0.1)
        time.sleep(1.0)  # the workers are solving points now
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        gone, alive = psutil.wait_procs(workers, timeout=30)  # a point of 8 knots per phase takes < 1 s
        assert not alive, [w.pid for w in alive]
    finally:
        if p.poll() is None:
            p.kill()
        for w in workers:  # orphans belong to init now, not to this process
            try:
                w.kill()
            except psutil.NoSuchProcess:
                pass
        err.close()
