"""Solve one schedule over a grid of values of its parameters (``ollie-mb sweep``).

``ollie-mb sweep --param NAME --values SPEC [--param NAME2 --values SPEC2 ...]``
solves the schedule once per point of the grid: the cartesian product of the
axes, or with ``--zip`` the axes read side by side.  A NAME is a schedule
parameter or a xacro argument of its model.  It writes

- one result folder per point, ``DIR/NAME=VALUE/`` (``DIR/L=0.4,w=0.12/`` for
  several parameters), in the trajectory format of MODEL.md
  (``trajectory.csv``, ``effort.csv``, ``trajectory.png``, ``solution.json``
  written last); ``solution.json["sweep"]`` says how the point was solved (warm
  or cold start, from which neighbour, on which worker);
- ``DIR/summary.csv``: one row per point, a column per swept parameter (status,
  iterations, times, the schedule's report figures, peak forces and efforts,
  the start, why it failed);
- figures (:mod:`ollie_mb.sweep.figures`): for one parameter ``family_JOINT.png``
  and ``report_NAME.png``; for two, ``map_NAME.png`` heat maps of report figures;
- with ``--html``, ``DIR/sweep.html``: the successful solves animated in one place.

Where the solves run (:mod:`ollie_mb.sweep.executors`): a local process pool
(default), or Dask (``--scheduler ADDRESS`` or ``OLLIE_MB_SCHEDULER``; ``local``
starts a LocalCluster).  Workers return each trajectory; this process (the
client) writes the folders as results arrive.

Order and warm starts (:mod:`ollie_mb.sweep.grid`): seeds are solved cold (the
point nearest the schedule's own values, which its author presumably solved; a
few more spread out with more than 3 workers), then the sweep grows outward
from the solved points, each warm-started from its nearest successfully solved
neighbour by scaled distance.  A warm solve that fails is retried cold; the
summary's ``start`` column records ``cold``, ``warm`` or ``warm>cold``.

Resuming: a point whose folder already holds a complete ``solution.json`` for
the same schedule file (sha256), model (sha256), parameter values and solver
settings is reused, not solved again (``--retry-failed`` solves the failed ones
again).  A folder whose ``solution.json`` is missing is incomplete: it is
written last, atomically, and a stale one is removed before its point is solved
again.

One point that fails, raises, or whose worker dies does not stop the others (a
point whose worker died is tried once more, then reported); the summary says
which failed and why.  Exit codes: 0 every point solved, 1 some did not
(everything is still written), 2 bad input, 130 interrupted (Ctrl-C cancels
what runs; finished folders stay).

Nothing here knows what the model is: names come from the schedule.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError, did_you_mean
from .grid import Item, make_points, pick, scaled_coords, seeds
from .results import error_row, reusable, summary_csv, summary_row
from .values import format_value, is_number, joint_unit, point_name
from .worker import with_solver_options

SUMMARY_NAME = "summary.csv"
HTML_NAME = "sweep.html"


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the rows of ``summary.csv`` (in grid order) and the files written.

    ``param`` is the swept parameter of a one-parameter sweep, the names joined by
    ``,`` otherwise (``params`` lists them).
    """

    param: str
    rows: list[dict]
    out: Path
    summary: Path
    figures: list[Path] = field(default_factory=list)
    html: Path | None = None
    wall_time_s: float = 0.0
    params: list[str] = field(default_factory=list)
    executor: str = ""
    solves: int = 0  # points solved in this run (not reused)

    @property
    def all_succeeded(self) -> bool:
        return all(r.get("success") for r in self.rows)


def known_names(sch) -> tuple[list[str], list[str]]:
    """The schedule's parameter names and the model's xacro argument names."""
    return list(sch.parameters), list(sch.model.args)


def check_param(sch, param: str, sets: dict) -> None:
    """``param`` is a schedule parameter or a xacro argument, and not also given with ``--set``."""
    params, args = known_names(sch)
    if param not in params and param not in args:
        raise InputError(
            f"--param '{param}': not a parameter of the schedule {sch.path.name} nor an argument of its model "
            f"{sch.model.path.name}{did_you_mean(param, params + args)}; schedule parameters: "
            f"{', '.join(params) or 'none'}; model arguments: {', '.join(args) or 'none'}")
    if param in sets:
        raise InputError(f"--set {param}=...: '{param}' is the swept parameter (--param); give it only in --values")


def plan(schedule_path, params: list[str], values: list[list], sets: dict, out: Path, solver: dict | None = None,
         zipped: bool = False) -> list[Item]:
    """Validate everything up front: the schedule, each parameter, every point; the items in grid order."""
    from ..schedule import load_schedule

    base = load_schedule(schedule_path, sets)
    for p in params:
        check_param(base, p, sets)
    with_solver_options(base, solver)
    points = make_points(params, values, zipped)
    coords = scaled_coords(points)
    items = []
    for i, (pt, xy) in enumerate(zip(points, coords)):
        over = {**sets, **pt}
        try:
            sch = load_schedule(base.path, over)
        except InputError as exc:
            label = ", ".join(f"{k}={format_value(v)}" for k, v in pt.items())
            raise InputError(f"--values: {label}: {exc}", exc.problems) from None
        items.append(Item(i, pt, xy, over, out / point_name(pt), with_solver_options(sch, solver)))
    return items


def _axes(param, values) -> tuple[list[str], list[list]]:
    """(names, value lists) from run_sweep's ``param`` (a name or a list) and ``values``."""
    if isinstance(param, str):
        return [param], [list(values)]
    params = list(param)
    vals = [list(v) for v in values]
    if len(params) != len(vals):
        raise InputError(f"{len(params)} parameter(s) but {len(vals)} value list(s); expected one list each")
    return params, vals


# --------------------------------------------------------------------------- the sweep
def run_sweep(schedule_path, param, values: list, sets: dict | None = None, *, jobs: int | None = None,
              out: str | Path = "sweep", html: bool = False, warm: bool | None = None, retry_failed: bool = False,
              plot_joints: list[str] | None = None, progress: bool = True, log=None,
              solver: dict | None = None, reuse: bool = True, zipped: bool = False, scheduler: str | None = None,
              maps: list[str] | None = None) -> SweepResult:
    """Solve the schedule at ``schedule_path`` (None: the shipped one) at each point of a grid.

    ``param`` is one name with ``values`` its values, or a list of names with
    ``values`` a list of value lists (the cartesian product; ``zipped``: side
    by side).  ``sets`` are further overrides (``--set``); ``jobs`` worker
    processes (default: the number of CPUs); ``scheduler`` a Dask scheduler
    address or ``"local"`` (None: the local process pool); ``warm``
    warm-starts from solved neighbours (None: unless the schedule starts on a
    coarse grid, ``solver.start: coarse``, whose cold start is the better one:
    :func:`warm_by_default`); ``retry_failed`` solves again the
    points whose reused result failed; ``solver`` replaces some of the
    schedule's IPOPT settings (e.g. ``{"max_iter": 300}``); ``reuse=False``
    solves every point again; ``maps`` the report figures drawn as heat maps of
    a 2-D sweep (default: all).  Returns a :class:`SweepResult`; raises
    :class:`InputError` for bad input before anything is solved.
    """
    t_start = time.perf_counter()
    sets = dict(sets or {})
    jobs = int(jobs or os.cpu_count() or 1)
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: expected at least 1 process")
    params, value_lists = _axes(param, values)
    out = Path(out)
    _check_out(out)
    # a LocalCluster starts its workers (~0.5-1 s) while the points are planned (their schedules and models loaded)
    early = _start_local_cluster(scheduler, jobs, value_lists, zipped, log)
    try:
        items = plan(schedule_path, params, value_lists, sets, out, solver, zipped)
    except BaseException:
        _discard(early)
        raise
    sch0 = items[0].schedule
    if warm is None:
        warm = warm_by_default(sch0)
    plot_joints = _plot_joints(sch0, plot_joints)
    maps = _check_maps(sch0, maps)
    say = log or (lambda text: None)
    if reuse:
        _reuse(items, solver, retry_failed)
    n_reused = sum(it.state == "done" for it in items)
    todo = [it for it in items if it.state == "pending"]
    where, figs, page = _run(items, todo, out, early, scheduler, jobs, say, progress, n_reused, params, warm,
                             schedule_path, sets, solver, sch0, plot_joints, maps, zipped, html)
    rows = [it.row for it in items]
    return SweepResult(",".join(params), rows, out, out / SUMMARY_NAME, figs, page, time.perf_counter() - t_start,
                       params, where, len(todo))


def _reuse(items, solver, retry_failed: bool) -> None:
    """Mark done the points whose folder already holds a result of the same problem (a failed one only
    without ``retry_failed``)."""
    for it in items:
        info = reusable(it.folder, it.schedule, solver)
        if info is not None and (info.get("success") or not retry_failed):
            it.row = summary_row(info, it.folder, reused=True, point=it.point)
            it.success, it.state = bool(info.get("success")), "done"


def _run(items, todo, out: Path, early, scheduler, jobs: int, say, progress, n_reused: int, params, warm: bool,
         schedule_path, sets, solver, sch0, plot_joints, maps, zipped: bool, html: bool):
    """Solve the pending points (``todo``) on the executor, then write the summary, the figures and the page:
    ``(where the points were solved, figures, page)``.  The executor is connected before ``out`` is made (an
    unreachable scheduler is bad input and leaves no folder behind) and closed before this returns."""
    from ..trajectory import atomic_write
    from .executors import make_executor
    from .figures import figures

    summary = out / SUMMARY_NAME

    def write_summary():
        atomic_write(summary, summary_csv([it.row for it in items if it.row is not None]))

    if early is not None:
        ex = early.result() if todo else _discard(early)
    else:
        ex = make_executor(scheduler, min(jobs, len(todo)), say) if todo else None
    out.mkdir(parents=True, exist_ok=True)
    bar = _progress(len(items), n_reused, ",".join(params), progress)
    if n_reused:
        say(f"reusing {n_reused} of {len(items)} solved point(s) in {out}/")
    where, closing, page = "", None, None
    if ex is not None:
        anchor = _base_values(schedule_path, sets, params)
        where = _solve_all(items, ex, warm, bar, say, write_summary, anchor, solver, sch0)
        # the workers end while the figures are drawn (a LocalCluster's take ~0.5 s), and before this returns
        closing = threading.Thread(target=ex.close, name="ollie-mb: end the sweep's workers")
        closing.start()
    try:
        if bar is not None:
            bar.close()
        write_summary()
        figs = figures(items, params, plot_joints, out, sch0, maps, zipped)
        if html:
            page = _html(items, out, say)
    finally:
        if closing is not None:
            closing.join()
    return where, figs, page


def _start_local_cluster(scheduler, jobs: int, value_lists, zipped: bool, log):
    """For ``scheduler`` ``"local"``: a future of the LocalCluster's executor, started in a thread now (one
    worker per point at most); None otherwise."""
    if scheduler != "local":
        return None
    from concurrent.futures import ThreadPoolExecutor

    from .executors import make_executor

    points = len(value_lists[0]) if zipped else math.prod(len(v) for v in value_lists)
    starter = ThreadPoolExecutor(1, thread_name_prefix="ollie-mb: start the LocalCluster")
    future = starter.submit(make_executor, scheduler, max(1, min(jobs, points)), log)
    starter.shutdown(wait=False)
    return future


def _discard(future) -> None:
    """Close the executor a future gives (or gave up on); returns None."""
    if future is None:
        return None
    try:
        future.result().close()
    except Exception:  # it did not start: nothing to close
        pass
    return None


def warm_by_default(sch) -> bool:
    """Whether a sweep of ``sch`` warm-starts each point from a solved neighbour when not told.

    Not for a schedule with a coarse-to-fine start (``solver.start: coarse``): measured on the
    default ollie (Fig. 5 sweep, 0.25-0.5 m), a warm start from the neighbour's motion (primal
    point only, IPOPT's cold barrier) took 30-134 fine iterations, the coarse-to-fine start
    18-47 fine iterations after a coarse solve that costs about a fifth of a fine iteration per
    iteration (experiments/studies/speed_history.md, "Speed"); and cold points need not wait for neighbours,
    so the workers start at once."""
    so = sch.spec.solver
    coarsens = so.start == "coarse" and max(ph.knots for ph in sch.spec.phases) > so.coarse_knots
    return not coarsens


def _base_values(schedule_path, sets, params) -> dict:
    """The swept parameters' values in the schedule itself (before the sweep overrides them)."""
    from ..schedule import load_schedule

    try:
        values = load_schedule(schedule_path, sets).all_parameters()
    except InputError:
        return {}
    return {p: values.get(p) for p in params}


def _task(it: Item, nb: Item | None, solver, sch0) -> dict:
    """What a worker needs to solve ``it``: plain data (the warm start's trajectory itself, the schedule's text)."""
    from .worker import read_warm

    warm = read_warm(nb.folder) if nb is not None else None
    path = Path(it.schedule.path)
    return {"schedule": str(path), "schedule_text": path.read_text(encoding="utf-8"),
            "schedule_sha256": it.schedule.sha256, "overrides": it.overrides, "point": it.point,
            "warm": warm, "warm_from": nb.point if (nb is not None and warm is not None) else None,
            "plot": True, "solver": solver}


def _write_result(it: Item, result: dict) -> dict:
    """Write a solved point's folder (figure, CSVs, ``solution.json`` last); its summary row."""
    traj = result["trajectory"]
    it.folder.mkdir(parents=True, exist_ok=True)
    png = it.folder / "trajectory.png"
    if result.get("png"):
        fd, tmp = tempfile.mkstemp(dir=it.folder, prefix=".trajectory.", suffix=".png.tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(result["png"])
            os.replace(tmp, png)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    else:
        png.unlink(missing_ok=True)
    traj.write(it.folder)  # solution.json last
    return summary_row(traj.info, it.folder, reused=False, point=it.point)


def _solve_all(items, ex, warm, bar, say, write_summary, anchor, solver, sch0) -> str:
    """Run the pending items on executor ``ex``, writing each result as it arrives; a description of ``ex``."""
    first = seeds(items, ex.capacity(), anchor)
    where = ex.describe()
    say(f"solving {sum(it.state == 'pending' for it in items)} point(s) on {where}")

    def submit(it: Item, nb: Item | None):
        (it.folder / "solution.json").unlink(missing_ok=True)  # a stale result must not look complete meanwhile
        task = _task(it, nb, solver, sch0)
        it.state = "running"
        ex.submit(it, task)

    try:
        while True:
            cap = ex.in_flight() if hasattr(ex, "in_flight") else ex.capacity()
            while sum(it.state == "running" for it in items) < cap:
                if first:
                    it = first.pop(0)
                    if it.state == "pending":
                        submit(it, None)
                    continue
                nxt = pick(items, warm)
                if nxt is None:
                    break
                submit(*nxt)
            if not any(it.state == "running" for it in items):
                break
            for it, result, error, lost in ex.poll(0.5):
                if result is not None:
                    try:
                        row = _write_result(it, result)
                    except InputError as exc:
                        row = error_row(it.point, it.value, it.folder, f"writing the result: {exc}")
                elif lost and it.lost < 1:
                    it.lost += 1
                    it.state = "pending"
                    _say(bar, say, f"{it.label}: {error}; solving it again")
                    continue
                else:
                    row = error_row(it.point, it.value, it.folder, error)
                it.row, it.success, it.state = row, bool(row.get("success")), "done"
                _log_row(say, it, row, bar)
                write_summary()
                if bar is not None:
                    bar.update(1)
            if bar is not None and _counts(items) != bar.postfix:
                bar.set_postfix_str(_counts(items), refresh=True)
    except BaseException:
        ex.terminate()
        raise
    return where


def _counts(items) -> str:
    done = [it for it in items if it.state == "done"]
    failed = sum(not it.success for it in done)
    running = sum(it.state == "running" for it in items)
    return f"done {len(done) - failed}, failed {failed}, running {running}"


def _say(bar, say, text) -> None:
    if bar is not None:
        bar.write(text)
    else:
        say(text)


def _log_row(say, it, row, bar) -> None:
    if row.get("success"):
        extra = ", ".join(f"{k.replace('report:', '')} {row[k]:.4g}" for k in row
                          if k.startswith("report:") and isinstance(row[k], (int, float)))
        text = (f"{it.label}: solved ({row.get('start')}, {row.get('iterations')} it, "
                f"{(row.get('total_time_s') or 0):.1f} s)" + (f"; {extra}" if extra else ""))
    else:
        text = f"{it.label}: NOT solved ({row.get('start') or '-'}): {row.get('why')}"
    _say(bar, say, text)


def _progress(total: int, initial: int, name: str, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, desc=f"sweep {name}", unit="point", file=sys.stderr,
                dynamic_ncols=True, mininterval=0.5)


def _check_maps(sch, maps: list[str] | None) -> list[str]:
    names = list(sch.spec.report)
    if maps is None:
        return names
    bad = [m for m in maps if m not in names]
    if bad:
        raise InputError(f"--map: the schedule {sch.path.name} reports no {', '.join(repr(b) for b in bad)}"
                         f"{did_you_mean(bad[0], names)}; its report figures: {', '.join(names) or 'none'}")
    return list(maps)


def _check_out(out: Path) -> None:
    p = out
    while not p.exists() and p != p.parent:
        p = p.parent
    if p == out and not p.is_dir():
        raise InputError(f"--out {out}: expected an output folder, found a file")
    if not p.is_dir():
        raise InputError(f"--out {out}: the folder cannot be created: {p} is a file, not a folder")
    if not os.access(p, os.W_OK):
        raise InputError(f"--out {out}: the folder cannot be written ({p} is not writable)")
    try:  # what access() cannot tell (a read-only or special file system, /proc): a real try, removed at once
        os.rmdir(tempfile.mkdtemp(dir=p, prefix=".ollie-mb-write-test."))
    except OSError as exc:
        raise InputError(f"--out {out}: the folder cannot be written in {p} ({exc.strerror or exc})") from None


def _plot_joints(sch, joints: list[str] | None) -> list[str]:
    names = list(sch.model.joint_names)
    if joints:
        bad = [j for j in joints if j not in names]
        if bad:
            raise InputError(f"--plot: the model has no joint {', '.join(repr(b) for b in bad)}"
                             f"{did_you_mean(bad[0], names)}; its joints: {', '.join(names)}")
        return list(joints)
    spec = sch.spec
    out = [r.joint for r in spec.report.values() if r.joint is not None and not r.derivative]
    out += [n for n, js in spec.joints.items() if js.control is not None]
    out = [j for j in dict.fromkeys(out) if j in names]
    return out or names[:1]


def _html(items, out: Path, say) -> Path | None:
    from .figures import solved_trajectories

    solved = solved_trajectories(items)
    if not solved:
        say("--html: no point solved; no page written")
        return None
    try:
        from ..view import write_html
    except ImportError as exc:
        raise InputError(f"--html: the viewer is not available ({exc})") from None
    path = out / HTML_NAME
    write_html([tr for _, tr in solved], path, overlay=True, names=[point_name(it.point) for it, _ in solved])
    return path


__all__ = ["run_sweep", "plan", "SweepResult", "check_param", "with_solver_options", "known_names", "joint_unit",
           "SUMMARY_NAME", "HTML_NAME", "is_number"]
