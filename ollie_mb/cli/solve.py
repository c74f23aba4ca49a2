"""``ollie-mb solve``: transcribe a schedule, run IPOPT, verify, write the files, print the summary.

Exit codes and what an interrupted solve leaves behind: :mod:`ollie_mb.cli` (the package's docstring).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ..errors import InputError
from ..solve.summary import failure_text, mark_rejected, optimal_design_schedule, summary_lines
from .common import (EXIT_CODES, check_file_writable, check_writable, defaults_text, exit_at_once_on_signals, finite_type,
                     parse_overrides, signals_after_writing)


def _load(args):
    from ..schedule import load_schedule

    over = parse_overrides(args.set)
    for dest, parameter in (getattr(args, "aliases", None) or {}).items():  # the schedule's aliases: (--height)
        if getattr(args, dest, None) is not None:
            over[parameter] = getattr(args, dest)
    if getattr(args, "rule", None):
        over_rule = args.rule
    else:
        over_rule = None
    sch = load_schedule(args.schedule, over)
    return sch, over_rule


EXIT_VERIFY_FAILED = 3  # solved, but the independent re-simulation rejects the result


def cmd_solve(args) -> int:
    from ..solve.options import check_ipopt_options
    from ..trajectory import Trajectory

    from .clock import STARTED

    t0 = STARTED if STARTED <= time.perf_counter() else time.perf_counter()
    sch, rule = _load(args)
    out = Path(args.out)
    warm = Trajectory.read(args.warm) if args.warm else None  # before --out is cleared: it may be the same folder
    if args.html:
        check_file_writable(Path(args.html), "--html")
    check_writable(out)
    if args.verbose:
        sch = sch.with_solver(print_level=max(5, sch.spec.solver.print_level))
    opts = sch.spec.solver
    check_ipopt_options(opts, str(sch.path))  # IPOPT's own verdict on the options, before anything is touched
    print(f"solving '{sch.spec.name}' ({sch.total_knots} knots) on {sch.model.path.name} ...", flush=True)
    return _solve_verify_write(args, sch, rule, out, warm, opts, t0)


def _solve_verify_write(args, sch, rule, out, warm, opts, t_start: float) -> int:
    """``cmd_solve`` after the checks: build, solve, verify, write the files and the figure, print the summary."""
    from ..solve.solver import Solver

    with exit_at_once_on_signals():
        print("  building the NLP ...", end="", flush=True)
        t0 = time.perf_counter()
        timing = {"load": t0 - t_start}
        progress = None
        if (args.progress if args.progress is not None else sys.stderr.isatty()) and not args.verbose:
            from ..solve.progress import line_printer

            progress = line_printer(sys.stderr)
        solver = Solver.create(sch, rule=rule, progress=progress)  # may still find the schedule bad: --out is untouched until here
        print(f" done ({time.perf_counter() - t0:.1f} s)", flush=True)
        _prepare_out(out)
        first = f"; first on a coarse grid of {solver.coarse.nlp.total_knots} knots" if solver.coarse and not warm else ""
        print(f"  running IPOPT (at most {opts.max_iter} iterations, {opts.max_wall_time:g} s{first}"
              + ("" if args.verbose else "; --verbose shows each iteration") + ") ...", flush=True)
        traj = solver.run(warm=warm)
    optimal = optimal_design_schedule(sch, traj)
    rejected = None
    if not args.no_verify and not traj.success:
        print("  not verifying: not solved (a re-simulation of an infeasible point says nothing more)", flush=True)
    elif not args.no_verify:
        from ..verify import verify_trajectory

        print("  verifying by re-simulation ...", flush=True)
        t0 = time.perf_counter()
        rep = verify_trajectory(traj).to_json()  # the problem the solver attached, at the solution's design
        timing["verify"] = time.perf_counter() - t0
        traj.info["verify"] = rep
        if traj.success and not rep["ok"]:
            rejected = rep["verdict"]
            mark_rejected(traj.info, rejected)
    t0 = time.perf_counter()
    with signals_after_writing():
        if not args.no_plot:  # before the result files: solution.json is the last file written
            from ..plots import plot_trajectory

            plot_trajectory(traj, out / "trajectory.png", model=sch.model)
        if optimal is not sch:
            from ..trajectory import atomic_write

            atomic_write(out / "model.urdf", optimal.model.urdf)
        traj.write(out)
        if args.html:
            from ..view import write_html

            write_html([traj], Path(args.html), schedule=sch)
    timing["files"] = time.perf_counter() - t0
    timing["total"] = time.perf_counter() - t_start
    for line in summary_lines(traj, timing):
        print(line)
    print(f"wrote {out}/" + ("" if traj.success else "  (marked failed: success false in solution.json)"))
    if rejected is not None:
        print(f"ollie-mb: solved, but the verification rejects the result: {rejected}. {_finer(traj)} The files "
              f"are written, marked success: false (solver_success: true).", file=sys.stderr)
        return EXIT_VERIFY_FAILED
    if not traj.success:
        print(f"ollie-mb: not solved: {failure_text(traj.info, opts)}", file=sys.stderr)
    return 0 if traj.success else 1


def _prepare_out(out: Path) -> None:
    """Create ``out``, prove it writable, and remove an earlier run's result files, ``solution.json`` first."""
    import tempfile

    from ..trajectory import CSV_NAME, JSON_NAME

    check_writable(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".ollie-mb-write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{out}: the output folder cannot be written ({exc.strerror or exc}); "
                         "expected a folder that can be created and written, e.g. --out runs/mine") from None
    for name in (JSON_NAME, CSV_NAME, "effort.csv", "trajectory.png"):
        try:
            (out / name).unlink(missing_ok=True)
        except IsADirectoryError:
            raise InputError(f"{out / name}: expected a file the solve may replace, found a folder") from None
        except OSError as exc:
            raise InputError(f"{out / name}: cannot replace an earlier result: {exc.strerror or exc}") from None


def _finer(traj) -> str:
    """What to change when the re-simulation rejects a solved plan: its grid's accuracy, in the schedule's
    words (the knots per phase; for the trapezoidal rule the contact projection)."""
    p = traj.problem
    knots = sorted({ph.knots for ph in p.phases}) if p is not None else []
    now = f" (now {', '.join(map(str, knots))} per phase)" if knots else ""
    text = (f"The plan is not accurate enough for the re-simulation's tolerances: more knots per phase{now} "
            f"usually bring it within them")
    if p is not None and p.rule == "trapezoidal" and not p.contact_projection and not any(ph.friction for ph in p.phases):
        text += ", and transcription.contact_projection: true keeps the contacts from drifting off the ground"
    return text + "; --no-verify writes the plan unchecked."


def add_command(subparsers, argv: list[str] | None = None) -> None:
    """Register ``ollie-mb solve``, with the options the schedule named in ``argv`` (or the default) declares."""
    from ..resources import default_schedule

    params_text, args_text = defaults_text(argv)
    s = subparsers.add_parser("solve", help="solve a contact schedule (default: the paper's ollie)",
                       description="Transcribe a contact schedule into one NLP and solve it with IPOPT. Writes "
                                   "trajectory.csv, effort.csv, solution.json and trajectory.png into --out "
                                   "(solution.json last: a folder without it is incomplete; the result files of an "
                                   "earlier run in --out are removed before solving). Prints progress, then a summary.",
                       epilog=EXIT_CODES + ".")
    _schedule_args(s, default_schedule(), params_text, args_text)
    reserved = argparse.ArgumentParser(add_help=True)
    _schedule_args(reserved, default_schedule())
    _output_args(reserved)
    add_aliases(s, schedule_in(argv), {o for a in reserved._actions for o in a.option_strings})
    _output_args(s)
    s.set_defaults(func=cmd_solve)


def schedule_in(argv: list[str] | None) -> Path | None:
    """The ``--schedule FILE`` of a command line (``None``: not given)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    for i, a in enumerate(argv):
        if a == "--schedule" and i + 1 < len(argv):
            return Path(argv[i + 1])
        if a.startswith("--schedule="):
            return Path(a.split("=", 1)[1])
    return None


def add_aliases(s, path: Path | None, reserved: set[str]) -> None:
    """``--NAME VALUE`` for each of the schedule's ``aliases`` (docs/schedule.md, ``aliases``): sets its parameter.

    Read from the file as written (no ``${}`` substitution); a file that cannot be read adds none (the
    solve then reports the file's own error).  ``reserved``: the options ``solve`` has already.
    """
    from .. import safe_yaml
    from ..resources import default_schedule
    from ..schedule_report import Alias

    shipped = path is None
    path = default_schedule() if path is None else path
    try:
        raw = safe_yaml.load(path.read_text(encoding="utf-8"), str(path)) or {}
        section = raw.get("aliases") or {}
        aliases = {str(k): Alias.model_validate(v) for k, v in section.items()}
        params = raw.get("parameters") or {}
    except Exception:  # noqa: BLE001 - the solve loads the file and names its problem
        return
    table = {}
    for name, a in aliases.items():
        option = f"--{name}"
        if a.parameter not in params:
            from ..errors import did_you_mean

            raise InputError(f"{path}: aliases.{name}.parameter: no parameter '{a.parameter}'"
                             f"{did_you_mean(a.parameter, params)}; parameters: {', '.join(params) or '(none)'}")
        if option in reserved:
            raise InputError(f"{path}: aliases.{name}: '{option}' is already an option of ollie-mb solve; expected "
                             f"another name (the options: {', '.join(sorted(o for o in reserved if o.startswith('--')))})")
        default = params.get(a.parameter)
        default = "" if default is None else f"; default: the schedule's, {default} {a.unit}".rstrip() + (
            f" for the shipped {raw.get('name')}" if shipped and raw.get("name") else "")
        unit = f", {a.unit}" if a.unit else ""
        dest = "alias_" + name.replace("-", "_")
        s.add_argument(option, type=finite_type(a.unit or "the parameter's unit"), metavar=a.metavar or name.upper(),
                       dest=dest, help=f"{a.help or 'sets ' + a.parameter}{unit} (sets the parameter {a.parameter}{default})")
        table[dest] = a.parameter
    s.set_defaults(aliases=table)


def _output_args(s) -> None:
    """The options of ``solve`` after the schedule's: output, warm start, verification, logging."""
    s.add_argument("--out", default="out", metavar="DIR", help="output folder, created if missing (default: ./out)")
    s.add_argument("--warm", metavar="DIR", help="warm-start from an earlier solution folder (default: cold start "
                                                 "from the schedule's initial guess)")
    s.add_argument("--html", metavar="FILE", help="also write a self-contained HTML animation (Meshcat) to FILE, "
                                                  "whose folder must exist (default: none)")
    s.add_argument("--no-plot", action="store_true", help="do not write trajectory.png (default: write it)")
    s.add_argument("--no-verify", action="store_true", help="skip the independent re-simulation check "
                                                            "(default: run it and report its verdict)")
    s.add_argument("--verbose", action="store_true", help="print IPOPT's iteration log (print_level 5: one line per "
                                                          "iteration with the objective and the violation); "
                                                          "default: progress lines only")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="one line on standard error every 10 IPOPT iterations (iteration, objective, largest "
                        "violation); default: on when standard error is a terminal, off in a pipe or file")


def _schedule_args(s, default, params_text: str = "", args_text: str = ""):
    s.add_argument("--schedule", metavar="FILE", default=None,
                   help=f"contact-schedule YAML (default: the shipped ollie, {default.name})")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a schedule parameter or a xacro argument of the model; VALUE is read as YAML "
                        "(a number, a word); repeatable. "
                        + (f"The shipped ollie's parameters and defaults: {params_text}. " if params_text else
                           "E.g. jump_height (m), knots (per phase), impact_law newton|guard. ")
                        + (f"The skateboard's xacro arguments: {args_text}." if args_text else "E.g. m_r (kg), L (m)."))
    s.add_argument("--rule", choices=["euler", "trapezoidal", "hermite_simpson"],
                   help="integration rule between knots (default: the schedule's transcription.rule; trapezoidal for "
                        "the shipped ollie)")
