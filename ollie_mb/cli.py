"""The ``ollie-mb`` command: a thin shell over the library.

Exit codes: 0 success; 1 the solver (or a check) did not succeed — files are
still written, marked as failed; 2 bad input (the message names the file, the
field and the value; no traceback; nothing written); 3 (``solve``) IPOPT solved
but the verification (re-simulation) rejects the result — files written with
``success: false``, ``solver_success: true`` and the reason in ``failure``;
130 interrupted (Ctrl-C); 143 terminated (SIGTERM).

An interrupted ``solve`` never leaves a folder that looks complete: before
solving, ``solve`` removes the result files an earlier run left in ``--out``
(``solution.json`` first) — only after everything that can be checked (the
schedule, the model, IPOPT's options, the NLP's construction) passed — and
:meth:`Trajectory.write` writes ``solution.json`` last; a signal during the
writing waits until the files are complete.  So a folder holding ``solution.json`` holds one run's complete result,
and a folder without it is incomplete.  (Chosen over writing a temporary folder
and renaming it at the end, which would replace a folder the user may keep
other files in.)  While the solver runs (inside IPOPT, where CasADi would
swallow the exception a signal raises), SIGINT and SIGTERM end the process at
once: nothing is being written then.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import time
from pathlib import Path

from .errors import InputError, OllieError


def _overrides(pairs: list[str] | None) -> dict:
    from .schedule import parse_override

    out = {}
    for text in pairs or []:
        k, v = parse_override(text)
        out[k] = v
    return out


def _load(args):
    from .schedule import load_schedule

    over = _overrides(args.set)
    if getattr(args, "height", None) is not None:
        over["jump_height"] = args.height
    if getattr(args, "rule", None):
        over_rule = args.rule
    else:
        over_rule = None
    sch = load_schedule(args.schedule, over)
    return sch, over_rule


# --------------------------------------------------------------------------- model
def cmd_model(args) -> int:
    from .model import compile_xacro, is_xacro, load_model
    from .resources import default_model, default_model_output
    from .trajectory import atomic_write

    src = Path(args.source) if args.source else default_model()
    if not src.is_file():
        raise InputError(f"{src}: model file not found (expected a .urdf.xacro, or a .urdf with --info)"
                         if not src.exists() else f"{src}: expected a model file, found a folder")
    over = _overrides(args.set)
    if args.info:
        model = load_model(src, over)
        print_model_info(model)
        return 0
    if not is_xacro(src):
        raise InputError(f"{src}: expected a .xacro file to compile (a plain .urdf is shown with --info)")
    text = compile_xacro(src, over)
    load_model(src, over)  # validate what we are about to write
    out = Path(args.out) if args.out else (default_model_output() if not over else None)
    if out is None:
        sys.stdout.write(text)
        return 0
    if not args.out and not out.parent.exists() and out.parent.parent.is_dir():
        try:
            out.parent.mkdir()  # ./urdf/ for an installed package
        except OSError as exc:
            raise InputError(f"{out.parent}: cannot create the folder for the URDF: {exc.strerror or exc}") from None
    _check_file_writable(out, "--out")
    try:
        atomic_write(out, text)
    except OSError as exc:
        raise InputError(f"{out}: cannot write the URDF: {exc.strerror or exc}") from None
    print(f"wrote {out.resolve()}")
    return 0


def print_model_info(model) -> None:
    """Bodies, masses, joints, frames, and the contact configurations of the default schedule."""
    import numpy as np

    print(f"model: {model.path}")
    if model.args:
        print("xacro arguments: " + ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in model.args.items()))
    print(f"coordinates (nq = nv = {model.nv}): {', '.join(model.joint_names)}")
    print("bodies:")
    total = 0.0
    for b in model.bodies():
        total += b["mass"]
        iyy = b["inertia"][1][1] if b["inertia"] else 0.0
        print(f"  {b['name']:<12} mass {b['mass']:8.3f} kg   Iyy {iyy:8.5f} kg m^2   visuals {b['visuals']}")
    print(f"  total mass {total:.3f} kg, gravity {model.gravity:.2f} m/s^2")
    print("joints:")
    for j in model.joints():
        lim = "" if j["limits"] is None else f" limits [{j['limits'][0]:g}, {j['limits'][1]:g}]"
        print(f"  {j['name']:<18} {j['type']:<10} {j['parent']} -> {j['child']}{lim}")
    import pinocchio as pin

    q0 = np.zeros(model.nq)
    print("frames (links; world position at q = 0, m):")
    for fr in model.pinocchio.frames:
        if fr.type != pin.FrameType.BODY:
            continue
        p = model.frame_position(fr.name, q0)
        print(f"  {fr.name:<18} x {p[0]:+.4f}  y {p[1]:+.4f}  z {p[2]:+.4f}")
    _print_contact_configurations(model)


def _print_contact_configurations(model) -> None:
    """For the default schedule on this model: the configuration at each impact."""
    from .errors import OllieError
    from .model import solve_configuration
    from .schedule import Touchdown, load_schedule

    try:
        sch = load_schedule(None, {k: v for k, v in model.args.items() if isinstance(v, float)} if model.args else None)
    except OllieError:
        return
    if sch.model.path != model.path:
        return
    spec = sch.spec
    heights = {n: p.height for n, p in spec.points.items()}
    free = [n for n in model.joint_names if spec.joints.get(n) is None or spec.joints[n].control is None]
    import numpy as np

    q = np.zeros(model.nq)
    for n, v in spec.initial.position.items():
        q[model.joint_index(n)] = v
    print(f"impact configurations of schedule '{spec.name}':")
    for i, ph in enumerate(spec.phases[1:], start=1):
        td = next((ev for ev in ph.enter if isinstance(ev, Touchdown) and ev.restitution > 0), None)
        if td is None:
            continue
        prev = spec.phases[i - 1]
        on = {spec.points[c].frame: heights[c] for c in prev.contacts}
        on[spec.points[td.touchdown].frame] = heights[td.touchdown]
        qq = q.copy()
        for n, v in prev.guess.items():
            qq[model.joint_index(n)] = v
        try:
            sol = solve_configuration(model, qq, on, free)
        except OllieError as exc:
            print(f"  entering {ph.name}: {exc}")
            continue
        vals = ", ".join(f"{n} = {sol[model.joint_index(n)]:.4f}" for n in free)
        touching = " and ".join(f"{c}" for c in prev.contacts + [td.touchdown])
        print(f"  entering {ph.name} ({td.touchdown} strikes, {touching} on the ground): {vals}")
        for n in free:
            j = model.pinocchio.getJointId(n)
            if model.pinocchio.joints[j].shortname().startswith("JointModelR"):
                ang = sol[model.joint_index(n)]
                print(f"  kick-off angle: {n} = {ang:.4f} rad ({np.degrees(ang):.2f} deg)")


# --------------------------------------------------------------------------- solve
def _coarse_text(info: dict) -> str:
    """``after N on a coarse grid of K knots`` for a coarse-to-fine start, else ''."""
    start = info.get("start")
    if isinstance(start, dict) and start.get("coarse"):
        c = start["coarse"]
        f = start.get("coarse_first")
        first = f"; before it {f['iterations']} on {f['knots']} knots, {f['status']}" if f else ""
        if start.get("fine") == "not tried":
            return f"   (on the coarse grid of {c['knots']} knots, {c['status']}{first}; the full grid not tried)"
        text = f"   (after {c['iterations']} on a coarse grid of {c['knots']} knots, {c['status']}{first})"
        return text + ("; then cold" if start.get("then") == "cold" else "")
    return ""


def summary_lines(traj) -> list[str]:
    i = traj.info
    lines = [
        f"status      {i['status']}  ("
        + ("solved" if i["success"] else "solved, but REJECTED by the verification" if i.get("failure") else "NOT solved")
        + ")",
        f"iterations  {i['iterations']}" + _coarse_text(i),
        f"solve time  {i['solve_time_s']:.3f} s   (build {i['build_time_s']:.3f} s)",
        f"objective   {i['objective']:.6g}",
        f"violation   {i['max_violation']:.2e}" + ("" if i["success"] else f"   worst: {i.get('worst_constraint', '')}"),
    ]
    if i.get("jump_height") is not None:
        lines.append(f"jump height {i['jump_height']:.4f} m requested")
    for k, v in (i.get("report") or {}).items():
        unit = "s" if k in ("kickoff", "liftoff") or k.endswith("_time") else ""
        unit = ((i.get("peaks") or {}).get(k) or {}).get("unit", unit)
        lines.append(f"{k:<11} {v:.4f} {unit}".rstrip())
    lines.append(f"duration    {i['duration_s']:.4f} s over {i['knots']} knots ({i['rule']})")
    for n, v in ((i.get("design") or {}).get("values") or {}).items():
        d = i["design"]
        lo, hi = d["bounds"][n]
        side = d.get("at_bound", {}).get(n)
        lines.append(f"design      {n} = {v:.6g}  (bounds [{lo:g}, {hi:g}], start {d['start'][n]:g}"
                     + (f"; at the {side} bound)" if side else ")"))
    lines += physics_summary_lines(i)
    if "verify" in i:
        lines.append(f"verify      {i['verify']['verdict']}")
    return lines


def optimal_design_schedule(sch, traj):
    """``sch`` with its model at the solution's design (a fixed model), or ``sch`` itself without a design."""
    values = (traj.info.get("design") or {}).get("values")
    if not values:
        return sch
    from .schedule import Schedule

    model = sch.model.at_design(values)
    return Schedule(sch.spec, sch.path, sch.sha256, sch.parameters, model.args, model)


def physics_summary_lines(i: dict) -> list[str]:
    """The idealisations of a result: true peaks, durations on a bound, actuator impulses and work at impacts."""
    lines = []
    for k, p in (i.get("peaks") or {}).items():
        req = f"requested {p['requested']:.4f} {p['unit']}, " if p.get("requested") is not None else ""
        lines.append(f"peak        {k}: {req}{p['value_at_knot']:.4f} {p['unit']} at knot {p['knot']} (t = {p['t_knot_s']:.3f} s); "
                     f"true peak {p['peak']:.4f} {p['unit']} at t = {p['t_peak_s']:.3f} s ({p['phase_peak']})")
    for ph in i.get("phases") or []:
        if "duration_s" not in ph:
            continue
        lo, hi = ph["bounds_s"]
        on = f"  ON ITS {ph['at_bound'].upper()} BOUND" if ph.get("at_bound") else ""
        lines.append(f"phase       {ph['name']:<14} {ph['duration_s']:.4f} s in [{lo:.4g}, {hi:.4g}] s{on}")
    for tr in i.get("transitions") or []:
        for n, a in (tr.get("actuators") or {}).items():
            law = a["law"] + (f" (bound {a['duration_s']:g} s x effort limit)" if a.get("duration_s") and a["law"] == "hold" else "")
            law += "" if a.get("declared", True) else " (default)"
            lines.append(f"impact      {tr['touchdown']} -> {tr['phase']} (t = {tr['t']:.3f} s): {n} {law}: impulse "
                         f"{a['impulse']:+.4g} {a['impulse_unit']}, work {a['work_J']:+.4g} J")
    return lines


EXIT_VERIFY_FAILED = 3  # solved, but the independent re-simulation rejects the result


def cmd_solve(args) -> int:
    from .solver import Solver, check_ipopt_options
    from .trajectory import Trajectory

    sch, rule = _load(args)
    out = Path(args.out)
    warm = Trajectory.read(args.warm) if args.warm else None  # before --out is cleared: it may be the same folder
    if args.html:
        _check_file_writable(Path(args.html), "--html")
    _check_writable(out)
    if args.verbose:
        spec = sch.spec
        sch.spec = spec.model_copy(update={"solver": spec.solver.model_copy(update={"print_level": max(5, spec.solver.print_level)})})
    opts = sch.spec.solver
    check_ipopt_options(opts, str(sch.path))  # IPOPT's own verdict on the options, before anything is touched
    print(f"solving '{sch.spec.name}' ({sch.total_knots} knots) on {sch.model.path.name} ...", flush=True)
    with _exit_at_once_on_signals():
        print("  building the NLP ...", end="", flush=True)
        t0 = time.perf_counter()
        progress = None
        if (args.progress if args.progress is not None else sys.stderr.isatty()) and not args.verbose:
            from .progress import line_printer

            progress = line_printer(sys.stderr)
        solver = Solver.create(sch, rule=rule, progress=progress)  # may still find the schedule bad: --out is untouched until here
        print(f" done ({time.perf_counter() - t0:.1f} s)", flush=True)
        _prepare_out(out)
        start = f"; first on a coarse grid of {solver.coarse.nlp.total_knots} knots" if solver.coarse and not warm else ""
        print(f"  running IPOPT (at most {opts.max_iter} iterations, {opts.max_wall_time:g} s{start}"
              + ("" if args.verbose else "; --verbose shows each iteration") + ") ...", flush=True)
        traj = solver.run(warm=warm)
    optimal = optimal_design_schedule(sch, traj)
    from .background import cancel, start

    plot = None
    if not args.no_plot:  # drawn in a forked process while this one verifies (ollie_mb/background.py)
        from .plots import plot_trajectory

        plot = start(plot_trajectory, traj, out / "trajectory.png", model=sch.model)
    try:
        return _verify_and_write(args, sch, optimal, traj, out, opts, plot)
    finally:
        cancel(plot)  # an interruption (or an error) before the figure was waited for ends its process


def _verify_and_write(args, sch, optimal, traj, out, opts, plot) -> int:
    """The second half of ``cmd_solve``: verify, write the files (the figure from ``plot``), print the summary."""
    rejected = None
    if not args.no_verify and not traj.success:
        print("  not verifying: not solved (a re-simulation of an infeasible point says nothing more)", flush=True)
    elif not args.no_verify:
        from .verification import verify_trajectory

        print("  verifying by re-simulation ...", flush=True)
        rep = verify_trajectory(traj, optimal)
        traj.info["verify"] = rep
        if traj.success and not rep.get("ok", True):
            rejected = rep.get("verdict", "FAIL")
            mark_rejected(traj.info, rejected)
    with _signals_after_writing():
        traj.write(out)
        if optimal is not sch:
            from .trajectory import atomic_write

            atomic_write(out / "model.urdf", optimal.model.urdf)
        if plot is not None:
            plot.wait()
        if args.html:
            from .view import write_html

            write_html([traj], Path(args.html), schedule=sch)
    for line in summary_lines(traj):
        print(line)
    print(f"wrote {out}/" + ("" if traj.success else "  (marked failed: success false in solution.json)"))
    if rejected is not None:
        print(f"ollie-mb: solved, but the verification rejects the result: {rejected}. The files are written, "
              f"marked success: false (solver_success: true); --no-verify skips the check.", file=sys.stderr)
        return EXIT_VERIFY_FAILED
    if not traj.success:
        print(f"ollie-mb: not solved: {failure_text(traj.info, opts)}", file=sys.stderr)
    return 0 if traj.success else 1


def mark_rejected(info: dict, verdict: str) -> None:
    """A solve the verification rejects: ``success`` false, the solver's own verdict kept, the reason given."""
    info["solver_success"] = bool(info.get("success"))
    info["success"] = False
    info["failure"] = f"verification failed: {verdict}"


_STATUS_WORDS = {
    "Infeasible_Problem_Detected": "the problem is infeasible: IPOPT found no motion that meets every constraint "
                                   "(is the request within reach of the model and the bounds?)",
    "Restoration_Failed": "did not converge: IPOPT could not restore feasibility (the problem is likely infeasible)",
    "Maximum_Iterations_Exceeded": "did not converge within solver.max_iter = {max_iter} iterations",
    "Maximum_WallTime_Exceeded": "did not converge within solver.max_wall_time = {max_wall_time:g} s",
    "Maximum_CpuTime_Exceeded": "did not converge within the CPU-time limit",
    "Search_Direction_Becomes_Too_Small": "did not converge: IPOPT's steps became too small",
    "Not_Enough_Degrees_Of_Freedom": "the problem has more equality constraints than unknowns (contradictory or "
                                     "redundant conditions?)",
    "Diverging_Iterates": "did not converge: the iterates diverged",
    "Invalid_Number_Detected": "did not converge: a NaN or infinite value appeared in the model's functions",
    "Error_In_Step_Computation": "did not converge: IPOPT could not compute a step",
    "User_Requested_Stop": "stopped on request",
    "NonIpopt_Exception_Thrown": "stopped: an exception was raised during the solve",
}


def failure_text(info: dict, opts=None) -> str:
    """Why a solve is not a success, in words, with the largest violated constraint."""
    status = str(info.get("status", "unknown"))
    fields = {"max_iter": getattr(opts, "max_iter", "?"), "max_wall_time": getattr(opts, "max_wall_time", float("nan"))}
    if info.get("failure"):
        return f"{info['failure']}. The files are written, marked success: false."
    start = info.get("start") if isinstance(info.get("start"), dict) else {}
    coarse = start.get("coarse") or {}
    if status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        why = f"IPOPT stopped ({status}) at a point that does not meet the schedule"
    elif coarse and coarse.get("status") not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        cap = min(getattr(opts, "max_iter", 0) or 0, getattr(opts, "coarse_max_iter", 0) or 0) or "?"
        cwhy = _STATUS_WORDS.get(coarse.get("status"), f"IPOPT status {coarse.get('status')}").format(
            max_iter=cap, max_wall_time=getattr(opts, "max_wall_time", float("nan")))
        why = (f"no solution found: on the coarse grid ({coarse.get('knots')} knots, {coarse.get('iterations')} "
               f"iterations) {cwhy.replace('solver.max_iter', 'solver.coarse_max_iter')}; ")
        if start.get("fine") == "not tried":
            why += f"the full grid ({info.get('requested_knots')} knots) was not tried: {start.get('fine_not_tried')}"
        else:
            why += (f"the full grid, started from there, ended after {info.get('iterations')} iterations ({status}; "
                    f"solver.coarse_fail_iter = {getattr(opts, 'coarse_fail_iter', '?')} bounds that try)")
    else:
        why = _STATUS_WORDS.get(status, f"did not converge (IPOPT status {status})").format(**fields)
    viol = info.get("max_violation")
    worst = info.get("worst_constraint") or "?"
    if isinstance(viol, (int, float)) and math.isfinite(viol) and viol > 0:
        why += f"; the largest violation is {viol:.3g} (SI units), at: {worst}"
    else:
        why += f"; worst constraint: {worst}"
    return why + ". The files are written, marked success: false."


def _prepare_out(out: Path) -> None:
    """Create ``out``, prove it writable, and remove an earlier run's result files, ``solution.json`` first."""
    import tempfile

    from .trajectory import CSV_NAME, JSON_NAME

    _check_writable(out)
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


def _check_writable(out: Path) -> None:
    p = out
    while not p.exists() and p != p.parent:
        p = p.parent
    if p == out and not p.is_dir():
        raise InputError(f"{out}: expected an output folder, found a file")
    if not p.is_dir():
        raise InputError(f"{out}: the output folder cannot be created: {p} is a file, not a folder")
    if not os.access(p, os.W_OK):
        raise InputError(f"{out}: the output folder cannot be written ({p} is not a writable folder)")


def _check_file_writable(path: Path, option: str) -> None:
    """``path`` can be written: its folder exists and takes a new file."""
    import tempfile

    if path.is_dir():
        raise InputError(f"{option} {path}: expected a file name, found a folder")
    folder = path.parent
    if not folder.is_dir():
        raise InputError(f"{option} {path}: the folder {folder} does not exist (create it first)")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".ollie-mb-write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{option} {path}: the folder {folder} cannot be written ({exc.strerror or exc})") from None


@contextlib.contextmanager
def _signal_handlers(make):
    """Within: SIGTERM handled by ``make(143, "terminated")`` and Ctrl-C by ``make(130, "interrupted")``
    (Ctrl-C only where it is not ignored; nothing outside the main thread); the old handlers after."""
    saved = {}
    try:
        saved[signal.SIGTERM] = signal.signal(signal.SIGTERM, make(143, "terminated"))
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not when Ctrl-C is ignored
            saved[signal.SIGINT] = signal.signal(signal.SIGINT, make(130, "interrupted"))
    except ValueError:  # not the main thread: signals are not ours to handle
        pass
    try:
        yield
    finally:
        for sig, old in saved.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def _exit_at_once_on_signals():
    """Within: SIGTERM exits 143 and Ctrl-C 130 at once, with a message.

    Inside IPOPT, CasADi catches the exception a Python signal handler raises:
    the solve goes on (or returns a garbled point), and the interruption is
    lost.  Nothing is written while the solver runs, so leaving at once loses
    nothing (the output folder holds no ``solution.json`` then).
    """
    def handler(code: int, what: str):
        def stop(signum, frame):
            try:
                sys.stdout.flush()
                print(f"\nollie-mb: {what} while solving; no new result written", file=sys.stderr, flush=True)
            finally:
                os._exit(code)
        return stop

    with _signal_handlers(handler):
        yield


@contextlib.contextmanager
def _signals_after_writing():
    """Within: SIGTERM and Ctrl-C wait until the block ends, then exit 143 / 130.

    The block writes the result files (each through a temporary file and a
    rename); an exit in the middle could leave a temporary file or a folder
    without its ``solution.json``.  Writing takes about a second.
    """
    pending: list[tuple[int, str]] = []

    def defer(code: int, what: str):
        def note(signum, frame):
            if not pending:
                print(f"\nollie-mb: {what}; finishing the files first", file=sys.stderr, flush=True)
            pending.append((code, what))
        return note

    with _signal_handlers(defer):
        yield
    if pending:
        code, what = pending[0]
        print(f"ollie-mb: {what} after writing the results", file=sys.stderr, flush=True)
        raise SystemExit(code)


def _finite(unit: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number ({unit}), found {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a finite number ({unit}), found {text!r}")
        return v
    return parse


# --------------------------------------------------------------------------- parser
EXIT_CODES = ("exit codes: 0 success; 1 the solver (or a check) did not succeed, files still written and marked "
              "failed; 2 bad input (the message names the file, the field and the value; nothing is written) or a "
              "request the schedule refuses (its requires: list, e.g. a jump height below the kick-off height); "
              "3 (solve) IPOPT solved but the verification by simulation rejects the result, files written with "
              "success: false and the reason in 'failure' (--no-verify skips the check); 130 interrupted (Ctrl-C); "
              "143 terminated (SIGTERM)")

# units of the shipped schedule's parameters and the skateboard's xacro arguments, for --help
_UNITS = {"jump_height": "m", "e": "restitution, 0..1", "theta_ddot_max": "rad/s^2", "impact_law": "newton|guard",
          "knots": "knots per phase", "t_min": "s", "t_max": "s", "rule": "euler|trapezoidal|hermite_simpson",
          "m_r": "kg", "m_b": "kg", "L": "m", "w": "m", "H": "m", "d": "m", "r": "m", "deck_width": "m",
          "rider_radius": "m"}


def _defaults_text() -> tuple[str, str]:
    """``name=default (unit)`` lists of the shipped schedule's parameters and the model's xacro arguments."""
    try:
        from . import safe_yaml
        from .model import xacro_arguments
        from .resources import default_model, default_schedule

        params = (safe_yaml.load(default_schedule().read_text(), str(default_schedule())) or {}).get("parameters") or {}
        args = xacro_arguments(default_model())
    except Exception:  # the help must come up whatever the files hold
        return "", ""

    def item(k, v):
        unit = _UNITS.get(k)
        return f"{k}={v}" + (f" ({unit})" if unit else "")

    return ", ".join(item(k, v) for k, v in params.items()), ", ".join(item(k, v) for k, v in args.items())


def build_parser() -> argparse.ArgumentParser:
    from .resources import default_schedule

    p = argparse.ArgumentParser(
        prog="ollie-mb",
        description="Optimal hybrid trajectories through planned contact sequences, from a URDF model and a "
                    "contact-schedule file. Units are SI (m, s, kg, rad, N). 'ollie-mb COMMAND --help' lists a "
                    "command's options with their units and defaults.",
        epilog=EXIT_CODES + ".",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    params_text, args_text = _defaults_text()

    m = sub.add_parser("model", help="compile the xacro model to URDF, or print a model summary",
                       description="Compile a xacro model to URDF (default: the skateboard to urdf/skateboard.urdf), "
                                   "or print its bodies, masses (kg), frames (m) and kick-off angle (rad) with --info.",
                       epilog=EXIT_CODES + ".")
    m.add_argument("source", nargs="?", help="a .urdf.xacro file (or a .urdf with --info); default: the shipped "
                                             "skateboard xacro/skateboard.urdf.xacro")
    m.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a xacro argument of the model, e.g. --set m_r=55 (kg) --set L=0.45 (m); repeatable. "
                        + (f"The skateboard's arguments and defaults: {args_text}." if args_text else "")
                        + " Default: none (the xacro's defaults)")
    m.add_argument("--out", metavar="FILE", help="where to write the URDF (default without --set: urdf/skateboard.urdf of "
                                                "the source checkout, or, for an installed package, urdf/skateboard.urdf "
                                                "under the working directory; the full path is printed. With --set: "
                                                "standard output)")
    m.add_argument("--info", action="store_true", help="instead of compiling, print bodies, masses (kg), inertias "
                                                      "(kg m^2), joints, frames (m) and the impact configurations (rad)")
    m.set_defaults(func=cmd_model)

    s = sub.add_parser("solve", help="solve a contact schedule (default: the paper's ollie)",
                       description="Transcribe a contact schedule into one NLP and solve it with IPOPT. Writes "
                                   "trajectory.csv, effort.csv, solution.json and trajectory.png into --out "
                                   "(solution.json last: a folder without it is incomplete; the result files of an "
                                   "earlier run in --out are removed before solving). Prints progress, then a summary.",
                       epilog=EXIT_CODES + ".")
    _schedule_args(s, default_schedule(), params_text, args_text)
    s.add_argument("--height", type=_finite("m"), metavar="METRES",
                   help="requested board CoM height at the middle knot, m (sets the parameter jump_height; "
                        "default: the schedule's, 0.3 m for the shipped ollie)")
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
    s.set_defaults(func=cmd_solve)

    from .schedule_command import add_command as add_schedule_command

    add_schedule_command(sub)
    # Every other subcommand, registered explicitly: a module that fails to import is an error, not a missing command.
    from .sweep.command import add_command as add_sweep_command
    from .track import add_command as add_track_command
    from .verification import add_command as add_verify_command
    from .view import add_command as add_view_command

    for add in (add_sweep_command, add_view_command, add_verify_command, add_track_command):
        add(sub)
    return p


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


def main(argv: list[str] | None = None) -> int:
    try:
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    except ValueError:  # not the main thread (an embedding program's signals are its own)
        pass
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except OllieError as exc:
        print(f"ollie-mb: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("ollie-mb: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `ollie-mb model --info | head`: the reader left; no traceback
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141


if __name__ == "__main__":
    sys.exit(main())
