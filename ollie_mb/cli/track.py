"""``ollie-mb track DIR``: time-varying LQR gains, closed-loop simulation, Monte Carlo robustness
(the library: :mod:`ollie_mb.track`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import InputError
from .common import count_type

MAX_RUNS = 10_000  # a Monte Carlo of more runs (about 5 s each on one core) would take longer than a day


def _pos(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v >= 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def _vary(text):
    name, sep, val = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=FRACTION (e.g. m_r=0.1), got {text!r}")
    return name.strip(), _pos(val)


def plant_law(problem, kind: str) -> tuple[object, str]:
    """The simulated actuators' law at the impacts, ``(mode, words)``: ``mode`` as ``simulate``'s ``hold``
    (``"hold"``, ``"free"`` or an impulse bound, N m s), one for every impact.

    ``ideal``: the plan's own law at its impacts (an unbounded hold where it holds without a bound).
    ``physical``: a finite actuator gives no impulse in an impact that takes no time, so an unbounded hold is
    ``free``; a hold with a declared duration gives at most the effort limit times it.  Where the impacts
    differ, the plant takes the most restrictive (physical) or holds (ideal), and says so."""
    from ..track.dynamics import impact_laws

    laws = set()
    for ev in problem.events:
        if ev.impact is None or ev.impact.law != "newton":
            continue
        laws |= impact_laws(problem, ev, kind)
    if not laws:
        return "hold", f"{kind}: no Newton impact with a motion-controlled joint"
    if kind == "physical":
        mode = "free" if "free" in laws else min(laws)
    else:
        mode = laws.pop() if len(laws) == 1 else "hold"
    if mode == "free":
        words = "no actuator impulse at an impact"
    elif mode == "hold":
        words = "the actuators hold their velocity through every impact (an unbounded impulse: the plan's idealisation)"
    else:
        words = f"actuator impulses within {mode:g} (N m s, or N s for a prismatic joint: effort limit x declared duration)"
    mixed = " (the plan's impacts differ: the plant takes one law for all)" if len(laws) > 1 else ""
    return mode, f"{kind}: {words}{mixed}"


def _hold(text):
    if text in ("hold", "free"):
        return text
    try:
        return _pos(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected hold, free or an impulse bound (N m s), got {text!r}") from None


def add_command(subparsers, argv: list[str] | None = None) -> None:
    p = subparsers.add_parser(
        "track", help="time-varying LQR along a solved trajectory, closed-loop simulation and robustness",
        description="Compute time-varying LQR gains along a solved trajectory (phase by phase, on each phase's constrained "
                    "dynamics) and write DIR/gains.npz; simulate the plan in closed and open loop with contacts and "
                    "impacts triggered by the simulated state; with --runs, a seeded Monte Carlo robustness report "
                    "(DIR/tracking.json, DIR/tracking.png). Exit 0 (a failed run is a reported result), 2 bad input.")
    p.add_argument("folder", metavar="DIR", help="a solved trajectory folder (trajectory.csv, solution.json)")
    p.add_argument("--schedule", metavar="FILE", help="the schedule file instead of the one recorded in solution.json")
    w = p.add_argument_group("weights (Bryson scales; default: the schedule's tracking section, else these)")
    w.add_argument("--position", type=_pos, metavar="M", help="position error scale, m (default 0.01)")
    w.add_argument("--angle", type=_pos, metavar="RAD", help="angle error scale, rad (default 0.02)")
    w.add_argument("--velocity", type=_pos, metavar="M/S", help="velocity error scale, m/s (default 0.1)")
    w.add_argument("--angular-velocity", type=_pos, metavar="RAD/S", help="angular velocity error scale (default 0.2)")
    w.add_argument("--control", type=_pos, metavar="RAD/S2", help="control scale (default: the acceleration bound)")
    w.add_argument("--terminal", type=_pos, metavar="X", help="terminal weight factor (default 10)")
    p.add_argument("--chain", nargs="?", const="saltation", default="event", choices=("none", "saltation", "event"),
                   help="a phase's terminal cost: none (terminal x Q), saltation (the next phase's cost-to-go "
                        "through the saltation matrix at every transition), event (through the impact map and the "
                        "guard projection of a clock restarted at the detected impact, at touchdowns only; the default)")
    p.add_argument("--terminal-at-liftoff", action="store_true",
                   help="with --chain event: a phase that ends on a lift-off ends on terminal x Q (before: the next "
                        "stage's cost-to-go, the lift-off being smooth; the default)")
    p.add_argument("--cap", type=_pos, metavar="X", help="with --chain: clip the mapped cost-to-go's eigenvalues to X "
                                                           "times the terminal weight's largest (default: no clipping)")
    p.add_argument("--reference", choices=("consistent", "knots"), default="consistent",
                   help="the reference tracked: consistent (default: the model's own motion near the plan's knots, "
                        "verify's re-simulation of each phase, shadowed where verify shadows) or knots (the plan's "
                        "knots and their interpolation, as before)")
    p.add_argument("--plant", choices=["physical", "ideal"], default="physical",
                   help="the simulated machine's actuators at an impact: physical (default: no impulse beyond the "
                        "effort limit x the impact's declared duration, none where the plan holds without a bound) "
                        "or ideal (the plan's own law, e.g. an unbounded hold)")
    p.add_argument("--hold", type=_hold, default=None, metavar="MODE",
                   help="override --plant: the motion-controlled joints through every impact: hold, free, or an "
                        "impulse bound N m s")
    m = p.add_argument_group("Monte Carlo")
    m.add_argument("--runs", type=count_type(0, MAX_RUNS, "runs"), default=0, metavar="N",
                   help=f"perturbed runs, at most {MAX_RUNS} (default 0: the unperturbed runs only)")
    m.add_argument("--seed", type=count_type(0, 2**32 - 1 - MAX_RUNS, "(a seed)"), default=0,
                   help="first seed (default 0; run i uses seed + i)")
    m.add_argument("--jobs", type=count_type(1, 256, "processes"), default=1, metavar="N",
                   help="perturbed runs in N processes at once (default 1); the results do not depend on it")
    m.add_argument("--progress", action=argparse.BooleanOptionalAction, default=sys.stderr.isatty(),
                   help="a progress bar of the runs on standard error: done, completed, failed (default: on a terminal)")
    m.add_argument("--offset-position", type=_pos, default=0.01, metavar="M", help="initial offsets of lengths, uniform in +-M (default 0.01)")
    m.add_argument("--offset-angle", type=_pos, default=0.02, metavar="RAD", help="initial offsets of angles, uniform in +-RAD (default 0.02)")
    m.add_argument("--vary", type=_vary, action="append", metavar="NAME=FRAC",
                   help="plant xacro argument scaled by 1 + U(-FRAC, FRAC), e.g. m_r=0.1, H=0.05 (repeatable)")
    m.add_argument("--effort-noise", type=_pos, default=0.0, metavar="NM", help="effort noise std, N m (default 0)")
    m.add_argument("--strike-depth", type=_pos, default=0.0, metavar="M",
                   help="the ground under the first striking point lower by U(0, M): a delayed strike (default 0)")
    m.add_argument("--open-loop", action="store_true", help="also run every perturbation open loop")
    m.add_argument("--servo", action="store_true",
                   help="the motor an acceleration servo (effort from the plant's model) instead of computed torque "
                        "from the plan's model (they differ under --vary only)")
    p.add_argument("--force-margin", type=_pos, default=None, metavar="FRAC",
                   help="limit the feedback correction so that it leaves every sensed contact that the plan's command "
                        "presses at least FRAC x the weight (in the controller's model): the correction lifts no "
                        "contact (default: the schedule's tracking.force_margin, else not limited)")
    p.add_argument("--rtol", type=_pos, default=1e-7, help="integrator relative tolerance (default 1e-7)")
    p.add_argument("--html", metavar="FILE", help="Meshcat page of the plan and up to 8 runs, overlaid")
    p.set_defaults(func=cmd_track)


def _line(name, res):
    def fmt(d):
        return ", ".join(f"{j} {v:.3g} {res['units'][j]}" for j, v in d.items())

    apex = f", apex {res['apex']:.4f} m" if res["apex"] is not None else ""
    return (f"{name}: {'COMPLETES' if res['success'] else 'fails'}{apex}; worst deviation from the plan "
            f"{fmt(res['worst_deviation'])} (at its knots {fmt(res['worst_deviation_knots'])}; tracking error "
            f"{fmt(res['worst_tracking_error'])})" + (f" ({'; '.join(res['reasons'])})" if res["reasons"] else ""))


def _reference_line(plan):
    ref = plan.reference_summary
    if ref["kind"] == "knots":
        return "reference: the plan's knots (--reference knots)"
    e = ref["error_to_knots"]
    names = plan.names
    units = ["mm" if u == "mm" else "mrad" for u in _units(plan)]
    pos = ", ".join(f"{j} {e[j]:.3g} {u}" for j, u in zip(names, units))
    vel = ", ".join(f"{j}_dot {e[j + '_dot']:.3g} {u}/s" for j, u in zip(names, units))
    how = ", ".join(f"{r['phase']} {r['judged_by']}" for r in ref["phases"])
    jump = max((max(t["jump"].values()) for t in ref["transitions"]), default=0.0)
    return (f"reference: the model's motion near the plan (verify's re-simulation per phase: {how}); from the plan's "
            f"knots at most {pos}; {vel}; largest jump at a transition (through the impact law) {jump:.3g} "
            f"(mm, mrad, /s)")


def _bar(total: int, name: str, enabled: bool):
    """A :class:`_Bar` on standard error while the runs go, or None when not wanted (or tqdm is missing)."""
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return _Bar(tqdm(total=total, desc=f"track {name}", unit="run", file=sys.stderr, dynamic_ncols=True,
                     mininterval=0.5))


class _Bar:
    """A progress line of done / completed / failed runs (tqdm's bar); a callable ``(done, result)`` for
    :func:`~ollie_mb.track.robustness.monte_carlo`."""

    def __init__(self, tq):
        self.tq, self.ok, self.failed = tq, 0, 0

    def __call__(self, done: int, res: dict) -> None:
        self.ok += bool(res.get("success"))
        self.failed += not res.get("success")
        self.tq.set_postfix_str(f"{self.ok} completed, {self.failed} failed", refresh=False)
        self.tq.update(done - self.tq.n)

    def close(self) -> None:
        self.tq.close()


def _units(plan):
    from ..numeric import joint_units

    return joint_units(plan.schedule.model.pinocchio)


def cmd_track(args) -> int:
    """parse -> plan, gains, unperturbed runs, Monte Carlo -> tracking.json, tracking.png (and --html)."""
    from ..trajectory import Trajectory
    from .common import check_file_writable

    if args.html:  # before the work: a page that cannot be written must not cost the runs, nor replace tracking.json
        check_file_writable(Path(args.html), "--html")
    traj = Trajectory.read(args.folder)
    check_file_writable(Path(args.folder) / "tracking.json", "DIR")  # the report goes beside the plan
    plan, plant = _plan(args, traj)
    gains = _gains(args, plan)
    report = {"plant": {"law": args.hold, "what": plant}, "force_margin": args.force_margin,
              "reference": plan.reference_summary, "gains": gains.info,
              "nominal": {}, "monte_carlo": {}}
    shown = _unperturbed(args, plan, gains, report)
    results = _monte_carlo(args, plan, gains, report) if args.runs > 0 else {}
    if "closed loop" in results:
        shown += [(f"seed {r['seed']}", r) for r in results["closed loop"]]
    _write(args, traj, plan, report, shown, bool(results))
    return 0


def _plan(args, traj):
    """The plan (the schedule's tracking section filling what the options leave), the plant's law and its name."""
    import time

    from ..track.plan import Plan

    sch = traj.load_schedule(args.schedule)
    t0 = time.perf_counter()
    plan = Plan(traj, sch, reference=args.reference)
    if args.force_margin is None and sch.spec.tracking is not None:
        args.force_margin = sch.spec.tracking.force_margin  # the schedule's, as its weights
    print(_reference_line(plan) + f" [{time.perf_counter() - t0:.1f} s]")
    for k, _ in args.vary or []:
        if k not in sch.model.args:
            raise InputError(f"--vary {k}: the model {sch.model.path.name} has no xacro argument '{k}'; "
                             f"it has: {', '.join(sch.model.args)}")
    problem = plan.schedule.to_problem()
    if args.hold is not None:
        plant = f"--hold {args.hold}"
    else:
        args.hold, plant = plant_law(problem, args.plant)
    print(f"plant: {plant}" + (" (--plant ideal simulates the plan's own law)" if args.plant == "physical"
                                and args.hold != plant_law(problem, "ideal")[0] else ""))
    return plan, plant


def _gains(args, plan):
    """The time-varying LQR along the plan, written as DIR/gains.npz."""
    import time

    from ..track.lqr import tvlqr

    over = {"position": args.position, "angle": args.angle, "velocity": args.velocity,
            "angular_velocity": args.angular_velocity, "control": args.control, "terminal": args.terminal}
    t0 = time.perf_counter()
    gains = tvlqr(plan, overrides=over, hold=args.hold, chain=args.chain, cap=args.cap,
                  liftoff_chain=not args.terminal_at_liftoff)
    path = gains.write(args.folder)
    print(f"gains: {path} ({len(gains.t)} knots, {gains.K.shape[1]} input(s) x {gains.K.shape[2]} states) in "
          f"{time.perf_counter() - t0:.1f} s; coordinates: " + "; ".join(
              f"{k} eliminates {', '.join(v['eliminated']) or 'none'}" for k, v in gains.info["coordinates"].items()))
    return gains


def _unperturbed(args, plan, gains, report) -> list:
    """The unperturbed closed and open loop: printed, recorded in ``report``; ``[(name, result)]``."""
    import time

    from ..track import robustness as rb
    from ..track.simulate import simulate

    shown = []
    for name, g in (("closed loop", gains), ("open loop", None)):
        t1 = time.perf_counter()
        res = rb.evaluate(plan, simulate(plan, g, rtol=args.rtol, atol=args.rtol * 1e-2, hold=args.hold,
                                         force_margin=args.force_margin))
        res["perturbation"] = {"model_args": {}}
        res["wall_s"] = time.perf_counter() - t1
        print(_line(f"unperturbed {name}", res) + f" [{res['wall_s']:.1f} s]")
        report["nominal"][name] = res
        shown.append((f"unperturbed {name}", res))
    return shown


def _monte_carlo(args, plan, gains, report) -> dict:
    """The seeded perturbed runs, closed loop (and open loop with --open-loop): a line each, recorded in ``report``."""
    import time

    from ..track import robustness as rb

    results = {}
    sizes = dict(offset_position=args.offset_position, offset_angle=args.offset_angle, vary=dict(args.vary or []),
                 effort_noise=args.effort_noise, strike_depth=args.strike_depth)
    modes = [("closed loop", gains)] + ([("open loop", None)] if args.open_loop else [])
    for name, g in modes:
        t1 = time.perf_counter()
        bar = _bar(args.runs, name, args.progress)
        try:
            results[name] = rb.monte_carlo(plan, g, args.runs, seed=args.seed, rtol=args.rtol, hold=args.hold,
                                           servo=args.servo, jobs=args.jobs, progress=bar,
                                           force_margin=args.force_margin, **sizes)
        finally:
            if bar is not None:
                bar.close()
        s = rb.summary(results[name])
        s["wall_s"] = time.perf_counter() - t1
        s["sizes"] = sizes
        s["jobs"] = args.jobs
        report["monte_carlo"][name] = {"summary": s, "runs": results[name]}
        if s["worst_deviation_completed"] is None:
            dev = "none: no run completed"
        else:
            dev = ", ".join(f"{j} {v:.3g}" for j, v in s["worst_deviation_completed"].items()) + " (mm / mrad)"
        print(f"{name}: {s['completed']} of {s['runs']} runs complete the trick ({100 * s['fraction']:.0f} %); apex "
              f"{s['apex_min'] if s['apex_min'] is None else round(s['apex_min'], 4)} .. "
              f"{s['apex_max'] if s['apex_max'] is None else round(s['apex_max'], 4)} m; worst deviation of the completed "
              f"runs {dev} [{s['wall_s']:.0f} s, {args.jobs} process(es)]")
    return results


def _write(args, traj, plan, report, shown, perturbed: bool) -> None:
    """DIR/tracking.json (its private fields left out), DIR/tracking.png and, with --html, the Meshcat page."""
    from ..track import robustness as rb
    from ..trajectory import atomic_write, jsonable

    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if not str(k).startswith("_")}
        if isinstance(x, list):
            return [strip(v) for v in x]
        return x

    atomic_write(Path(args.folder) / "tracking.json", json.dumps(strip(jsonable(report)), indent=2) + "\n")
    plot_runs = [r for n, r in shown if n != "unperturbed open loop"] if perturbed else [r for _, r in shown]
    rb.plot(plan, plot_runs, Path(args.folder) / "tracking.png", title=f"{args.folder}: the plan and its runs")
    print(f"wrote {Path(args.folder) / 'tracking.json'}, {Path(args.folder) / 'tracking.png'}")
    if args.html:
        from ..view import write_html

        trajs = [traj] + [rb.as_trajectory(plan, r) for _, r in shown[:9]]
        names = ["plan"] + [n for n, _ in shown[:9]]
        write_html(trajs, Path(args.html), overlay=True, names=names)
        print(f"wrote {args.html}")
