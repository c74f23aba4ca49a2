"""The maximum jump height, found directly, and its curve against the acceleration bound.

1. ``schedules/ollie_max.yaml`` (ollie.yaml with y_{T/2} = jump_height replaced by
   "maximize y at the middle knot" + a small effort term) at the paper's
   settings: solved on 20 knots per phase, then on 100 (warm-started), for a few
   weights of the effort term (its bias on the maximum).
2. Cross-check against the feasibility boundary of the paper's schedule:
   ``ollie.yaml`` swept over jump heights just around that maximum (100 knots per phase).
3. The curve of the maximum height against ``theta_ddot_max`` (10 to 100 rad/s^2):
   a sweep of ``ollie_max.yaml`` on a coarse grid (40 knots per phase, each value
   warm-started from its neighbour), with points at 100 knots per phase to show
   the coarse grid agrees.

Writes ``results/max_height/`` (``report.md``, ``curve.csv``, ``curve.png`` and the
trajectory folders).

    python experiments/max_height.py            # ~4.5 min on 2 cores
    python experiments/max_height.py --quick    # 20 knots per phase, 4 bounds, ~35 s
"""

from __future__ import annotations

import argparse

import numpy as np

import exputil as U
from ollie_mb.sweep import parse_values, run_sweep

MAX = U.SCHEDULES / "ollie_max.yaml"
OLLIE = U.SCHEDULES / "ollie.yaml"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="coarse grids and fewer values")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    rec = U.Record("max_height", args.quick, argv)
    out = rec.dir
    fine = 20 if args.quick else 100
    coarse = 20 if args.quick else 40

    # 1. the maximum at the paper's settings, and the effort weight's bias
    weights = [1e-4] if args.quick else [1e-3, 1e-4, 1e-5]
    rows = []
    best = None
    for w in weights:
        trs = U.chain(MAX, {"effort_weight": w}, [20, fine] if fine != 20 else [20], out / f"default_effort={w:g}")
        tr = trs[-1]
        rows.append({"effort_weight": w, "knots": tr.info["knots"], "status": tr.info["status"],
                     "apex": tr.info["report"]["apex"], "y_max": float(np.max(tr.joint("y"))),
                     "iterations": tr.info["iterations"], "time": tr.info.get("total_time_s"),
                     "effort": _effort(tr), "kickoff": tr.info["report"]["kickoff"],
                     "peak_effort": tr.info["peak_effort"].get("theta"), "coarse_apex": trs[0].info["report"]["apex"],
                     "verify": U.verdict(out / f"default_effort={w:g}" / f"knots={fine if fine != 20 else 20}")})
        if abs(w - 1e-4) < 1e-12:
            best = tr
    rec.add(f"### 1. Maximum at theta_ddot_max = 25 rad/s^2 ({fine} knots per phase; 20 first)")
    rec.add(U.md_table(rows, [("effort_weight", "effort weight"), ("knots", "knots (total)"), ("status", "IPOPT status"),
                              ("coarse_apex", "max y(T/2), 20 knots/phase (m)", ".4f"),
                              ("apex", f"max y(T/2), {fine} knots/phase (m)", ".4f"), ("y_max", "max y over the motion (m)", ".4f"),
                              ("effort", "integral theta_ddot^2 dt", ".0f"), ("kickoff", "kick-off (s)", ".3f"),
                              ("peak_effort", "peak motor effort (N m)", ".0f"), ("iterations", "iterations", "d"),
                              ("time", "time (s)", ".1f"), ("verify", f"verify, {fine} knots/phase")]))
    h_max = best.info["report"]["apex"]

    # 2. the feasibility boundary of the paper's schedule around it
    vals = "0.49,0.5,0.51" if args.quick else "0.5,0.501,0.502,0.505"
    sets = {"knots": fine} if fine != 100 else {}
    res = run_sweep(OLLIE, "jump_height", parse_values(vals), sets, jobs=args.jobs, out=out / "boundary",
                    log=print, plot_joints=["y"], progress=False)
    rec.add(f"### 2. Feasibility boundary of ollie.yaml around it (`ollie-mb sweep --param jump_height --values {vals}"
            + "".join(f" --set {k}={v}" for k, v in sets.items()) + f" --out experiments/{U.rel(out / 'boundary')}`)")
    for r in res.rows:
        r["verify"] = U.verdict(r.get("folder"))
    rec.add(U.md_table(res.rows, [("value", "jump height (m)"), ("status", "IPOPT status"), ("start", "start"),
                                  ("iterations", "iterations", "d"), ("total_time_s", "time (s)", ".1f"),
                                  ("report:apex", "y(T/2) (m)", ".4f"), ("verify", "verify")]))
    ok = [r["value"] for r in res.rows if r.get("success")]
    bad = [r["value"] for r in res.rows if not r.get("success")]
    rec.add(f"Maximum found directly (effort weight 1e-4): {h_max:.4f} m. Sweep: solved up to "
            f"{max(ok) if ok else '–'} m, not solved from {min(bad) if bad else '–'} m.")

    # 3. the curve against theta_ddot_max
    bounds = "10,25,50,100" if args.quick else "10,15,17.5,20,25,35,50,75,100"
    res = run_sweep(MAX, "theta_ddot_max", parse_values(bounds), {"knots": coarse}, jobs=args.jobs,
                    out=out / f"curve_knots={coarse}", log=print, progress=False)
    # the same with the phase-duration bound t_max doubled (at high bounds the flight lasts t_max = 1 s)
    res2 = run_sweep(MAX, "theta_ddot_max", parse_values(bounds), {"knots": coarse, "t_max": 2.0}, jobs=args.jobs,
                     out=out / f"curve_knots={coarse}_t_max=2", log=print, progress=False)
    by2 = {r["value"]: r for r in res2.rows}
    curve = []
    for r in res.rows:
        curve.append({"theta_ddot_max": r["value"], "status": r["status"], "success": r["success"], "start": r["start"],
                      "h_coarse": r.get("report:apex") if r.get("success") else None,
                      "iterations": r.get("iterations"), "time": r.get("total_time_s"),
                      "peak_effort": r.get("peak_effort_theta") if r.get("success") else None,
                      "flight_s": _flight(r["folder"]) if r.get("success") else None,
                      "h_tmax2": by2[r["value"]].get("report:apex") if by2[r["value"]].get("success") else None,
                      "status_tmax2": by2[r["value"]]["status"],
                      "flight_s_tmax2": _flight(by2[r["value"]]["folder"]) if by2[r["value"]].get("success") else None,
                      "verify": U.verdict(r.get("folder")), "verify_tmax2": U.verdict(by2[r["value"]].get("folder"))})
    checks = [c["theta_ddot_max"] for c in curve if c["success"]] if not args.quick else [25.0]  # each on the fine grid too
    for c in curve:
        if c["theta_ddot_max"] in checks and c["success"] and fine != coarse:
            warm = U.read_folder(out / f"curve_knots={coarse}" / f"theta_ddot_max={c['theta_ddot_max']:g}")
            tr = U.solve_folder(MAX, {"theta_ddot_max": c["theta_ddot_max"], "knots": fine},
                                out / f"check_knots={fine}" / f"theta_ddot_max={c['theta_ddot_max']:g}", warm=warm)
            c["h_fine"] = tr.info["report"]["apex"] if tr.success else None
            c["fine_status"] = tr.info["status"]
            c["verify_fine"] = U.verdict(out / f"check_knots={fine}" / f"theta_ddot_max={c['theta_ddot_max']:g}")
    U.write_csv(out / "curve.csv", curve)
    rec.add(f"### 3. Maximum height against theta_ddot_max ({coarse} knots per phase; "
            f"{fine} knots per phase where given)")
    rec.add(U.md_table(curve, [("theta_ddot_max", "theta_ddot_max (rad/s^2)"), ("status", "IPOPT status"),
                               ("start", "start"), ("h_coarse", f"max height, {coarse} knots/phase (m)", ".4f"),
                               ("h_fine", f"max height, {fine} knots/phase (m)", ".4f"),
                               ("flight_s", "flight (s)", ".3f"),
                               ("peak_effort", "peak motor effort (N m)", ".0f"),
                               ("iterations", "iterations", "d"), ("time", "time (s)", ".1f"),
                               ("status_tmax2", "IPOPT status, t_max = 2 s"),
                               ("h_tmax2", f"max height, t_max = 2 s, {coarse} knots/phase (m)", ".4f"),
                               ("flight_s_tmax2", "flight, t_max = 2 s (s)", ".3f"),
                               ("verify", f"verify, {coarse} knots/phase"), ("verify_fine", f"verify, {fine} knots/phase"),
                               ("verify_tmax2", "verify, t_max = 2 s")]))
    _figure(curve, coarse, fine, out / "curve.png", h_max)
    rec.add(f"Figures: {U.rel(out / 'curve.png')}, {U.rel(out / f'curve_knots={coarse}' / 'family_y.png')}.")
    rec.write({"h_max": h_max})
    return 0


def _flight(folder) -> float:
    tr = U.read_folder(folder)
    sl = tr.phase_slice("flight")
    return float(tr.t[sl.stop - 1] - tr.t[sl.start])


def _effort(tr) -> float:
    a = tr.a[:, tr.joints.index("theta")]
    total = 0.0
    for name in tr.phase_names:
        sl = tr.phase_slice(name)
        t, x = tr.t[sl], a[sl] ** 2
        total += float(np.sum(0.5 * (x[1:] + x[:-1]) * np.diff(t)))
    return total


def _figure(curve, coarse, fine, path, h_max):
    plt = U.mpl()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ok = [c for c in curve if c["success"]]
    ax.plot([c["theta_ddot_max"] for c in ok], [c["h_coarse"] for c in ok], "o-",
            label=f"{coarse} knots per phase, phase durations up to t_max = 1 s (the schedule's)")
    f = [c for c in curve if c.get("h_fine") is not None]
    if f:
        ax.plot([c["theta_ddot_max"] for c in f], [c["h_fine"] for c in f], "s", ms=9, mfc="none", mew=1.5,
                label=f"{fine} knots per phase")
    t2 = [c for c in curve if c.get("h_tmax2") is not None]
    if t2:
        ax.plot([c["theta_ddot_max"] for c in t2], [c["h_tmax2"] for c in t2], "^--", ms=5,
                label=f"{coarse} knots per phase, phase durations up to t_max = 2 s")
    bad = [c for c in curve if not c["success"]]
    for c in bad:
        ax.axvline(c["theta_ddot_max"], color="r", lw=0.8, ls=":")
    ax.axhline(0.5, color="grey", ls="--", lw=0.8)
    ax.text(ax.get_xlim()[0], 0.5, "  paper: 0.5 m at 25 rad/s^2", va="bottom", fontsize=8, color="grey")
    ax.axvline(25, color="grey", lw=0.6)
    ax.set_xlabel("theta_ddot_max, bound on |theta_ddot| (rad/s^2)")
    ax.set_ylabel("maximum board CoM height at the middle knot (m)")
    ax.set_title("Maximum jump height against the acceleration bound" + (" (red: not solved)" if bad else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
