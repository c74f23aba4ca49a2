"""Solve one schedule over a range of values of one of its parameters.

``ollie-mb sweep --param NAME --values SPEC`` solves the schedule once per value
of ``NAME`` (a schedule parameter or a xacro argument of its model), in
parallel processes, and writes

- one result folder per value, ``DIR/NAME=VALUE/``, in the trajectory format of
  MODEL.md (``trajectory.csv``, ``effort.csv``, ``solution.json`` written last,
  ``trajectory.png``); ``solution.json["sweep"]`` says how the value was solved
  (warm or cold start, from which neighbour);
- ``DIR/summary.csv``: one row per value (status, iterations, times, the
  schedule's report figures, peak forces and efforts, the start, why it failed);
- ``DIR/family_JOINT.png``: each plotted joint against time for every value
  that solved (by default the joints the schedule reports on and the
  motion-controlled joints);
- with ``--html``, ``DIR/sweep.html``: the successful solves animated in one
  place.

Order and warm starts: the values are sorted; one seed value is solved cold (the
one nearest the schedule's own value of the parameter, which its author
presumably solved; the middle one for words; a few more spread out with more
than 3 processes), then the sweep grows outward from the solved values, each new
value warm-started from its nearest successfully solved neighbour.  A warm solve that fails is retried cold; the
summary's ``start`` column records ``cold``, ``warm`` or ``warm>cold``.

Resuming: a value whose folder already holds a complete ``solution.json`` for the
same schedule file (sha256), model (sha256) and parameter values is reused, not
solved again (``--retry-failed`` solves the failed ones again).  A folder whose
``solution.json`` is missing is incomplete: ``Trajectory.write`` writes it last,
atomically, and a stale one is removed before its value is solved again.

One value that fails (or whose worker raises) does not stop the others; the
summary says which failed and why.  Exit codes: 0 every value solved, 1 some did
not (everything is still written), 2 bad input, 130 interrupted.

Nothing here knows what the model is: names come from the schedule.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import signal
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from pathlib import Path

from .errors import InputError, did_you_mean

SUMMARY_NAME = "summary.csv"
HTML_NAME = "sweep.html"


# --------------------------------------------------------------------------- values
def parse_values(spec: str) -> list:
    """The values of ``SPEC``: ``start:stop:step`` (stop included within rounding) or a comma list.

    A range of integers gives integers; otherwise the values are computed in
    decimal arithmetic (``0.15:0.55:0.05`` gives exactly 0.15, 0.2, ..., 0.55).
    A comma list's items are read as YAML (numbers, or words such as
    ``newton,guard``).  Raises :class:`InputError` for a bad SPEC.
    """
    import yaml

    from .schedule import _non_finite

    text = str(spec).strip()
    if not text:
        raise InputError("--values: expected start:stop:step or a comma list, found nothing")
    if ":" in text:
        parts = [p.strip() for p in text.split(":")]
        if len(parts) != 3 or not all(parts):
            raise InputError(f"--values {spec!r}: expected start:stop:step (three numbers), e.g. 0.25:0.55:0.05")
        try:
            start, stop, step = (Decimal(p) for p in parts)
        except InvalidOperation:
            raise InputError(f"--values {spec!r}: expected three numbers start:stop:step, e.g. 0.25:0.55:0.05") from None
        if not all(d.is_finite() for d in (start, stop, step)):
            raise InputError(f"--values {spec!r}: expected finite numbers")
        if any(d != 0 and not -30 <= d.adjusted() <= 15 for d in (start, stop, step)):
            raise InputError(f"--values {spec!r}: expected numbers of magnitude between 1e-30 and 1e15")
        if step == 0:
            raise InputError(f"--values {spec!r}: the step is 0; expected a non-zero step")
        if (stop - start) * step < 0:
            raise InputError(f"--values {spec!r}: a step of {step} never goes from {start} to {stop}; "
                             f"expected a step of the sign of stop - start")
        span = (stop - start) / step
        if span > 10000:  # before int(): a span of 1e999999999 would take forever to convert
            raise InputError(f"--values {spec!r}: more than 10000 values; expected at most 10000")
        n = int(span + Decimal("1e-9"))  # stop included within rounding
        if n + 1 > 10000:
            raise InputError(f"--values {spec!r}: {n + 1} values; expected at most 10000")
        integral = all(_is_int_literal(p) for p in parts)
        vals = [start + i * step for i in range(n + 1)]
        return [int(v) if integral else float(v) for v in vals]
    out = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            raise InputError(f"--values {spec!r}: an empty item in the comma list")
        try:
            v = yaml.safe_load(item)
        except yaml.YAMLError:
            v = item
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            v = item
        if _non_finite(v) or _non_finite(item):
            raise InputError(f"--values {spec!r}: {item!r} is not a finite number")
        out.append(v)
    return out


def _is_int_literal(text: str) -> bool:
    t = text.lstrip("+-")
    return t.isdigit()


def format_value(v) -> str:
    """A value as written in folder names and tables: ``0.35``, ``65``, ``1e-05``, ``guard``."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.12g}"
    return str(v)


def folder_name(param: str, value) -> str:
    """``NAME=VALUE`` (characters that cannot be in a file name replaced by ``_``)."""
    text = f"{param}={format_value(value)}"
    return "".join("_" if c in '/\\\0' else c for c in text)


def _numeric(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


# --------------------------------------------------------------------------- plan
@dataclass
class Item:
    """One value of the sweep: its overrides, folder, and what became of it."""

    index: int  # position in sorted order
    value: object
    overrides: dict
    folder: Path
    schedule: object = None  # the loaded Schedule (main process only)
    row: dict | None = None  # the summary row once done
    success: bool = False
    state: str = "pending"  # pending, running, done


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the rows of ``summary.csv`` (in value order) and the files written."""

    param: str
    rows: list[dict]
    out: Path
    summary: Path
    figures: list[Path] = field(default_factory=list)
    html: Path | None = None
    wall_time_s: float = 0.0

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


def _sort_values(values: list) -> list:
    if all(_numeric(v) for v in values):
        return sorted(values)
    return list(values)


def with_solver_options(sch, options: dict | None):
    """``sch`` with some of its IPOPT settings (``solver:`` of the schedule) replaced; raises InputError."""
    if not options:
        return sch
    from pydantic import ValidationError

    from .schedule import Solver as SolverSpec

    spec = sch.spec
    try:
        solver = SolverSpec.model_validate({**spec.solver.model_dump(), **options})
    except ValidationError as exc:
        raise InputError("solver options: " + "; ".join(
            f"{'.'.join(str(x) for x in e['loc'])}: {e['msg']}" for e in exc.errors())) from None
    sch.spec = spec.model_copy(update={"solver": solver})
    return sch


def plan(schedule_path, param: str, values: list, sets: dict, out: Path, solver: dict | None = None) -> list[Item]:
    """Validate everything up front: the schedule, ``param``, every value; the items in sorted order."""
    from .schedule import load_schedule

    base = load_schedule(schedule_path, sets)
    check_param(base, param, sets)
    with_solver_options(base, solver)
    if not values:
        raise InputError("--values: no values")
    vals = _sort_values(values)
    names = [folder_name(param, v) for v in vals]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"--values: {', '.join(dup)} listed more than once; expected distinct values")
    items = []
    for i, v in enumerate(vals):
        over = {**sets, param: v}
        try:
            sch = load_schedule(base.path, over)
        except InputError as exc:
            raise InputError(f"--values: {param}={format_value(v)}: {exc}", exc.problems) from None
        items.append(Item(i, v, over, out / folder_name(param, v), with_solver_options(sch, solver)))
    return items


# --------------------------------------------------------------------------- reuse
def _same(a, b) -> bool:
    """Equal after a JSON round trip (what solution.json holds)."""
    from .trajectory import _jsonable

    return json.loads(json.dumps(_jsonable(a))) == json.loads(json.dumps(_jsonable(b)))


def reusable(folder: Path, sch, solver: dict | None = None) -> dict | None:
    """``solution.json`` of ``folder`` when it is complete and was solved from the same schedule, model, values
    and solver settings (``solver``: the options that replaced the schedule's, if any)."""
    from .trajectory import CSV_NAME, JSON_NAME

    try:
        info = json.loads((folder / JSON_NAME).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(info, dict) or not (folder / CSV_NAME).is_file():
        return None
    if (info.get("schedule") or {}).get("sha256") != sch.sha256:
        return None
    if (info.get("model") or {}).get("sha256") != sch.model.sha256:
        return None
    if not _same(info.get("parameters"), sch.all_parameters()):
        return None
    if "success" not in info or "status" not in info:
        return None
    stored = (info.get("sweep") or {}).get("solver")
    if stored is None and solver:
        return None
    if stored is not None and not _same(stored, sch.spec.solver.model_dump()):
        return None
    return info


# --------------------------------------------------------------------------- worker
def _worker_init() -> None:
    # Ctrl-C goes to the whole process group: the main process handles it and ends the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def solve_value(task: dict) -> dict:
    """Solve one value (in a worker process) and write its folder; return its summary row.

    ``task``: ``schedule`` (path), ``overrides``, ``folder``, ``param``, ``value``,
    ``warm`` (a solved neighbour's folder or None), ``warm_from`` (its value),
    ``plot`` (write trajectory.png).
    """
    from .schedule import load_schedule
    from .solve import Solver
    from .trajectory import JSON_NAME, Trajectory

    t0 = time.perf_counter()
    folder = Path(task["folder"])
    folder.mkdir(parents=True, exist_ok=True)
    (folder / JSON_NAME).unlink(missing_ok=True)  # a stale result must not look complete meanwhile
    sch = with_solver_options(load_schedule(task["schedule"], task["overrides"]), task.get("solver"))
    solver = Solver.create(sch)
    attempts = []
    traj = None
    warm_error = None
    if task.get("warm"):
        try:
            warm = Trajectory.read(task["warm"])
        except InputError as exc:
            warm, warm_error = None, str(exc)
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
    traj.info["sweep"] = {
        "param": task["param"], "value": task["value"], "start": start, "kept": kept,
        "warm_from": task.get("warm_from") if task.get("warm") else None,
        "attempts": attempts, "total_time_s": time.perf_counter() - t0,
        "solver": sch.spec.solver.model_dump(),
        **({"warm_error": warm_error} if warm_error else {}),
    }
    if task.get("plot", True):
        try:
            from .plots import plot_trajectory

            plot_trajectory(traj, folder / "trajectory.png",
                            title=f"{traj.info.get('schedule_name', '')}, {task['param']} = {format_value(task['value'])}: "
                                  f"{traj.info['status']}")
        except Exception:  # a figure is not worth losing the solve for
            pass
    traj.write(folder)  # solution.json last
    return summary_row(traj.info, folder, reused=False)


# --------------------------------------------------------------------------- summary
BASE_COLUMNS = ["value", "status", "success", "reused", "start", "warm_from", "iterations", "solve_time_s",
                "total_time_s", "objective", "max_violation", "duration_s"]
LAST_COLUMNS = ["worst_constraint", "why", "folder"]


def _why(info: dict) -> str:
    if info.get("success"):
        return ""
    if info.get("error"):
        return str(info["error"])
    from types import SimpleNamespace

    from .cli import failure_text

    opts = SimpleNamespace(**((info.get("sweep") or {}).get("solver") or {}))
    return failure_text(info, opts).replace(" The files are written, marked success: false.", "")


def summary_row(info: dict, folder: Path, reused: bool) -> dict:
    """One row of ``summary.csv`` from a ``solution.json`` dict."""
    sw = info.get("sweep") or {}
    row = {
        "value": sw.get("value"),
        "status": info.get("status"),
        "success": bool(info.get("success")),
        "reused": reused,
        "start": sw.get("start", ""),
        "warm_from": sw.get("warm_from"),
        "iterations": info.get("iterations"),
        "solve_time_s": info.get("solve_time_s"),
        "total_time_s": sw.get("total_time_s"),
        "objective": info.get("objective"),
        "max_violation": info.get("max_violation"),
        "duration_s": info.get("duration_s"),
    }
    for k, v in (info.get("report") or {}).items():
        row[f"report:{k}"] = v
    for p, v in (info.get("peak_forces") or {}).items():
        row[f"peak_force_{p}_N"] = v
    for j, v in (info.get("peak_effort") or {}).items():
        row[f"peak_effort_{j}"] = v
    row["worst_constraint"] = "" if info.get("success") else info.get("worst_constraint", "")
    row["why"] = _why(info)
    row["folder"] = str(folder)
    return row


def _error_row(item: Item, message: str) -> dict:
    return {"value": item.value, "status": "error", "success": False, "reused": False, "start": "",
            "worst_constraint": "", "why": message, "folder": str(item.folder)}


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return str(v)


def summary_csv(rows: list[dict]) -> str:
    """The text of ``summary.csv``: the base columns, the report figures, peaks, then why a value failed."""
    extra = []
    for r in rows:
        for k in r:
            if k not in BASE_COLUMNS and k not in LAST_COLUMNS and k not in extra:
                extra.append(k)
    cols = BASE_COLUMNS + extra + LAST_COLUMNS
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([c.replace("report:", "") for c in cols])
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def read_summary(path: str | Path) -> list[dict]:
    """The rows of a ``summary.csv`` (all values as text)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------------- scheduling
def _distance(a: Item, b: Item) -> float:
    if _numeric(a.value) and _numeric(b.value):
        return abs(float(a.value) - float(b.value))
    return abs(a.index - b.index)


def seeds(items: list[Item], jobs: int, anchor=None) -> list[Item]:
    """The values solved cold first.

    With a numeric ``anchor`` (the schedule's own value of the parameter, which
    its author presumably solved): the value nearest it, then with more
    processes others spread over the range.  Otherwise the middle value, or
    ``jobs // 2`` values spread out (each grows two ways).
    """
    pending = [it for it in items if it.state == "pending"]
    if not pending or any(it.success for it in items):
        return []
    k = max(1, min(jobs // 2, len(pending)))
    n = len(pending)
    spread = [pending[min(n - 1, int((2 * i + 1) * n / (2 * k)))] for i in range(k)]
    if _numeric(anchor) and all(_numeric(it.value) for it in pending):
        first = min(pending, key=lambda it: (abs(float(it.value) - float(anchor)), it.index))
        spread = [first] + [it for it in spread if it is not first][: k - 1]
    return spread


def pick(items: list[Item], warm: bool) -> tuple[Item, Item | None] | None:
    """The next value to solve and the solved neighbour to warm-start it from (None: cold), or None to wait.

    Prefers the pending value nearest a successful one (the frontier grows
    outward from the solved values; a value whose nearer neighbour is still
    running comes after those that have a solved one, but does not wait for it).
    With no success yet, waits while solves run, then tries cold the pending
    value nearest those that failed (or the middle one).
    """
    pending = [it for it in items if it.state == "pending"]
    if not pending:
        return None
    solved = [it for it in items if it.state == "done" and it.success]
    running = [it for it in items if it.state == "running"]
    if solved:
        best = None
        for it in pending:
            nb = min(solved, key=lambda s: (_distance(it, s), s.index))
            d = _distance(it, nb)
            # a pending value whose nearer neighbour is still running waits behind values whose neighbour is solved
            d_run = min((_distance(it, r) for r in running), default=math.inf)
            key = (d > d_run, d, abs(it.index - len(items) / 2))
            if best is None or key < best[0]:
                best = (key, it, nb)
        return best[1], (best[2] if warm else None)
    if running:
        return None
    tried = [it for it in items if it.state == "done"]
    if tried:  # next to the values that failed cold (the seeds), the likeliest to be within reach
        return min(pending, key=lambda it: (min(_distance(it, t) for t in tried), it.index)), None
    mid = (len(items) - 1) / 2
    return min(pending, key=lambda it: abs(it.index - mid)), None


# --------------------------------------------------------------------------- the sweep
def run_sweep(schedule_path, param: str, values: list, sets: dict | None = None, *, jobs: int | None = None,
              out: str | Path = "sweep", html: bool = False, warm: bool = True, retry_failed: bool = False,
              plot_joints: list[str] | None = None, progress: bool = True, log=None,
              solver: dict | None = None, reuse: bool = True) -> SweepResult:
    """Solve the schedule at ``schedule_path`` (None: the shipped one) for each value of ``param``.

    ``sets`` are further overrides (``--set``); ``jobs`` worker processes (default:
    the number of CPUs); ``warm`` warm-starts from solved neighbours; ``retry_failed``
    solves again the values whose reused result failed; ``solver`` replaces some of the
    schedule's IPOPT settings (e.g. ``{"max_iter": 300}``); ``reuse=False`` solves every
    value again.  Returns a :class:`SweepResult`; raises :class:`InputError` for bad
    input before anything is solved.
    """
    from .trajectory import atomic_write

    t_start = time.perf_counter()
    sets = dict(sets or {})
    jobs = int(jobs or os.cpu_count() or 1)
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: expected at least 1 process")
    out = Path(out)
    _check_out(out)
    items = plan(schedule_path, param, values, sets, out, solver)
    sch0 = items[0].schedule
    plot_joints = _plot_joints(sch0, plot_joints)
    out.mkdir(parents=True, exist_ok=True)
    summary = out / SUMMARY_NAME
    say = log or (lambda text: None)

    for it in items:
        info = reusable(it.folder, it.schedule, solver) if reuse else None
        if info is not None and (info.get("success") or not retry_failed):
            info.setdefault("sweep", {})["value"] = it.value
            it.row = summary_row(info, it.folder, reused=True)
            it.success, it.state = bool(info.get("success")), "done"

    def write_summary():
        rows = [it.row if it.row is not None else None for it in items]
        atomic_write(summary, summary_csv([r for r in rows if r is not None]))

    n_reused = sum(it.state == "done" for it in items)
    bar = _progress(len(items), n_reused, param, progress)
    if n_reused:
        say(f"reusing {n_reused} of {len(items)} solved value(s) in {out}/")
    todo = [it for it in items if it.state == "pending"]
    if todo:
        anchor = _base_value(schedule_path, sets, param)
        _solve_all(items, jobs, warm, param, bar, say, write_summary, anchor, solver)
    if bar is not None:
        bar.close()
    write_summary()

    figures = _figures(items, param, plot_joints, out, sch0)
    page = None
    if html:
        page = _html(items, param, out, say)
    rows = [it.row for it in items]
    return SweepResult(param, rows, out, summary, figures, page, time.perf_counter() - t_start)


def _base_value(schedule_path, sets, param):
    """The parameter's value in the schedule itself (before the sweep overrides it)."""
    from .schedule import load_schedule

    try:
        return load_schedule(schedule_path, sets).all_parameters().get(param)
    except InputError:
        return None


def _solve_all(items, jobs, warm, param, bar, say, write_summary, anchor=None, solver=None) -> None:
    import multiprocessing as mp

    def make_pool():
        return ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=mp.get_context("spawn"),
                                   initializer=_worker_init)

    pool = make_pool()
    running: dict = {}
    first = seeds(items, jobs, anchor)

    def submit(it: Item, nb: Item | None):
        task = {"schedule": str(it.schedule.path), "overrides": it.overrides, "folder": str(it.folder),
                "param": param, "value": it.value, "warm": str(nb.folder) if nb is not None else None,
                "warm_from": nb.value if nb is not None else None, "plot": True, "solver": solver}
        it.state = "running"
        running[pool.submit(solve_value, task)] = it

    try:
        while True:
            while len(running) < jobs:
                if first:
                    submit(first.pop(0), None)
                    continue
                nxt = pick(items, warm)
                if nxt is None:
                    break
                submit(*nxt)
            if not running:
                break
            done, _ = wait(list(running), return_when=FIRST_COMPLETED)
            broken = False
            for fut in done:
                it = running.pop(fut)
                try:
                    row = fut.result()
                except BrokenProcessPool:
                    row, broken = _error_row(it, "the worker process died (out of memory? killed?)"), True
                except Exception as exc:  # one value's error does not stop the others
                    row = _error_row(it, f"{type(exc).__name__}: {exc}".splitlines()[0])
                it.row, it.success, it.state = row, bool(row.get("success")), "done"
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix_str(f"{param}={format_value(it.value)} {'ok' if it.success else 'FAILED'}")
                _log_row(say, param, row, bar)
                write_summary()
            if broken:
                for fut, it in list(running.items()):  # the pool is gone: these were lost with it
                    it.state = "pending"
                running.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = make_pool()
    except BaseException:
        _terminate(pool)
        raise
    pool.shutdown(wait=True)


def _terminate(pool) -> None:
    """End our worker processes (by their ids) and the pool."""
    procs = list(getattr(pool, "_processes", {}).values())
    for p in procs:
        try:
            p.terminate()
        except Exception:
            pass
    for p in procs:
        try:
            p.join(timeout=5)
        except Exception:
            pass
    try:
        pool.shutdown(wait=False, cancel_futures=True)
    except Exception:
        pass


def _log_row(say, param, row, bar) -> None:
    v = format_value(row.get("value"))
    if row.get("success"):
        extra = ", ".join(f"{k.replace('report:', '')} {row[k]:.4g}" for k in row
                          if k.startswith("report:") and isinstance(row[k], (int, float)))
        text = (f"{param}={v}: solved ({row.get('start')}, {row.get('iterations')} it, "
                f"{(row.get('total_time_s') or 0):.1f} s)" + (f"; {extra}" if extra else ""))
    else:
        text = f"{param}={v}: NOT solved ({row.get('start') or '-'}): {row.get('why')}"
    if bar is not None:
        bar.write(text)
    else:
        say(text)


def _progress(total: int, initial: int, param: str, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, desc=f"sweep {param}", unit="value", file=sys.stderr,
                dynamic_ncols=True, mininterval=0.5)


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


def joint_unit(model, joint: str) -> str:
    kinds = {j["name"]: j["type"] for j in model.joints()}
    return {"prismatic": "m", "revolute": "rad", "continuous": "rad"}.get(kinds.get(joint), "")


def _solved_trajectories(items, param):
    from .trajectory import Trajectory

    trajs = []
    for it in items:
        if not it.success:
            continue
        try:
            tr = Trajectory.read(it.folder)
        except InputError:
            continue
        tr.info = dict(tr.info)
        tr.info[param] = it.value  # the legend's label
        trajs.append((it, tr))
    return trajs


def _figures(items, param, joints, out: Path, sch) -> list[Path]:
    from .plots import plot_family

    solved = _solved_trajectories(items, param)
    paths = []
    for j in joints:
        path = out / f"family_{j}.png"
        if not solved:
            path.unlink(missing_ok=True)
            continue
        unit = joint_unit(sch.model, j)
        n_fail = sum(not it.success for it in items)
        # plot_family marks the time the schedule reports as "kickoff" (a dotted line per curve)
        title = (f"{sch.spec.name}: {j} against time for each {param} (dotted: the reported kickoff time)"
                 if any("kickoff" in (tr.info.get("report") or {}) for _, tr in solved)
                 else f"{sch.spec.name}: {j} against time for each {param}")
        if n_fail:
            title += f"\n{n_fail} value(s) not solved, not shown: " + ", ".join(
                format_value(it.value) for it in items if not it.success)
        tmp = out / f".family_{j}.tmp.png"
        plot_family([tr for _, tr in solved], j, tmp, unit, label_key=param, title=title)
        tmp.replace(path)
        paths.append(path)
    return paths


def _html(items, param, out: Path, say) -> Path | None:
    solved = _solved_trajectories(items, param)
    if not solved:
        say("--html: no value solved; no page written")
        return None
    try:
        from .view import write_html
    except ImportError as exc:
        raise InputError(f"--html: the viewer is not available ({exc})") from None
    path = out / HTML_NAME
    write_html([tr for _, tr in solved], path, overlay=True, names=[folder_name(param, it.value) for it, _ in solved])
    return path


# --------------------------------------------------------------------------- command line
def cmd_sweep(args) -> int:
    from .cli import _overrides

    values = parse_values(args.values)
    sets = _overrides(args.set)
    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"--jobs {args.jobs}: expected at least 1 process")
    plot = [p.strip() for p in args.plot.split(",") if p.strip()] if args.plot else None
    out = Path(args.out) if args.out else Path(f"sweep_{args.param}")
    solver = {k: v for k, v in (("max_iter", args.max_iter), ("max_wall_time", args.max_wall_time)) if v is not None}
    res = run_sweep(args.schedule, args.param, values, sets, jobs=args.jobs, out=out, html=args.html,
                    warm=not args.cold, retry_failed=args.retry_failed, plot_joints=plot,
                    progress=not args.no_progress, log=print, solver=solver, reuse=not args.no_reuse)
    for line in table_lines(res):
        print(line)
    n_ok = sum(bool(r.get("success")) for r in res.rows)
    print(f"{n_ok} of {len(res.rows)} value(s) solved in {res.wall_time_s:.1f} s; wrote {res.summary}"
          + "".join(f", {p}" for p in res.figures) + (f", {res.html}" if res.html else ""))
    if n_ok < len(res.rows):
        failed = ", ".join(format_value(r.get("value")) for r in res.rows if not r.get("success"))
        print(f"ollie-mb: not solved: {args.param} = {failed} (see {res.summary}, column 'why')", file=sys.stderr)
        return 1
    return 0


def table_lines(res: SweepResult) -> list[str]:
    """A short table of the sweep for the terminal."""
    reports = []
    for r in res.rows:
        for k in r:
            if k.startswith("report:") and k not in reports:
                reports.append(k)
    head = f"{res.param:>12} {'status':<22} {'start':<10} {'iter':>5} {'time s':>7}" + "".join(
        f" {k[7:]:>9}" for k in reports)
    lines = [head]
    for r in res.rows:
        t = r.get("total_time_s")
        line = (f"{format_value(r.get('value')):>12} {str(r.get('status'))[:22]:<22} "
                f"{(str(r.get('start') or '-') + ('*' if r.get('reused') else ''))[:10]:<10} "
                f"{str(r.get('iterations') if r.get('iterations') is not None else '-'):>5} "
                f"{(f'{t:.1f}' if isinstance(t, (int, float)) else '-'):>7}")
        for k in reports:
            v = r.get(k)
            line += f" {(f'{v:.4f}' if isinstance(v, (int, float)) and r.get('success') else '-'):>9}"
        lines.append(line)
    if any(r.get("reused") for r in res.rows):
        lines.append("(* reused from an earlier run)")
    return lines


def add_command(subparsers) -> None:
    from .resources import default_schedule

    s = subparsers.add_parser(
        "sweep", help="solve one schedule over a range of a parameter",
        description="Solve a contact schedule once per value of one parameter (a schedule parameter or a xacro "
                    "argument of its model), in parallel processes, each warm-started from its nearest solved "
                    "neighbour (a failed warm solve is retried cold). Writes DIR/NAME=VALUE/ per value "
                    "(trajectory.csv, effort.csv, trajectory.png, solution.json last), DIR/summary.csv and "
                    "DIR/family_JOINT.png. Values already solved in DIR for the same schedule file, model and "
                    "values are reused.",
        epilog="exit codes: 0 every value solved; 1 some value did not (everything is still written; "
               "summary.csv says why); 2 bad input; 130 interrupted (Ctrl-C).")
    s.add_argument("--schedule", metavar="FILE", default=None,
                   help=f"contact-schedule YAML (default: the shipped ollie, {default_schedule().name})")
    s.add_argument("--param", required=True, metavar="NAME",
                   help="the parameter to sweep: a schedule parameter (e.g. jump_height, m; theta_ddot_max, rad/s^2) "
                        "or a xacro argument of the model (e.g. m_r, kg; L, m)")
    s.add_argument("--values", required=True, metavar="SPEC",
                   help="start:stop:step (stop included within rounding; e.g. 0.25:0.55:0.05) or a comma list "
                        "(e.g. 0.3,0.4,0.5 or newton,guard), in the parameter's units")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override another schedule parameter or xacro argument for every value, e.g. --set knots=40; "
                        "repeatable (default: none)")
    s.add_argument("--jobs", type=int, default=None, metavar="N",
                   help=f"solver processes in parallel (default: the number of CPUs, {os.cpu_count()})")
    s.add_argument("--out", metavar="DIR", default=None, help="output folder, created if missing "
                                                              "(default: ./sweep_NAME)")
    s.add_argument("--html", action="store_true", help="also write DIR/sweep.html: every solved value animated in "
                                                       "one place (Meshcat, self-contained; default: no page)")
    s.add_argument("--plot", metavar="JOINT[,JOINT]", default=None,
                   help="joints whose family figures to draw (default: the joints the schedule reports on and the "
                        "motion-controlled joints)")
    s.add_argument("--cold", action="store_true", help="solve every value cold (default: warm-start from the nearest "
                                                       "solved neighbour, cold when that fails)")
    s.add_argument("--no-reuse", action="store_true",
                   help="solve every value again, even those already solved in DIR (default: reuse them; the check "
                        "compares the schedule file, the model and the values, not the version of ollie-mb)")
    s.add_argument("--retry-failed", action="store_true",
                   help="solve again the values whose earlier result in DIR failed (default: reuse them as well)")
    s.add_argument("--max-iter", type=int, default=None, metavar="N",
                   help="IPOPT iterations per attempt (default: the schedule's solver.max_iter)")
    s.add_argument("--max-wall-time", type=float, default=None, metavar="S",
                   help="IPOPT wall-time limit per attempt, s (default: the schedule's solver.max_wall_time)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar (default: a bar on standard error)")
    s.set_defaults(func=cmd_sweep)


__all__ = ["add_command", "cmd_sweep", "run_sweep", "parse_values", "format_value", "folder_name", "reusable",
           "read_summary", "SweepResult", "solve_value", "summary_row"]
