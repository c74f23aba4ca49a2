"""The paper's future work: a motor model instead of a constant acceleration bound.

``schedules/ollie_motor.yaml`` is the maximum-height ollie (``ollie_max.yaml``)
whose pole motor is limited by a torque-speed line,
``|tau| <= stall (1 - |theta_dot| / free_speed)`` (tau from the dynamics), with
the acceleration bound widened to 200 rad/s^2.  This script sweeps the stall
torque for a few no-load speeds (each sweep warm-starts value from value),
reads off the maximum height of a few assumed motors on that grid, solves those
again at 100 knots per phase (the coarse grid can miss the best landing), and draws

- ``height_vs_stall.png``: maximum height against stall torque, one line per no-load speed;
- ``torque_speed.png``: the (|theta_dot|, |tau|) points of the named motors' solutions and their lines.

Writes ``results/motor/``.

    python experiments/motor.py            # grid at 40 knots per phase, named motors at 100, ~5 min on 2 cores
    python experiments/motor.py --quick    # 20 knots per phase, a smaller grid, ~45 s
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import exputil as U
from ollie_mb.sweep import parse_values, run_sweep

SCHEDULE = U.SCHEDULES / "ollie_motor.yaml"

# Assumed motors, as (stall torque N m, no-load speed rad/s) at the pole joint: round
# figures in the range of robot actuators, not datasheets.
MOTORS = [
    ("A: quasi-direct-drive leg actuator (~120 N m peak, ~6 rad/s)", 120, 6),
    ("B: large robot-joint actuator (200 N m, 10 rad/s)", 200, 10),
    ("C: humanoid-knee-class actuator (~400 N m, 15 rad/s)", 400, 15),
    ("D: harmonic-drive servo gearmotor (600 N m, 6 rad/s)", 600, 6),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 knots per phase and a smaller grid")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    rec = U.Record("motor", args.quick, argv)
    out = rec.dir
    knots = 20 if args.quick else 40
    speeds = [6, 10, 15] if args.quick else [6, 10, 15, 24]
    stalls = "120,200,400,600" if args.quick else "120,160,200,300,400,600"
    grid = {}
    rows = []
    for w0 in speeds:
        res = run_sweep(SCHEDULE, "stall", parse_values(stalls), {"free_speed": w0, "knots": knots}, jobs=args.jobs,
                        out=out / f"free_speed={w0:g}_knots={knots}", log=print, progress=False, plot_joints=["y", "theta"])
        for r in res.rows:
            grid[(float(r["value"]), float(w0))] = r
            rows.append({"free_speed": w0, "stall": r["value"], "status": r["status"], "start": r["start"],
                         "h": r.get("report:apex") if r.get("success") else None,
                         "peak_effort": r.get("peak_effort_theta") if r.get("success") else None,
                         "iterations": r.get("iterations"), "time": r.get("total_time_s"), "folder": r["folder"],
                         "success": r.get("success"), "verify": U.verdict(r["folder"])})
    for r in rows:
        if r["success"]:
            tr = U.read_folder(r["folder"])
            w = tr.v[:, tr.joints.index("theta")]
            tau = tr.efforts["theta"]
            line = r["stall"] * (1 - np.abs(w) / r["free_speed"])
            r["peak_theta_dot"] = float(np.max(np.abs(w)))
            r["active_share"] = float(np.mean(np.abs(tau) >= line - 1e-3 * r["stall"]))
            r["peak_thdd"] = float(np.max(np.abs(tr.a[:, tr.joints.index("theta")])))
            imp = U.impact_analysis(tr)
            r["ke_after"], r["work_motor"], r["P_motor"] = imp["ke_after"], imp["work_motor"], imp["motor_impulse"]
            r["flight_s"], r["front_only_s"] = _duration(tr, "flight"), _duration(tr, "front_only")
            r["binds"] = _binding(tr, r["h"])
    U.write_csv(out / "grid.csv", rows)
    rec.add(f"### Maximum height on the motor grid ({knots} knots per phase, theta_ddot_max widened to 200 rad/s^2)")
    rec.add(U.md_table(rows, [("free_speed", "no-load speed (rad/s)"), ("stall", "stall torque (N m)"),
                              ("status", "IPOPT status"), ("start", "start"), ("h", "max height (m)", ".4f"),
                              ("peak_effort", "peak abs tau (N m)", ".0f"), ("peak_theta_dot", "peak abs theta_dot (rad/s)", ".2f"),
                              ("peak_thdd", "peak abs theta_ddot (rad/s^2)", ".0f"),
                              ("active_share", "share of knots on the motor line", ".2f"),
                              ("flight_s", "flight (s)", ".3f"), ("front_only_s", "front wheel only (s)", ".3f"),
                              ("binds", "also binding"),
                              ("work_motor", "motor impulse work at the strike (J)", ".0f"),
                              ("iterations", "iterations", "d"), ("time", "time (s)", ".1f"), ("verify", "verify")]))
    # the named motors
    named = []
    for name, stall, w0 in MOTORS:
        r = next((x for x in rows if x["stall"] == stall and x["free_speed"] == w0), None)
        if r is None:
            continue
        named.append({"motor": name, "stall": stall, "free_speed": w0, "status": r["status"], "h": r["h"],
                      "peak_effort": r["peak_effort"], "peak_theta_dot": r.get("peak_theta_dot"),
                      "folder": r["folder"], "success": r["success"], "verify": r["verify"]})
    # the named motors at 100 knots per phase, warm-started from the coarse solution (cold when that fails)
    if not args.quick:
        tasks = [{"stall": m["stall"], "free_speed": m["free_speed"], "warm": m["folder"] if m["success"] else None,
                  "folder": str(out / "named_knots=100" / f"stall={m['stall']:g}_free_speed={m['free_speed']:g}")}
                 for m in named]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            for m, res in zip(named, pool.map(_fine, tasks)):
                m.update(res)
                print(f"{m['motor']}: 100 knots per phase: {res['status_100']} ({res['time_100']:.1f} s)", flush=True)
                m["verify_100"] = U.verdict(res.get("folder_100"))
    rec.add("### Named (assumed) motors")
    rec.add(U.md_table(named, [("motor", "motor"), ("stall", "stall (N m)"), ("free_speed", "no-load speed (rad/s)"),
                               ("status", "IPOPT status"), ("h", f"max height, {knots} knots/phase (m)", ".4f"),
                               ("status_100", "IPOPT status, 100 knots/phase"), ("start_100", "start"),
                               ("h_100", "max height, 100 knots/phase (m)", ".4f"),
                               ("front_only_100", "front wheel only, 100 knots/phase (s)", ".3f"),
                               ("binds_100", "also binding"),
                               ("peak_effort", "peak abs tau (N m)", ".0f"), ("peak_theta_dot", "peak abs theta_dot (rad/s)", ".2f"),
                               ("verify", f"verify, {knots} knots/phase"), ("verify_100", "verify, 100 knots/phase")]))
    _figures(rows, named, speeds, out)
    rec.add(f"Figures: {U.rel(out / 'height_vs_stall.png')}, {U.rel(out / 'torque_speed.png')}.")
    rec.write()
    return 0


def _duration(tr, phase) -> float:
    sl = tr.phase_slice(phase)
    return float(tr.t[sl.stop - 1] - tr.t[sl.start])


def _binding(tr, h) -> str:
    """Other bounds the maximum rests on: a phase duration at its upper bound, the lower bound on y(T/2)."""
    p = tr.info["parameters"]
    out = [f"{name} = t_max" for name in tr.phase_names if _duration(tr, name) >= p.get("t_max", 1e9) - 1e-6 and name == "flight"]
    if h is not None and abs(h - p.get("y_min", -1)) < 1e-6:
        out.append("y(T/2) = y_min")
    return ", ".join(out)


def _fine(task):
    """(worker) a named motor at 100 knots per phase."""
    import time

    import exputil as U2

    t0 = time.perf_counter()
    warm = U2.read_folder(task["warm"]) if task["warm"] else None
    tr = U2.solve_folder(SCHEDULE, {"stall": task["stall"], "free_speed": task["free_speed"], "knots": 100},
                         task["folder"], warm=warm)
    return {"status_100": tr.info["status"], "h_100": tr.info["report"]["apex"] if tr.success else None,
            "start_100": tr.info.get("start", "reused"), "time_100": time.perf_counter() - t0,
            "front_only_100": _duration(tr, "front_only") if tr.success else None,
            "binds_100": _binding(tr, tr.info["report"]["apex"]) if tr.success else "", "folder_100": task["folder"]}


def _figures(rows, named, speeds, out):
    plt = U.mpl()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for i, w0 in enumerate(speeds):
        pts = sorted((r["stall"], r["h"]) for r in rows if r["free_speed"] == w0 and r["h"] is not None)
        bad = [r["stall"] for r in rows if r["free_speed"] == w0 and r["h"] is None]
        if pts:
            ax.plot(*zip(*pts), "o-", color=f"C{i}", label=f"no-load speed {w0:g} rad/s")
        for b in bad:
            ax.plot(b, 0.2257, "x", color=f"C{i}", ms=8)
    for m in named:
        if m["h"] is not None:
            ax.annotate(m["motor"].split(":")[0], (m["stall"], m["h"]), textcoords="offset points", xytext=(4, 6), fontsize=8)
        if m.get("h_100") is not None:
            ax.plot(m["stall"], m["h_100"], "s", ms=9, mfc="none", mec="k", mew=1.2)
    if any(m.get("h_100") is not None for m in named):
        ax.plot([], [], "s", ms=9, mfc="none", mec="k", mew=1.2, label="named motor at 100 knots per phase")
    # the torque that holds the whole CoM over the back axle (the front wheel just lifts), quasi-statically:
    # m_r g H |cos theta| with m_r H cos theta = -(m_r + m_b) L / 2
    tau_min = (65.0 + 5.0) * 9.81 * 0.5 / 2
    ax.axvline(tau_min, color="k", ls="--", lw=0.8)
    ax.text(tau_min, 1.3, f" (m_r + m_b) g L/2 = {tau_min:.0f} N m:\n holding the CoM over\n the back axle", fontsize=7)
    for r in rows:
        if r.get("binds") and "t_max" in r["binds"]:
            ax.plot(r["stall"], r["h"], "*", color="k", ms=9)
    if any(r.get("binds") and "t_max" in r["binds"] for r in rows):
        ax.plot([], [], "*", color="k", ms=9, label="flight lasts t_max = 1 s (that bound binds)")
    ax.axhline(0.2257, color="grey", ls=":", lw=0.8)
    ax.text(ax.get_xlim()[0], 0.2257, "  board CoM at the tail strike (x: not solved)", va="bottom", fontsize=7, color="grey")
    ax.set_xlabel("motor stall torque at the pole joint (N m)")
    ax.set_ylabel("maximum board CoM height at the middle knot (m)")
    ax.set_title("Maximum jump height with a torque-speed motor limit", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "height_vs_stall.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for i, m in enumerate(named):
        if not m["success"]:
            continue
        tr = U.read_folder(m.get("folder_100") if m.get("h_100") is not None else m["folder"])
        w = np.abs(tr.v[:, tr.joints.index("theta")])
        tau = np.abs(tr.efforts["theta"])
        ax.plot(w, tau, ".", ms=3, color=f"C{i}", label=m["motor"].split("(")[0].strip())
        ax.plot([0, m["free_speed"]], [m["stall"], 0], "-", color=f"C{i}", lw=1)
    ax.set_xlabel("|theta_dot| (rad/s)")
    ax.set_ylabel("|tau| motor effort (N m)")
    ax.set_title("Knots of the named motors' maximum-height solutions (100 knots per phase where solved)\n"
                 "against each motor's torque-speed line", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "torque_speed.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
