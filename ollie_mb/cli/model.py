"""``ollie-mb model``: compile a xacro model to URDF, or print a model summary (``--info``)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from .common import SIGNAL_AND_BUG_EXITS, check_file_writable, defaults_text, parse_overrides, write_file


def add_command(subparsers, argv: list[str] | None = None) -> None:
    """Register ``ollie-mb model``."""
    _, args_text = defaults_text(argv)
    m = subparsers.add_parser("model", help="compile the xacro model to URDF, or print a model summary",
                       description="Compile a xacro model to URDF (default: the skateboard to urdf/skateboard.urdf), "
                                   "or print its bodies, masses (kg), frames (m) and kick-off angle (rad) with --info.",
                       epilog="exit codes: 0 done; 2 bad input (the message names the file, the argument and the value; "
                              "nothing is written); " + SIGNAL_AND_BUG_EXITS + ".")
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


def cmd_model(args) -> int:
    from ..model import compile_xacro, is_xacro, load_model
    from ..resources import default_model, default_model_output

    src = Path(args.source) if args.source else default_model()
    if not src.is_file():
        raise InputError(f"{src}: model file not found (expected a .urdf.xacro, or a .urdf with --info)"
                         if not src.exists() else f"{src}: expected a model file, found a folder")
    over = parse_overrides(args.set)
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
    check_file_writable(out, "--out")
    write_file(out, text, f"{out}: cannot write the URDF")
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
    from ..errors import OllieError
    from ..model import solve_configuration
    from ..schedule import Touchdown, load_schedule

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
                print(f"  {_impact_word(spec, ph.name)} angle: {n} = {ang:.4f} rad ({np.degrees(ang):.2f} deg)")


def _impact_word(spec, phase: str) -> str:
    """The schedule's name for the impact that enters ``phase``: the label of the report figure that is that
    phase's start (the ollie's ``kickoff: {phase_start: flight}``, labelled kick-off), else "impact"."""
    for name, r in spec.report.items():
        if r.phase_start == phase:
            f = spec.figures.get(name)
            return (f.label if f is not None and f.label else name)
    return "impact"
