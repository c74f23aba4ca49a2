"""``ollie-mb verify DIR``: the options and the command."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import InputError
from ..verify.checks import verify_trajectory
from ..verify.tolerances import DEFAULT_TOLERANCES


def _nonneg(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return v


# option, field of Tolerances, metavar, what it bounds (units in the metavar)
TOLERANCE_OPTIONS = (
    ("--tol-position", "position_mm", "MM", "re-simulated length error and position jumps, mm"),
    ("--tol-angle", "angle_mrad", "MRAD", "re-simulated angle error, mrad"),
    ("--tol-velocity", "velocity_mm_s", "MM/S", "re-simulated linear-velocity error, mm/s"),
    ("--tol-angular-velocity", "angular_mrad_s", "MRAD/S", "re-simulated angular-velocity error, mrad/s"),
    ("--tol-force-rel", "force_rel", "X", "contact-force error as a fraction of the total weight"),
    ("--tol-penetration", "penetration_mm", "MM", "depth of a point below its height, and an active contact's gap, mm"),
    ("--tol-bounds", "bounds", "X", "bound and constraint violation, SI units (forces x weight)"),
    ("--tol-impact", "impact_mm_s", "MM/S", "post-impact velocity against the declared law, mm/s or mrad/s"),
)


def _dest(key: str) -> str:
    return "tol_" + key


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
    for flag, key, metavar, what in TOLERANCE_OPTIONS:
        p.add_argument(flag, type=_nonneg, metavar=metavar, default=getattr(d, key), dest=_dest(key),
                       help=f"{what} (default {getattr(d, key):g})")
    p.add_argument("--no-shadow", action="store_true",
                   help="judge every phase by its open-loop re-simulation from the first knot only (no shadowing correction "
                        "of the first knot for open-loop unstable phases)")
    p.add_argument("--json", metavar="FILE", help="also write the report as JSON to FILE")
    p.set_defaults(func=cmd_verify)


def cmd_verify(args) -> int:
    import json

    from ..trajectory import Trajectory, atomic_write, jsonable
    from .common import check_file_writable

    if args.json:  # before the re-simulation: a report that cannot be written must not cost it
        check_file_writable(Path(args.json), "--json")
    traj = Trajectory.read(args.folder)
    prob = traj.load_problem(args.schedule)  # a folder: the recorded schedule, as a problem
    tol = {key: getattr(args, _dest(key)) for _, key, _, _ in TOLERANCE_OPTIONS}
    rep = verify_trajectory(traj, prob, tol, shadow=not args.no_shadow)
    i = traj.info
    title = (f"verify {args.folder}: '{prob.name}', {len(traj.t)} knots, {traj.rule} rule, "
             f"solver {'succeeded' if i.get('success') else 'did NOT succeed'} ({i.get('status', '?')})")
    print(rep.format(title))
    if args.json:
        try:
            atomic_write(Path(args.json), json.dumps(jsonable(rep.to_json()), indent=2) + "\n")
        except OSError as exc:
            raise InputError(f"{args.json}: cannot write the report: {exc.strerror or exc}") from None
    return 0 if rep.ok else 1
