"""The ``ollie-mb sweep`` command: its options, and the table it prints."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..errors import InputError
from ..sweep.executors import SCHEDULER_ENV
from ..sweep.values import format_value, parse_values


def cmd_sweep(args) -> int:
    from .common import parse_overrides
    from ..sweep.core import run_sweep

    params = list(args.param)
    specs = list(args.values)
    if len(params) != len(specs):
        raise InputError(f"--param given {len(params)} time(s), --values {len(specs)} time(s); expected one "
                         f"--values after each --param (e.g. --param L --values 0.35:0.6:0.05 --param w --values "
                         f"0.10:0.22:0.02)")
    values = [parse_values(s) for s in specs]
    sets = parse_overrides(args.set)
    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"--jobs {args.jobs}: expected at least 1 process")
    plot = [p.strip() for p in args.plot.split(",") if p.strip()] if args.plot else None
    maps = [p.strip() for p in args.map.split(",") if p.strip()] if args.map else None
    out = Path(args.out) if args.out else Path("sweep_" + "_".join(params))
    solver = {k: v for k, v in (("max_iter", args.max_iter), ("max_wall_time", args.max_wall_time)) if v is not None}
    scheduler = args.scheduler if args.scheduler is not None else (os.environ.get(SCHEDULER_ENV) or None)
    if scheduler is not None and scheduler.lower() in ("none", "pool", "processes"):
        scheduler = None  # OLLIE_MB_SCHEDULER set, but this run wants the local pool
    res = run_sweep(args.schedule, params if len(params) > 1 else params[0],
                    values if len(params) > 1 else values[0], sets, jobs=args.jobs, out=out, html=args.html,
                    warm=False if args.cold else (True if args.warm else None), retry_failed=args.retry_failed, plot_joints=plot,
                    progress=not args.no_progress, log=print, solver=solver, reuse=not args.no_reuse,
                    zipped=args.zip, scheduler=scheduler, maps=maps)
    for line in table_lines(res):
        print(line)
    n_ok = sum(bool(r.get("success")) for r in res.rows)
    print(f"{n_ok} of {len(res.rows)} point(s) solved in {res.wall_time_s:.1f} s ({res.solves} solved in this run"
          + (f" on {res.executor}" if res.executor else "") + f"); wrote {res.summary}"
          + "".join(f", {p}" for p in res.figures) + (f", {res.html}" if res.html else ""))
    if n_ok < len(res.rows):
        failed = "; ".join(format_value(r.get("value")) for r in res.rows if not r.get("success"))
        print(f"ollie-mb: not solved: {res.param} = {failed} (see {res.summary}, column 'why')", file=sys.stderr)
        return 1
    return 0


def table_lines(res) -> list[str]:
    """A short table of the sweep for the terminal."""
    reports = []
    for r in res.rows:
        for k in r:
            if k.startswith("report:") and k not in reports:
                reports.append(k)
    params = res.params or [res.param]
    one = len(params) == 1
    heads = [f"{p:>12}" for p in params]
    head = " ".join(heads) + f" {'status':<22} {'start':<10} {'iter':>5} {'time s':>7}" + "".join(
        f" {k[7:]:>9}" for k in reports)
    lines = [head]
    for r in res.rows:
        t = r.get("total_time_s")
        cells = ([f"{format_value(r.get('value')):>12}"] if one
                 else [f"{format_value(r.get('param:' + p)):>12}" for p in params])
        line = (" ".join(cells) + f" {str(r.get('status'))[:22]:<22} "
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


def add_command(subparsers, argv: list[str] | None = None) -> None:
    from ..resources import default_schedule

    s = subparsers.add_parser(
        "sweep", help="solve one schedule over a range or a grid of parameters",
        description="Solve a contact schedule once per point of a grid of parameters (schedule parameters or xacro "
                    "arguments of its model): one --param NAME --values SPEC per axis, their cartesian product "
                    "(or, with --zip, the lists side by side). The points are solved in parallel (local processes, "
                    "or a Dask cluster with --scheduler), each warm-started from its nearest solved neighbour "
                    "(scaled distance; a failed warm solve is retried cold), or each cold for a schedule that starts "
                    "on a coarse grid (solver.start: coarse, as the shipped ollie). Writes DIR/NAME=VALUE/ per point "
                    "(DIR/L=0.4,w=0.12/ for two parameters; trajectory.csv, effort.csv, trajectory.png, "
                    "solution.json last), DIR/summary.csv (a column per parameter) and figures (one parameter: "
                    "DIR/family_JOINT.png, DIR/report_NAME.png; two: DIR/map_NAME.png heat maps). Points already "
                    "solved in DIR for the same schedule file, model and values are reused.",
        epilog="exit codes: 0 every point solved; 1 some point did not (everything is still written; "
               "summary.csv says why); 2 bad input; 130 interrupted (Ctrl-C; finished folders stay).")
    s.add_argument("--schedule", metavar="FILE", default=None,
                   help=f"contact-schedule YAML (default: the shipped ollie, {default_schedule().name})")
    s.add_argument("--param", required=True, action="append", metavar="NAME",
                   help="a parameter to sweep: a schedule parameter (e.g. jump_height, m; theta_ddot_max, rad/s^2) "
                        "or a xacro argument of the model (e.g. m_r, kg; L, m); repeat with its own --values for a "
                        "grid")
    s.add_argument("--values", required=True, action="append", metavar="SPEC",
                   help="the values of the --param before it: start:stop:step (stop included within rounding; e.g. "
                        "0.25:0.55:0.05) or a comma list (e.g. 0.3,0.4,0.5 or newton,guard), in the parameter's units")
    s.add_argument("--zip", action="store_true",
                   help="pair the --values lists (the i-th value of each; equal lengths) instead of their cartesian "
                        "product (default: the product)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override another schedule parameter or xacro argument for every point, e.g. --set knots=40; "
                        "repeatable (default: none)")
    s.add_argument("--jobs", type=int, default=None, metavar="N",
                   help=f"solver processes in parallel, or the LocalCluster's workers with --scheduler local "
                        f"(default: the number of CPUs, {os.cpu_count()}); a remote cluster runs as many as its "
                        f"workers have threads")
    s.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help=f"run the solves on a Dask cluster: the address of a running `dask scheduler` "
                        f"(e.g. tcp://192.168.1.10:8786), or 'local' for a LocalCluster of --jobs workers on this "
                        f"machine (default: ${SCHEDULER_ENV} if set, else a local process pool)")
    s.add_argument("--out", metavar="DIR", default=None, help="output folder, created if missing "
                                                              "(default: ./sweep_NAME[_NAME2...])")
    s.add_argument("--html", action="store_true", help="also write DIR/sweep.html: every solved point animated in "
                                                       "one place (Meshcat, self-contained; default: no page)")
    s.add_argument("--plot", metavar="JOINT[,JOINT]", default=None,
                   help="joints whose family figures to draw in a one-parameter sweep (default: the joints the "
                        "schedule reports on and the motion-controlled joints)")
    s.add_argument("--map", metavar="REPORT[,REPORT]", default=None,
                   help="report figures of the schedule to draw (heat maps over a 2-D grid, curves otherwise), "
                        "e.g. apex (default: every report figure)")
    start = s.add_mutually_exclusive_group()
    start.add_argument("--cold", action="store_true", help="solve every point cold (default: warm-start from the "
                       "nearest solved neighbour, cold when that fails; cold for a schedule with solver.start: "
                       "coarse, whose coarse-to-fine start measures faster)")
    start.add_argument("--warm", action="store_true", help="warm-start from the nearest solved neighbour even when "
                       "the schedule starts on a coarse grid (solver.start: coarse)")
    s.add_argument("--no-reuse", action="store_true",
                   help="solve every point again, even those already solved in DIR (default: reuse them; the check "
                        "compares the schedule file, the model and the values, not the version of ollie-mb)")
    s.add_argument("--retry-failed", action="store_true",
                   help="solve again the points whose earlier result in DIR failed (default: reuse them as well)")
    s.add_argument("--max-iter", type=int, default=None, metavar="N",
                   help="IPOPT iterations per attempt (default: the schedule's solver.max_iter)")
    s.add_argument("--max-wall-time", type=float, default=None, metavar="S",
                   help="IPOPT wall-time limit per attempt, s (default: the schedule's solver.max_wall_time)")
    s.add_argument("--no-progress", action="store_true",
                   help="no progress bar (default: a bar on standard error with done / failed / running)")
    s.set_defaults(func=cmd_sweep)


__all__ = ["add_command", "cmd_sweep", "table_lines"]
