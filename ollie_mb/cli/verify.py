"""``ollie-mb verify DIR``: the options and the command."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import InputError
from ..verify.checks import DEFAULT_TOLERANCES, verify_trajectory
from ..verify.source import problem_of


def _nonneg(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return v


def add_command(subparsers, argv: list[str] | None = None) -> None:
    """Register ``ollie-mb verify DIR [--tol-* ...]``."""
    d = DEFAULT_TOLERANCES
    p = subparsers.add_parser(
        "verify", help="check a written trajectory by independent re-simulation",
        description="Re-simulate each phase of a solved trajectory from its first knot (SciPy DOP853, numeric Pinocchio "
                    "constrained dynamics; no optimizer), and check the state error, contact forces, penetration, bounds "
                    "and the impact laws against tolerances. Exit 0 within tolerances, 1 not, 2 unreadable input.")
    p.add_argument("folder", metavar="DIR", help="a folder with trajectory.csv and solution.json")
    p.add_argument("--schedule", metavar="FILE", help="the schedule file to use instead of the one recorded in solution.json "
                                                      "(its sha256 must still match the recorded one)")
    p.add_argument("--tol-position", type=_nonneg, metavar="MM", default=d["position_mm"],
                   help=f"re-simulated length error and position jumps, mm (default {d['position_mm']:g})")
    p.add_argument("--tol-angle", type=_nonneg, metavar="MRAD", default=d["angle_mrad"],
                   help=f"re-simulated angle error, mrad (default {d['angle_mrad']:g})")
    p.add_argument("--tol-velocity", type=_nonneg, metavar="MM/S", default=d["velocity_mm_s"],
                   help=f"re-simulated linear-velocity error, mm/s (default {d['velocity_mm_s']:g})")
    p.add_argument("--tol-angular-velocity", type=_nonneg, metavar="MRAD/S", default=d["angular_mrad_s"],
                   help=f"re-simulated angular-velocity error, mrad/s (default {d['angular_mrad_s']:g})")
    p.add_argument("--tol-force-rel", type=_nonneg, metavar="X", default=d["force_rel"],
                   help=f"contact-force error as a fraction of the total weight (default {d['force_rel']:g})")
    p.add_argument("--tol-penetration", type=_nonneg, metavar="MM", default=d["penetration_mm"],
                   help=f"depth of a point below its height, and an active contact's gap, mm (default {d['penetration_mm']:g})")
    p.add_argument("--tol-bounds", type=_nonneg, metavar="X", default=d["bounds"],
                   help=f"bound and constraint violation, SI units (forces x weight) (default {d['bounds']:g})")
    p.add_argument("--tol-impact", type=_nonneg, metavar="MM/S", default=d["impact_mm_s"],
                   help=f"post-impact velocity against the declared law, mm/s or mrad/s (default {d['impact_mm_s']:g})")
    p.add_argument("--no-shadow", action="store_true",
                   help="judge every phase by its open-loop re-simulation from the first knot only (no shadowing correction "
                        "of the first knot for open-loop unstable phases)")
    p.add_argument("--json", metavar="FILE", help="also write the report as JSON to FILE")
    p.set_defaults(func=cmd_verify)


def cmd_verify(args) -> int:
    import json

    from ..trajectory import Trajectory, _jsonable, atomic_write

    traj = Trajectory.read(args.folder)
    prob = problem_of(traj, args.schedule)  # a folder: the recorded schedule, as a problem
    tol = {"position_mm": args.tol_position, "angle_mrad": args.tol_angle, "velocity_mm_s": args.tol_velocity,
           "angular_mrad_s": args.tol_angular_velocity, "force_rel": args.tol_force_rel,
           "penetration_mm": args.tol_penetration, "bounds": args.tol_bounds, "impact_mm_s": args.tol_impact}
    rep = verify_trajectory(traj, prob, tol, shadow=not args.no_shadow)
    i = traj.info
    title = (f"verify {args.folder}: '{prob.name}', {len(traj.t)} knots, {traj.rule} rule, "
             f"solver {'succeeded' if i.get('success') else 'did NOT succeed'} ({i.get('status', '?')})")
    print(rep.format(title))
    if args.json:
        try:
            atomic_write(Path(args.json), json.dumps(_jsonable(rep.to_json()), indent=2) + "\n")
        except OSError as exc:
            raise InputError(f"{args.json}: cannot write the report: {exc.strerror or exc}") from None
    return 0 if rep.ok else 1
