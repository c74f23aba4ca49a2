"""Geometry and mass studies: the maximum jump height against the model's xacro arguments.

For each of the rider mass ``m_r``, the wheelbase ``L``, the tail length ``w`` and
the pole length (hip height) ``H``, sweeps ``schedules/ollie_max.yaml``
(theta_ddot_max = 25 rad/s^2, everything else at Table 1) over a range of the
argument, each value warm-started from its neighbour, on a coarse grid (40 knots
per phase; ``max_height.py`` shows 40 and 100 knots per phase agree at the
default).  Also reports the kick-off pitch (where the tail strikes), the peak
motor effort and the energy at the strike.

Writes ``results/geometry/`` (``report.md``, ``geometry.csv``, ``geometry.png`` and
one sweep folder per argument).

    python experiments/geometry.py            # ~1.5 min on 2 cores
    python experiments/geometry.py --quick    # 20 knots per phase, m_r and L only, ~20 s
"""

from __future__ import annotations

import argparse

import exputil as U
from ollie_mb.sweep import parse_values, run_sweep

SCHEDULE = U.SCHEDULES / "ollie_max.yaml"
STUDIES = [
    ("m_r", "rider mass m_r (kg)", "40,50,65,80,100", 65.0),
    ("L", "wheelbase L (m)", "0.35,0.4,0.45,0.5,0.55,0.6", 0.5),
    ("w", "tail length w beyond the axle (m)", "0.1,0.13,0.16,0.19,0.22", 0.16),
    ("H", "pole length H, pivot to rider (m)", "0.6,0.7,0.85,1.0,1.1", 0.85),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 knots per phase; m_r and L only")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    rec = U.Record("geometry", args.quick, argv)
    out = rec.dir
    knots = 20 if args.quick else 40
    studies = STUDIES[:2] if args.quick else STUDIES
    allrows = []
    panels = []
    for name, label, values, default in studies:
        res = run_sweep(SCHEDULE, name, parse_values(values), {"knots": knots}, jobs=args.jobs,
                        out=out / f"{name}_knots={knots}", log=print, progress=False, plot_joints=["y", "theta"])
        rows = []
        for r in res.rows:
            row = {"param": name, "value": r["value"], "status": r["status"], "start": r["start"],
                   "h": r.get("report:apex") if r.get("success") else None,
                   "kickoff": r.get("report:kickoff") if r.get("success") else None,
                   "peak_effort": r.get("peak_effort_theta") if r.get("success") else None,
                   "iterations": r.get("iterations"), "time": r.get("total_time_s"), "success": r.get("success")}
            if r.get("success"):
                tr = U.read_folder(r["folder"])
                k = tr.phase_slice("flight").start
                row["phi_kick"] = float(tr.q[k, tr.joints.index("phi")])
                row["y_kick"] = float(tr.q[k, tr.joints.index("y")])
                imp = U.impact_analysis(tr)
                row["ke_after"], row["work_motor"] = imp["ke_after"], imp["work_motor"]
                row["theta_dot_kick"] = float(tr.v[k - 1, tr.joints.index("theta")])
            rows.append(row)
        allrows += rows
        panels.append((name, label, default, rows))
        rec.add(f"### Maximum height against {label} ({knots} knots per phase; "
                f"`ollie-mb sweep --schedule experiments/schedules/ollie_max.yaml --param {name} --values {values} "
                f"--set knots={knots}`)")
        rec.add(U.md_table(rows, [("value", label), ("status", "IPOPT status"), ("start", "start"),
                                  ("h", "max height (m)", ".4f"), ("phi_kick", "pitch at the strike (rad)", ".3f"),
                                  ("y_kick", "y at the strike (m)", ".4f"), ("theta_dot_kick", "theta_dot before (rad/s)", ".2f"),
                                  ("peak_effort", "peak motor effort (N m)", ".0f"),
                                  ("work_motor", "motor impulse work (J)", ".0f"), ("iterations", "iterations", "d"),
                                  ("time", "time (s)", ".1f")]))
    U.write_csv(out / "geometry.csv", allrows)
    _figure(panels, out / "geometry.png", knots)
    rec.add(f"Figure: {U.rel(out / 'geometry.png')}.")
    rec.write()
    return 0


def _figure(panels, path, knots):
    plt = U.mpl()
    n = len(panels)
    cols = 2
    rows = (n + 1) // 2
    fig, axes = plt.subplots(rows, cols, figsize=(10, 3.6 * rows), squeeze=False)
    for ax, (name, label, default, rs) in zip(axes.flat, panels):
        ok = [(r["value"], r["h"]) for r in rs if r["h"] is not None]
        if ok:
            ax.plot(*zip(*ok), "o-", label=f"max height ({knots} knots/phase)")
        for r in rs:
            if r["h"] is None:
                ax.axvline(r["value"], color="r", ls=":", lw=0.8)
        ax.axvline(default, color="grey", lw=0.8, ls="--", label="Table 1 value")
        ax.set_xlabel(label)
        ax.set_ylabel("max board CoM height (m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle("Maximum jump height (theta_ddot_max = 25 rad/s^2) against the model's arguments"
                 " (red dotted: not solved)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
