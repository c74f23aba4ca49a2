"""Newton's impact law against the paper's guard at the tail strike.

For the heights of the paper's figures, solves the default schedule with
``impact_law=guard`` (``phi_dot+ = -e phi_dot-``, every other velocity unchanged)
two ways:

- a sweep of its own (``ollie-mb sweep ... --set impact_law=guard``: cold seed,
  then each height warm-started from its neighbour, cold when that fails);
- each height warm-started from the Newton solution of the same height
  (``results/heights``, the paper's sweep; solved there first if missing).

For every solution (either law), from the written knots: the kinetic energy
before and after the strike, and the impulses the velocity jump needs,
``M(q) (v+ - v-) = J_tail^T P + S^T P_motor`` in least squares (``P`` at the tail,
``P_motor`` at the pole's motor), with the residual (0: an impulse at the tail and
the motor explain the jump; otherwise the jump needs forces that are not there)
and the horizontal-momentum change (0 for a vertical impulse).  ``P < 0`` means
the ground must pull the tail.

Writes ``results/impact_law/`` (``report.md``, ``impact_law.csv``,
``impact_law.png``, ``y_newton_vs_guard.png`` and the trajectory folders).

    python experiments/impact_law.py            # 100 knots per phase, ~10 min on 2 cores
    python experiments/impact_law.py --quick    # 20 knots per phase, ~1.5 min
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import exputil as U
from ollie_mb.sweep import folder_name, format_value, parse_values, run_sweep

OLLIE = U.SCHEDULES / "ollie.yaml"
MAX = U.SCHEDULES / "ollie_max.yaml"


def _from_newton(task):
    """(worker) the guard solve of one height warm-started from the Newton solution."""
    import exputil as U2

    warm = U2.read_folder(task["newton"])
    t0 = time.perf_counter()
    tr = U2.solve_folder(OLLIE, task["overrides"], Path(task["folder"]), warm=warm)
    return {"folder": task["folder"], "status": tr.info["status"], "success": tr.success,
            "iterations": tr.info["iterations"], "start": tr.info.get("start", "reused"),
            "time": tr.info.get("total_time_s", time.perf_counter() - t0), "why": tr.info.get("worst_constraint")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 knots per phase")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--values", default="0.25:0.55:0.05", help="jump heights (m)")
    ap.add_argument("--max-iter", type=int, default=None,
                    help="IPOPT iterations per guard attempt (default: the schedule's, 1000)")
    args = ap.parse_args(argv)
    rec = U.Record("impact_law", args.quick, argv)
    out = rec.dir
    heights = parse_values(args.values)
    # the paper's objective (no time term: the default schedule's time_weight is 10) and its `hold` at impacts
    base = {"time_weight": 0.0, **({"knots": 20} if args.quick else {})}
    solver = {"max_iter": args.max_iter} if args.max_iter else None

    newton = run_sweep(OLLIE, "jump_height", heights, base, jobs=args.jobs,
                       out=U.RESULTS / ("heights_quick" if args.quick else "heights"), log=print, progress=False)
    guard = run_sweep(OLLIE, "jump_height", heights, {**base, "impact_law": "guard"}, jobs=args.jobs,
                      out=out / "guard_sweep", log=print, progress=False, solver=solver)
    # the guard warm-started from Newton's solution of the same height
    tasks = []
    for r in newton.rows:
        if r.get("success"):
            tasks.append({"newton": r["folder"], "overrides": {**base, "impact_law": "guard", "jump_height": r["value"]},
                          "folder": str(out / "guard_from_newton" / folder_name("jump_height", r["value"])),
                          "value": r["value"]})
    from_newton = {}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for task, res in zip(tasks, pool.map(_from_newton, tasks)):
            from_newton[task["value"]] = res
            print(f"guard from Newton, jump_height={format_value(task['value'])}: {res['status']} "
                  f"({res['iterations']} it, {res['time']:.1f} s)", flush=True)

    rows = []
    for h, rn, rg in zip(heights, newton.rows, guard.rows):
        row = {"h": h, "newton_status": rn["status"], "guard_status": rg["status"], "guard_start": rg["start"],
               "guard_iter": rg.get("iterations"), "guard_time": rg.get("total_time_s"),
               "newton_verify": U.verdict(rn.get("folder")), "guard_verify": U.verdict(rg.get("folder"))}
        fn = from_newton.get(h)
        if fn:
            row.update(gn_status=fn["status"], gn_iter=fn["iterations"], gn_time=fn["time"], gn_start=fn["start"],
                       gn_verify=U.verdict(fn["folder"]))
        if rn.get("success"):
            a = U.impact_analysis(U.read_folder(rn["folder"]))
            row.update(n_ke_before=a["ke_before"], n_ke_after=a["ke_after"], n_lost=a["energy_lost"], n_P=a["impulse"],
                       n_Pm=a["motor_impulse"], n_res=a["residual"], n_wm=a["work_motor"], n_px=a["momentum_x_change"],
                       n_phidot_before=a["v_before"]["phi"], n_phidot_after=a["v_after"]["phi"])
        # the guard solution to analyse: the sweep's if it solved, else the one from Newton's
        folder = rg["folder"] if rg.get("success") else (fn["folder"] if fn and fn["success"] else None)
        row["guard_source"] = "sweep" if rg.get("success") else ("from Newton" if folder else "none solved")
        if folder:
            tr = U.read_folder(folder)
            a = U.impact_analysis(tr)
            row.update(g_ke_before=a["ke_before"], g_ke_after=a["ke_after"], g_lost=a["energy_lost"], g_P=a["impulse"],
                       g_Pm=a["motor_impulse"], g_res=a["residual"], g_px=a["momentum_x_change"],
                       g_phidot_before=a["v_before"]["phi"], g_phidot_after=a["v_after"]["phi"],
                       g_vz_before=a["vz_before"], g_vz_after=a["vz_after"], g_apex=tr.info["report"]["apex"],
                       g_folder=folder)
        rows.append(row)
    U.write_csv(out / "impact_law.csv", rows)

    rec.add(f"### Solving with each law ({'20' if args.quick else '100'} knots per phase)")
    rec.add(U.md_table(rows, [("h", "jump height (m)"), ("newton_status", "Newton"),
                              ("guard_status", "guard: own sweep"), ("guard_start", "start"), ("guard_iter", "iterations", "d"),
                              ("guard_time", "time (s)", ".1f"), ("gn_status", "guard: warm from Newton"),
                              ("gn_start", "start"), ("gn_iter", "iterations", "d"), ("gn_time", "time (s)", ".1f"),
                              ("newton_verify", "verify: Newton"), ("guard_verify", "verify: guard, own sweep"),
                              ("gn_verify", "verify: guard from Newton")]))
    rec.add("### The tail strike under Newton's law (impulse from the least-squares fit, equal to the solver's)")
    rec.add(U.md_table(rows, [("h", "jump height (m)"), ("n_phidot_before", "phi_dot before (rad/s)", ".3f"),
                              ("n_phidot_after", "phi_dot after (rad/s)", ".3f"), ("n_ke_before", "KE before (J)", ".1f"),
                              ("n_ke_after", "KE after (J)", ".1f"), ("n_lost", "KE lost (J)", ".1f"),
                              ("n_P", "tail impulse P (N s)", ".2f"), ("n_Pm", "motor impulse (N m s)", ".2f"),
                              ("n_wm", "motor impulse work (J)", ".1f"), ("n_res", "residual (N s)", ".1e"),
                              ("n_px", "change of x momentum (N s)", ".1e")]))
    rec.add("### The tail strike under the guard (the impulses its velocity jump would need, least squares)")
    rec.add(U.md_table(rows, [("h", "jump height (m)"), ("guard_source", "solution"), ("g_apex", "y(T/2) (m)", ".4f"),
                              ("g_phidot_before", "phi_dot before (rad/s)", ".3f"),
                              ("g_phidot_after", "phi_dot after (rad/s)", ".3f"),
                              ("g_vz_before", "tail vz before (m/s)", ".3f"), ("g_vz_after", "tail vz after (m/s)", ".3f"),
                              ("g_ke_before", "KE before (J)", ".1f"), ("g_ke_after", "KE after (J)", ".1f"),
                              ("g_lost", "KE lost (J)", ".1f"), ("g_P", "tail impulse P (N s)", ".2f"),
                              ("g_Pm", "motor impulse (N m s)", ".2f"), ("g_res", "residual (N s)", ".3g"),
                              ("g_px", "change of x momentum (N s)", ".2f")]))
    # the maximum height under each law (ollie_max.yaml), and the guard's boundary on a coarse grid
    grids = [20] if args.quick else [20, 100]
    best = []
    for law in ("newton", "guard"):
        trs = U.chain(MAX, {"impact_law": law}, grids, out / f"max_{law}")
        for tr in trs:
            best.append({"law": law, "knots": tr.info["knots"] // 5, "status": tr.info["status"], "start": tr.info.get("start", "reused"),
                         "h": tr.info["report"]["apex"], "success": tr.success, "violation": tr.info["max_violation"],
                         "iterations": tr.info["iterations"], "time": tr.info.get("total_time_s"),
                         "verify": U.verdict(out / f"max_{law}" / f"knots={tr.info['knots'] // 5}")})
    bnd = run_sweep(OLLIE, "jump_height", parse_values("0.26,0.27,0.28"), {"knots": 20, "impact_law": "guard", "time_weight": 0.0},
                    jobs=args.jobs, out=out / "guard_boundary_knots=20", log=print, progress=False, plot_joints=["y"])
    rec.add("### Maximum height under each law (`ollie_max.yaml --set impact_law=...`; each grid warm-started from the previous)")
    rec.add(U.md_table(best, [("law", "impact law"), ("knots", "knots per phase", "d"), ("status", "IPOPT status"),
                              ("start", "start"), ("success", "meets the schedule"), ("h", "max y(T/2) (m)", ".4f"),
                              ("violation", "max violation", ".1e"), ("iterations", "iterations", "d"),
                              ("time", "time (s)", ".1f"), ("verify", "verify")]))
    for r in bnd.rows:
        r["verify"] = U.verdict(r.get("folder"))
    rec.add("Guard, feasibility boundary on 20 knots per phase (`ollie-mb sweep --param jump_height --values 0.26,0.27,0.28 "
            "--set knots=20 --set impact_law=guard`):")
    rec.add(U.md_table(bnd.rows, [("value", "jump height (m)"), ("status", "IPOPT status"), ("start", "start"),
                                  ("iterations", "iterations", "d"), ("total_time_s", "time (s)", ".1f"),
                                  ("verify", "verify")]))
    _figures(rows, out)
    rec.add(f"Figures: {U.rel(out / 'impact_law.png')}, {U.rel(out / 'y_newton_vs_guard.png')}.")
    rec.write()
    return 0


def _figures(rows, out):
    plt = U.mpl()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    ax = axes[0]
    for key, lab, m in (("n_lost", "Newton", "o-"), ("g_lost", "guard", "s-")):
        pts = [(r["h"], r[key]) for r in rows if r.get(key) is not None]
        if pts:
            ax.plot(*zip(*pts), m, label=lab)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("requested jump height (m)")
    ax.set_ylabel("kinetic energy lost at the strike (J; < 0: gained)")
    ax.set_title("energy at the kick-off", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1]
    for key, lab, m in (("n_P", "Newton: tail impulse P", "o-"), ("g_P", "guard: tail impulse P (least squares)", "s-"),
                        ("g_res", "guard: residual of the fit", "^--"), ("g_px", "guard: change of x momentum", "v:")):
        pts = [(r["h"], r[key]) for r in rows if r.get(key) is not None]
        if pts:
            ax.plot(*zip(*pts), m, label=lab)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("requested jump height (m)")
    ax.set_ylabel("impulse (N s)")
    ax.set_title("impulses at the tail strike", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "impact_law.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for i, r in enumerate(rows):
        if r.get("g_folder") is None:
            continue
        g = U.read_folder(r["g_folder"])
        ax.plot(g.t, g.joint("y"), "--", color=f"C{i}", lw=1.2, label=f"{r['h']:g} m, guard")
        n_folder = U.RESULTS / ("heights_quick" if "quick" in str(out) else "heights") / folder_name("jump_height", r["h"])
        if (n_folder / "solution.json").exists():
            n = U.read_folder(n_folder)
            if n.success:
                ax.plot(n.t, n.joint("y"), "-", color=f"C{i}", lw=1.2, label=f"{r['h']:g} m, Newton")
    # the maxima of ollie_max.yaml under each law (finest grid solved)
    for law, style in (("newton", "-"), ("guard", "--")):
        grids = sorted((out / f"max_{law}").glob("knots=*"), key=lambda p: int(p.name.split("=")[1]))
        if grids and (grids[-1] / "solution.json").exists():
            m = U.read_folder(grids[-1])
            if m.success:
                ax.plot(m.t, m.joint("y"), style, color="k", lw=1.4,
                        label=f"maximum, {law}: y(T/2) = {m.info['report']['apex']:.3f} m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("y (m)")
    ax.set_title("board CoM height: Newton's law (solid) and the guard (dashed)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "y_newton_vs_guard.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
