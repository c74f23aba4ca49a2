"""``ollie-mb sweep --scheduler``: a real ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1.

The cluster is started from the command line exactly as docs/commands.md tells a user
(``dask scheduler``, ``dask worker ADDRESS --nthreads 1``), on random free ports,
and ended in the fixture's finally block.  Grids are coarse (6 knots per phase).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import distributed  # a dependency of ollie-mb (dask[distributed])
import pytest

from ollie_mb.sweep import read_summary

DASK = str(Path(sys.executable).with_name("dask"))
GRID = ["--param", "L", "--values", "0.45,0.5", "--param", "w", "--values", "0.14,0.16", "--set", "knots=6"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


@pytest.fixture
def cluster(tmp_path):
    """(scheduler address, [worker Popen, worker Popen]): no nanny, so a worker's pid is the process that solves."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path / "dask-logs"
    logs.mkdir()
    procs = []
    try:
        procs.append(subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                                      stdout=subprocess.DEVNULL, stderr=open(logs / "scheduler.log", "w"),
                                      cwd=tmp_path))
        workers = []
        for i in range(2):
            w = subprocess.Popen([DASK, "worker", address, "--nthreads", "1", "--host", "127.0.0.1", "--no-nanny",
                                  "--no-dashboard", "--name", f"w{i}"],
                                 stdout=subprocess.DEVNULL, stderr=open(logs / f"worker{i}.log", "w"), cwd=tmp_path)
            procs.append(w)
            workers.append(w)
        with distributed.Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=90)
        yield address, workers
    finally:
        _stop(procs[::-1])


def _sweep(out: Path, *extra, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ollie_mb.cli", "sweep", *GRID, "--jobs", "2", "--out", str(out),
                           "--no-progress", *extra], capture_output=True, text=True, timeout=600, env=env,
                          cwd=out.parent)  # outside the source tree: the installed package, with its bridge


def _rows(out: Path) -> dict:
    return {r["value"]: r for r in read_summary(out / "summary.csv")}


def test_dask_grid_equals_local_and_survives_a_killed_worker(tmp_path, cluster):
    address, workers = cluster
    # every point cold: the same NLP from the same guess, so the same iterates wherever it runs
    local = _sweep(tmp_path / "local", "--cold")
    assert local.returncode == 0, local.stderr
    env = {**os.environ, "OLLIE_MB_SCHEDULER": address}  # the environment variable instead of --scheduler
    remote = _sweep(tmp_path / "dask", "--cold", env=env)
    assert remote.returncode == 0, remote.stderr
    assert "Dask, the scheduler tcp://127.0.0.1" in remote.stdout
    a, b = _rows(tmp_path / "local"), _rows(tmp_path / "dask")
    assert set(a) == set(b) == {"L=0.45,w=0.14", "L=0.45,w=0.16", "L=0.5,w=0.14", "L=0.5,w=0.16"}
    for k in a:
        assert a[k]["success"] == b[k]["success"] == "true", k
        assert (a[k]["L"], a[k]["w"]) == (b[k]["L"], b[k]["w"])
        assert a[k]["iterations"] == b[k]["iterations"], k
        for col in ("objective", "apex", "kickoff", "duration_s"):
            assert float(a[k][col]) == pytest.approx(float(b[k][col]), rel=1e-9, abs=1e-12), (k, col)
    # the client wrote the folders, the workers solved them
    pids = {str(w.pid) for w in workers}
    used = {json.loads((tmp_path / "dask" / k / "solution.json").read_text())["sweep"]["worker"].split(":")[-1]
            for k in b}
    assert used <= pids and used
    assert (tmp_path / "dask" / "map_apex.png").is_file()

    # Ctrl-C (SIGINT to the client) once a point is written: exit 130, the futures cancelled, the folder intact
    stopped = tmp_path / "interrupted"
    proc = subprocess.Popen([sys.executable, "-m", "ollie_mb.cli", "sweep", *GRID, "--scheduler", address, "--out",
                             str(stopped), "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)
    try:
        deadline = time.monotonic() + 300
        while not list(stopped.glob("*/solution.json")):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 130 and "interrupted" in stderr and "Traceback" not in stderr, stderr
    finished = [p.parent.name for p in stopped.glob("*/solution.json")]
    assert finished and all(json.loads((stopped / k / "solution.json").read_text())["success"] for k in finished)
    with distributed.Client(address, timeout=60) as client:
        deadline = time.monotonic() + 60
        while any(client.processing().values()):  # nothing of the interrupted sweep still runs
            assert time.monotonic() < deadline, client.processing()
            time.sleep(0.2)

    # warm starts, and one worker killed (SIGKILL) while it solves a point: no result lost
    out = tmp_path / "killed"
    victim, survivor = workers
    proc = subprocess.Popen([sys.executable, "-m", "ollie_mb.cli", "sweep", *GRID, "--scheduler", address, "--out",
                             str(out), "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)
    try:
        with distributed.Client(address, timeout=60) as client:
            addr = next(ad for ad, pid in client.run(os.getpid).items() if pid == victim.pid)
            deadline = time.monotonic() + 300
            while not (list(out.glob("*/solution.json")) and client.processing().get(addr)):
                assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
                time.sleep(0.05)
            os.kill(victim.pid, signal.SIGKILL)  # the seed is written, the victim is running a solve
            victim.wait(timeout=30)
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 0, stderr
    rows = _rows(out)
    assert set(rows) == set(a) and all(r["success"] == "true" for r in rows.values()), rows
    assert all((out / k / "solution.json").is_file() and (out / k / "trajectory.csv").is_file() for k in rows)
    assert {r["start"] for r in rows.values()} >= {"cold", "warm"}
    solved_by = [json.loads((out / k / "solution.json").read_text())["sweep"]["worker"] for k in rows]
    assert any(w.endswith(f":{survivor.pid}") for w in solved_by)

    # the interrupted sweep, run again (one worker left): its finished points reused, the rest solved
    again = _sweep(stopped, "--scheduler", address)
    assert again.returncode == 0, again.stderr
    rows = _rows(stopped)
    assert len(rows) == 4 and all(r["success"] == "true" for r in rows.values())
    assert {k for k, r in rows.items() if r["reused"] == "true"} == set(finished)


@pytest.mark.parametrize("reply", [b"", b"HTTP/1.0 400 Bad Request\r\n\r\n"])
def test_an_address_where_something_else_answers_is_bad_input_not_a_hang(monkeypatch, reply):
    """A server that accepts the connection but is not Dask's (silent, or a web server's reply): ``Client`` alone
    would wait for its handshake for ever; the sweep says what is there, within the connect timeout."""
    import threading

    from ollie_mb.errors import InputError
    from ollie_mb.sweep import executors

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    port = server.getsockname()[1]
    held = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            held.append(conn)
            if reply:
                conn.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT_S", 2.0)
    t0 = time.monotonic()
    try:
        with pytest.raises(InputError, match=rf"--scheduler tcp://127.0.0.1:{port}: .*(not as a Dask scheduler|cannot reach)"):
            executors.DaskExecutor(f"tcp://127.0.0.1:{port}", 1)
    finally:
        server.close()
        for c in held:
            c.close()
    assert time.monotonic() - t0 < 10
