"""One solve of a sweep, as a worker runs it (a process of the local pool or a Dask worker).

:func:`solve_point` takes a plain task (the schedule's path *and* text, the
overrides, the warm-start trajectory itself) and returns the solved
:class:`~ollie_mb.trajectory.Trajectory` and its figure as bytes: it writes no
file of the sweep (the client does, so a worker on another machine needs no
shared disk).

Worker-local state: each worker process keeps, between tasks, the last few NLPs
it built with their IPOPT solvers (:data:`ollie_mb.solve.solver.SHARED`, keyed
by everything of the problem but the limits of its knot constraints); parameters
that enter only bounds (``jump_height`` of the ollie: ``y(T/2)`` is a constraint
row whose bounds are the height) keep the NLP, so a sweep over them transcribes
it and makes IPOPT's solver once per worker.  The traced Pinocchio functions are
cached per model as well (:mod:`ollie_mb.symbolic`), and loaded schedule files
per sha256.
"""

from __future__ import annotations

import hashlib
import os
import socket
import tempfile
import threading
import time
from pathlib import Path

from ..errors import InputError
from .values import format_value

_schedule_files: dict = {}
_lock = threading.Lock()
_stats = {"built": 0, "reused": 0}


def cached_solver(sch):
    """A :class:`~ollie_mb.solve.solver.Solver` for ``sch``; returns (solver, reused).

    The NLPs and their IPOPT solvers live in the solve module's per-process store
    (:data:`ollie_mb.solve.solver.SHARED`): ``reused`` says whether this process had already
    built the NLP ``sch`` needs (a coarse-to-fine start shares its coarse grids' too)."""
    from ..solve.solver import SHARED, Solver

    t0 = time.perf_counter()
    with _lock:
        misses = SHARED.misses
        solver = Solver.create(sch)
        solver.nlp  # the fine grid's, built now (a coarse start builds it lazily): counted here
        reused = SHARED.misses == misses
        _stats["reused" if reused else "built"] += 1
    solver.build_time_s = time.perf_counter() - t0
    return solver, reused


def cache_stats() -> dict:
    """How many solvers this process built and reused (for tests and the benchmark)."""
    from ..solve.solver import SHARED

    with _lock:
        return {**_stats, "held": len(SHARED.items), "pid": os.getpid()}


def _schedule_path(task: dict) -> str | None:
    """The schedule file to load: the client's path when this machine holds the same file, else a copy of its text."""
    path, text, sha = task.get("schedule"), task.get("schedule_text"), task.get("schedule_sha256")
    if path is None or text is None:
        return path
    try:
        if hashlib.sha256(Path(path).read_bytes()).hexdigest() == sha:
            return path
    except OSError:
        pass
    with _lock:
        copy = _schedule_files.get(sha)
        if copy is None or not Path(copy).is_file():
            folder = Path(tempfile.mkdtemp(prefix="ollie-mb-schedule-"))
            copy = folder / Path(path).name
            copy.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
            _schedule_files[sha] = str(copy)
    return str(copy)


def solve_point(task: dict) -> dict:
    """Solve one point of a sweep; return ``{"trajectory", "png", "worker", "reused_solver"}``.

    ``task``: ``schedule`` (path), ``schedule_text`` and ``schedule_sha256`` (its content, for a worker that
    does not share the client's disk), ``overrides``, ``point`` (parameter -> value), ``warm`` (a solved
    neighbour's :class:`~ollie_mb.trajectory.Trajectory` or None), ``warm_from`` (its point), ``solver``
    (replaced IPOPT settings), ``plot`` (draw trajectory.png).  A warm solve that fails is retried cold with the
    same solver; the better of the two is kept.  A solver failure is a result, not an exception.
    """
    from ..schedule import load_schedule

    t0 = time.perf_counter()
    path = _schedule_path(task)
    sch = with_solver_options(load_schedule(path, task["overrides"]), task.get("solver"))
    solver, reused = cached_solver(sch)
    attempts = []
    traj = None
    warm = task.get("warm")
    if warm is not None:
        traj = solver.run(warm=warm)
        attempts.append({"start": "warm", "status": traj.info["status"], "success": traj.success,
                         "iterations": traj.info["iterations"], "solve_time_s": traj.info["solve_time_s"]})
    if traj is None or not traj.success:
        cold = solver.run()
        attempts.append({"start": "cold", "status": cold.info["status"], "success": cold.success,
                         "iterations": cold.info["iterations"], "solve_time_s": cold.info["solve_time_s"]})
        if traj is None or cold.success or cold.info["max_violation"] <= traj.info["max_violation"]:
            traj = cold
    start = "+".join(a["start"] for a in attempts).replace("warm+cold", "warm>cold")
    kept = "warm" if traj.info.get("warm_start") else "cold"
    point = dict(task["point"])
    if task.get("schedule") and path != task.get("schedule"):
        traj.info["schedule"] = {**traj.info["schedule"], "path": str(task["schedule"])}  # the client's file
    worker = f"{socket.gethostname()}:{os.getpid()}"
    traj.info["sweep"] = {
        "params": list(point), "point": point, "start": start, "kept": kept,
        "warm_from": task.get("warm_from") if warm is not None else None,
        "attempts": attempts, "total_time_s": time.perf_counter() - t0,
        "solver": sch.spec.solver.model_dump(), "worker": worker, "reused_solver": reused,
    }
    if len(point) == 1:
        (name, value), = point.items()
        traj.info["sweep"].update(param=name, value=value)
    png = None
    if task.get("plot", True):
        png = _figure_bytes(traj, ", ".join(f"{k} = {format_value(v)}" for k, v in point.items()))
    return {"trajectory": traj, "png": png, "worker": worker, "reused_solver": reused}


def _figure_bytes(traj, label: str) -> bytes | None:
    try:
        from ..plots import plot_trajectory

        with tempfile.TemporaryDirectory(prefix="ollie-mb-fig-") as tmp:
            path = Path(tmp) / "trajectory.png"
            plot_trajectory(traj, path, title=f"{traj.info.get('schedule_name', '')}, {label}: {traj.info['status']}")
            return path.read_bytes()
    except Exception:  # a figure is not worth losing the solve for
        return None


def read_warm(folder) -> object | None:
    """The trajectory in ``folder`` to warm-start from, or None when it cannot be read."""
    from ..trajectory import Trajectory

    try:
        return Trajectory.read(folder)
    except InputError:
        return None


def with_solver_options(sch, options: dict | None):
    """``sch`` with some of its IPOPT settings (``solver:`` of the schedule) replaced; raises InputError."""
    if not options:
        return sch
    from pydantic import ValidationError

    from ..schedule import Solver as SolverSpec

    spec = sch.spec
    try:
        solver = SolverSpec.model_validate({**spec.solver.model_dump(), **options})
    except ValidationError as exc:
        raise InputError("solver options: " + "; ".join(
            f"{'.'.join(str(x) for x in e['loc'])}: {e['msg']}" for e in exc.errors())) from None
    return sch.replace(spec=spec.model_copy(update={"solver": solver}))


__all__ = ["solve_point", "cached_solver", "cache_stats", "read_warm", "with_solver_options"]
