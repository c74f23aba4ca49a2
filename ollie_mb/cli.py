"""The ``ollie-mb`` command: a thin shell over the library.

Exit codes: 0 success; 1 the solver (or a check) did not succeed — files are
still written, marked as failed; 2 bad input (the message names the file, the
field and the value; no traceback).
"""

from __future__ import annotations

import argparse
import signal
import sys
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
    from .resources import default_model, default_urdf
    from .trajectory import atomic_write

    src = Path(args.source) if args.source else default_model()
    over = _overrides(args.set)
    if args.info:
        model = load_model(src, over)
        print_model_info(model)
        return 0
    if not is_xacro(src):
        raise InputError(f"{src}: expected a .xacro file to compile")
    text = compile_xacro(src, over)
    load_model(src, over)  # validate what we are about to write
    out = Path(args.out) if args.out else (default_urdf() if not over else None)
    if out is None:
        sys.stdout.write(text)
        return 0
    try:
        atomic_write(out, text)
    except OSError as exc:
        raise InputError(f"{out}: cannot write the URDF: {exc.strerror or exc}") from None
    print(f"wrote {out}")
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
def summary_lines(traj) -> list[str]:
    i = traj.info
    lines = [
        f"status      {i['status']}  ({'solved' if i['success'] else 'NOT solved'})",
        f"iterations  {i['iterations']}",
        f"solve time  {i['solve_time_s']:.3f} s   (build {i['build_time_s']:.3f} s)",
        f"objective   {i['objective']:.6g}",
        f"violation   {i['max_violation']:.2e}" + ("" if i["success"] else f"   worst: {i.get('worst_constraint', '')}"),
    ]
    if i.get("jump_height") is not None:
        lines.append(f"jump height {i['jump_height']:.4f} m requested")
    for k, v in (i.get("report") or {}).items():
        unit = "s" if k in ("kickoff", "liftoff") or k.endswith("_time") else ""
        lines.append(f"{k:<11} {v:.4f} {unit}".rstrip())
    lines.append(f"duration    {i['duration_s']:.4f} s over {i['knots']} knots ({i['rule']})")
    if "verify" in i:
        lines.append(f"verify      {i['verify']['verdict']}")
    return lines


def cmd_solve(args) -> int:
    from .solve import Solver
    from .trajectory import Trajectory

    sch, rule = _load(args)
    out = Path(args.out)
    _check_writable(out)
    warm = Trajectory.read(args.warm) if args.warm else None
    print(f"solving '{sch.spec.name}' ({sch.total_knots} knots) on {sch.model.path.name} ...", flush=True)
    solver = Solver.create(sch, rule=rule)
    traj = solver.run(warm=warm)
    if not args.no_verify:
        try:
            from .verify import verify_trajectory

            rep = verify_trajectory(traj, sch)
            traj.info["verify"] = rep
        except ImportError:
            pass
    traj.write(out)
    if not args.no_plot:
        from .plots import plot_trajectory

        plot_trajectory(traj, out / "trajectory.png")
    if args.html:
        from .view import write_html

        write_html([traj], Path(args.html), schedule=sch)
    for line in summary_lines(traj):
        print(line)
    print(f"wrote {out}/")
    return 0 if traj.success else 1


def _check_writable(out: Path) -> None:
    import os

    p = out
    while not p.exists():
        p = p.parent
    if not p.is_dir() or not os.access(p, os.W_OK):
        raise InputError(f"{out}: the output folder cannot be written ({p} is not a writable folder)")


# --------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    from .resources import default_schedule

    p = argparse.ArgumentParser(
        prog="ollie-mb",
        description="Optimal hybrid trajectories through planned contact sequences, from a URDF model and a contact-schedule file.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    m = sub.add_parser("model", help="compile the xacro model to URDF, or print a model summary",
                       description="Compile a xacro model to URDF (default: the skateboard to urdf/skateboard.urdf), or print its bodies, masses, frames and kick-off angle with --info.")
    m.add_argument("source", nargs="?", help="a .urdf.xacro (or .urdf with --info); default: the shipped skateboard xacro")
    m.add_argument("--set", action="append", metavar="NAME=VALUE", help="xacro argument override, e.g. --set m_r=55 (kg) --set L=0.45 (m); repeatable")
    m.add_argument("--out", metavar="FILE", help="where to write the URDF (default: urdf/skateboard.urdf without --set, standard output with --set)")
    m.add_argument("--info", action="store_true", help="print bodies, masses (kg), joints, frames (m) and the impact configurations (rad)")
    m.set_defaults(func=cmd_model)

    s = sub.add_parser("solve", help="solve a contact schedule (default: the paper's ollie)",
                       description="Transcribe a contact schedule into one NLP and solve it with IPOPT. Writes trajectory.csv, effort.csv, solution.json and trajectory.png into --out. Exit 0 solved, 1 not solved (files written, marked failed), 2 bad input.")
    _schedule_args(s, default_schedule())
    s.add_argument("--height", type=float, metavar="METRES", help="requested board CoM height at the middle knot, m (sets the parameter jump_height; default from the schedule: 0.3)")
    s.add_argument("--out", default="out", metavar="DIR", help="output folder (default: ./out)")
    s.add_argument("--warm", metavar="DIR", help="warm-start from an earlier solution folder")
    s.add_argument("--html", metavar="FILE", help="also write a self-contained HTML animation (Meshcat) to FILE")
    s.add_argument("--no-plot", action="store_true", help="do not write trajectory.png")
    s.add_argument("--no-verify", action="store_true", help="skip the independent re-simulation check")
    s.set_defaults(func=cmd_solve)

    for name, helptext in (("sweep", "solve one schedule over a range of a parameter"),
                           ("view", "show a solved trajectory in Meshcat, live or as an HTML page"),
                           ("verify", "check a written trajectory by independent re-simulation")):
        extra = _optional_command(name)
        if extra is not None:
            extra(sub)
    return p


def _schedule_args(s, default):
    s.add_argument("--schedule", metavar="FILE", default=None, help=f"contact-schedule YAML (default: the shipped ollie, {default.name})")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a schedule parameter (jump_height m, e, theta_ddot_max rad/s^2, knots, impact_law newton|guard, rule euler|trapezoidal, ...) or a xacro argument of the model (m_r kg, L m, ...); repeatable")
    s.add_argument("--rule", choices=["euler", "trapezoidal"], help="integration rule (default: the schedule's transcription.rule)")


def _optional_command(name):
    import importlib

    try:
        mod = importlib.import_module(f".{name}", __package__)
    except ImportError:
        return None
    return getattr(mod, "add_command", None)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        return int(args.func(args) or 0)
    except OllieError as exc:
        print(f"ollie-mb: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("ollie-mb: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
