"""Co-design: the board's geometry as decision variables of the one NLP, against the sweeps.

``schedules/ollie_max.yaml`` (maximum middle-knot height, theta_ddot_max = 25 rad/s^2,
40 knots per phase) with a ``design:`` section appended: xacro arguments of the
skateboard (wheelbase ``L``, tail length ``w``, pole length ``H``) become decision
variables with bounds, their effect on the model exact (ollie_mb/design.py).

1. ``w`` free in [0.10, 0.25] m (L = 0.5): the optimum against the sweep's best, and
   ``ollie_max.yaml`` re-solved with that ``w`` fixed (same height to 1 mm?).
2. ``L`` free in [0.35, 0.60] m: the optimum sits on the bound (the sweep is monotone).
3. ``L, w`` free with the deck's total length ``L + 2 w`` at most Table 1's 0.82 m.
4. ``L, w, H`` free (H in [0.6, 1.1] m) with the same deck bound: the gain over Table 1.

Each design schedule is written beside its result (``results/codesign/<case>.yaml``);
every solve writes its folder with ``model.urdf`` (the optimal model).  Writes
``results/codesign/report.md``.

    python experiments/codesign.py            # 40 knots per phase
    python experiments/codesign.py --quick    # 15 knots per phase
"""

from __future__ import annotations

import argparse
import time

import exputil as U

BASE = U.SCHEDULES / "ollie_max.yaml"
SWEEP_BEST_W = (0.16, 0.4970)  # experiments/README.md section 5 (40 knots): best of w = 0.10, 0.13, ..., 0.22
TABLE1 = {"L": 0.5, "w": 0.16, "H": 0.85}

CASES = [
    ("w", "  w: {bounds: [0.10, 0.25], start: 0.16}\n", ""),
    ("L", "  L: {bounds: [0.35, 0.60], start: 0.5}\n", ""),
    ("Lw_deck", "  L: {bounds: [0.35, 0.60], start: 0.5}\n  w: {bounds: [0.10, 0.25], start: 0.16}\n",
     "design_constraints:\n  - {expr: 'L + 2*w', max: 0.82}\n"),
    ("LwH_deck", "  L: {bounds: [0.35, 0.60], start: 0.5}\n  w: {bounds: [0.10, 0.25], start: 0.16}\n"
     "  H: {bounds: [0.6, 1.1], start: 0.85}\n", "design_constraints:\n  - {expr: 'L + 2*w', max: 0.82}\n"),
]


def write_schedule(folder, name, design, extra):
    text = BASE.read_text().replace("name: ollie_max", f"name: codesign_{name}", 1)
    path = folder / f"{name}.yaml"
    body = text + "\ndesign:\n" + design + extra
    if not path.exists() or path.read_text() != body:
        path.write_text(body)
    return path


def solve(rec, schedule, overrides, folder):
    t0 = time.perf_counter()
    tr = U.solve_folder(schedule, overrides, folder)
    if not tr.info.get("reused"):
        write_model(tr, schedule, overrides, folder)
    return tr, time.perf_counter() - t0


def write_model(tr, schedule, overrides, folder):
    """The optimal model's URDF beside the solution (as ``ollie-mb solve`` writes it)."""
    from ollie_mb.cli import optimal_design_schedule
    from ollie_mb.schedule import load_schedule

    vals = (tr.info.get("design") or {}).get("values")
    if vals:
        sch = optimal_design_schedule(load_schedule(schedule, overrides), tr)
        (folder / "model.urdf").write_text(sch.model.urdf)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="15 knots per phase")
    args = ap.parse_args(argv)
    rec = U.Record("codesign", args.quick, argv)
    out = rec.dir
    knots = 15 if args.quick else 40
    over = {"knots": knots}
    rows = []
    base, t_base = solve(rec, BASE, over, out / f"table1_knots={knots}")
    h_table1 = base.info["apex"]
    rows.append({"case": "Table 1 (no design)", "h": h_table1, "design": "L=0.5, w=0.16, H=0.85",
                 "iterations": base.info["iterations"], "time": t_base, "status": base.info["status"]})
    results = {}
    for name, design, extra in CASES:
        sched = write_schedule(out, name, design, extra)
        tr, t = solve(rec, sched, over, out / f"{name}_knots={knots}")
        results[name] = tr
        d = tr.info.get("design") or {}
        vals = d.get("values", {})
        bounds = d.get("at_bound", {})
        rows.append({"case": f"{name} free", "status": tr.info["status"], "h": tr.info.get("apex") if tr.success else None,
                     "design": ", ".join(f"{k}={v:.4f}" + (f" ({bounds[k]} bound)" if k in bounds else "") for k, v in vals.items()),
                     "gain": (tr.info["apex"] - h_table1) if tr.success else None,
                     "iterations": tr.info["iterations"], "time": t,
                     "deck": (vals.get("L", 0.5) + 2 * vals.get("w", 0.16)) if vals else None})
    rec.add(f"### Co-design optima ({knots} knots per phase, theta_ddot_max = 25 rad/s^2; "
            f"schedules: {U.rel(out)}/<case>.yaml = ollie_max.yaml + design section)")
    rec.add(U.md_table(rows, [("case", "design variables"), ("status", "IPOPT status"), ("design", "optimal design (m)"),
                              ("deck", "deck L + 2w (m)", ".4f"), ("h", "max height (m)", ".4f"),
                              ("gain", "gain over Table 1 (m)", "+.4f"), ("iterations", "iterations", "d"),
                              ("time", "time incl. build (s)", ".1f")]))

    # w: against the sweep, and re-solved with w fixed at the optimum
    tw = results["w"]
    if tw.success:
        w_opt = tw.info["design"]["values"]["w"]
        fixed, t_fixed = solve(rec, BASE, {**over, "w": w_opt}, out / f"w_fixed_knots={knots}")
        rec.add(
            f"**w free**: w* = {w_opt:.4f} m, height {tw.info['apex']:.4f} m; the sweep's best "
            f"(w = 0.10, 0.13, ..., 0.22 m, 40 knots) is w = {SWEEP_BEST_W[0]} m at {SWEEP_BEST_W[1]:.4f} m.  "
            f"ollie_max.yaml re-solved with w = {w_opt:.6f} fixed (`ollie-mb solve --schedule "
            f"experiments/schedules/ollie_max.yaml --set knots={knots} --set w={w_opt:.6f}`, from the default guess): "
            f"{fixed.info['status']}, height {fixed.info['apex']:.4f} m "
            f"(difference {1e3 * (fixed.info['apex'] - tw.info['apex']):+.3f} mm, objective "
            f"{fixed.info['objective']:.8f} against {tw.info['objective']:.8f}), {fixed.info['iterations']} iterations.")
    tl = results["L"]
    if tl.success:
        rec.add(f"**L free**: L* = {tl.info['design']['values']['L']:.4f} m "
                f"({tl.info['design'].get('at_bound', {}).get('L', 'interior')} bound of [0.35, 0.60]), height "
                f"{tl.info['apex']:.4f} m; the sweep's L = 0.60 m gives 0.5680 m (monotone in L).")
    U.write_csv(out / "codesign.csv", rows)
    rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
