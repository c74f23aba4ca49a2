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
5. The objective maximised is the height minus a small effort term (weight 1e-4, as in
   ollie_max.yaml), so the co-design's w maximises that, not the height alone: the
   fixed-w solves at the sweep's w give both figures; then the same with the effort
   weight at 1e-6 (objective ~ height).
6. ``H`` free in [0.6, 1.1] m for the minimum peak motor torque at the paper's 0.3 m
   (ollie.yaml with the objective ``peak_torque`` + 1e-6 effort), against fixed H.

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
    from ollie_mb.solve.summary import optimal_design_schedule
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
                 "iterations": base.info["iterations"], "time": t_base, "status": base.info["status"],
                 "verify": U.verdict(out / f"table1_knots={knots}")})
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
                     "deck": (vals.get("L", 0.5) + 2 * vals.get("w", 0.16)) if vals else None,
                     "verify": U.verdict(out / f"{name}_knots={knots}")})
    rec.add(f"### Co-design optima ({knots} knots per phase, theta_ddot_max = 25 rad/s^2; "
            f"schedules: {U.rel(out)}/<case>.yaml = ollie_max.yaml + design section)")
    rec.add(U.md_table(rows, [("case", "design variables"), ("status", "IPOPT status"), ("design", "optimal design (m)"),
                              ("deck", "deck L + 2w (m)", ".4f"), ("h", "max height (m)", ".4f"),
                              ("gain", "gain over Table 1 (m)", "+.4f"), ("iterations", "iterations", "d"),
                              ("time", "time incl. build (s)", ".1f"), ("verify", "verify")]))

    # w: against the sweep, and re-solved with w fixed at the optimum
    for weight in (1e-4, 1e-6):
        tag = "" if weight == 1e-4 else "_e6"
        o = {**over, "effort_weight": weight}
        if weight == 1e-4:
            tw = results["w"]
        else:
            tw, _ = solve(rec, write_schedule(out, "w", CASES[0][1], ""), o, out / f"w{tag}_knots={knots}")
        if not tw.success:
            rec.add(f"w free (effort weight {weight:g}): {tw.info['status']}")
            continue
        w_opt = tw.info["design"]["values"]["w"]
        wrows = [{"w": f"{w_opt:.4f} (co-design)", "h": tw.info["apex"], "obj": tw.info["objective"],
                  "iterations": tw.info["iterations"], "status": tw.info["status"],
                  "starts": ", ".join(f"{k} {v['objective']:.6f}" for k, v in tw.info.get("codesign_starts", {}).items()
                                      if k in ("direct", "fixed_first")),
                  "verify": U.verdict(out / (f"w{tag}_knots={knots}" if weight != 1e-4 else f"w_knots={knots}"))}]
        for w in (0.13, 0.16, 0.19, round(w_opt, 6)):
            fx, _ = solve(rec, BASE, {**o, "w": w}, out / f"w{tag}_fixed_{w:g}_knots={knots}")
            wrows.append({"w": f"{w:g} (fixed)", "h": fx.info.get("apex") if fx.success else None,
                          "obj": fx.info["objective"], "iterations": fx.info["iterations"], "status": fx.info["status"],
                          "verify": U.verdict(out / f"w{tag}_fixed_{w:g}_knots={knots}")})
        rec.add(f"### w free in [0.10, 0.25] m against w fixed (effort weight {weight:g}; {knots} knots; fixed: "
                f"`ollie-mb solve --schedule experiments/schedules/ollie_max.yaml --set knots={knots} "
                f"--set effort_weight={weight:g} --set w=W`, from the default guess)")
        rec.add(U.md_table(wrows, [("w", "w (m)"), ("status", "IPOPT status"), ("h", "max height (m)", ".4f"),
                                   ("obj", "objective", ".6f"), ("iterations", "iterations", "d"),
                                   ("starts", "co-design starts: objective"), ("verify", "verify")]))
        last = wrows[-1]
        if last["h"] is not None:
            rec.add(f"Re-solved with w = {w_opt:.6f} fixed: height {last['h']:.4f} m against {tw.info['apex']:.4f} m "
                    f"(difference {1e3 * (last['h'] - tw.info['apex']):+.3f} mm), objective {last['obj']:.8f} against "
                    f"{tw.info['objective']:.8f}.")
    tl = results["L"]
    if tl.success:
        rec.add(f"**L free**: L* = {tl.info['design']['values']['L']:.4f} m "
                f"({tl.info['design'].get('at_bound', {}).get('L', 'interior')} bound of [0.35, 0.60]), height "
                f"{tl.info['apex']:.4f} m; the sweep's L = 0.60 m gives 0.5680 m (monotone in L).")

    # H for the minimum peak torque at 0.3 m
    text = (U.SCHEDULES / "ollie.yaml").read_text()
    old = "  - term: effort\n    weight: 1.0\n"
    if old in text:
        text = text.replace("name: ollie", "name: peak_torque_H", 1).replace(
            old, "  - term: peak_torque\n    weight: 1.0\n  - term: effort\n    weight: 1.0e-6\n")
        fixed_path = out / "peak_torque.yaml"
        cd_path = out / "peak_torque_H.yaml"
        for path, body in ((fixed_path, text), (cd_path, text + "\ndesign:\n  H: {bounds: [0.6, 1.1], start: 0.85}\n")):
            if not path.exists() or path.read_text() != body:
                path.write_text(body)
        over_h = {**over, "time_weight": 0.0}  # the paper's objective, as when this study was made (before the time term)
        th, _ = solve(rec, cd_path, over_h, out / f"H_peak_knots={knots}")
        hrows = []
        if th.success:
            h_opt = th.info["design"]["values"]["H"]
            hrows.append({"H": f"{h_opt:.4f} (co-design)", "peak": th.info["peak_effort"]["theta"], "obj": th.info["objective"],
                          "iterations": th.info["iterations"], "status": th.info["status"],
                          "verify": U.verdict(out / f"H_peak_knots={knots}")})
            for H in (0.6, 0.85, 1.1, round(h_opt, 6)):
                fx, _ = solve(rec, fixed_path, {**over_h, "H": H}, out / f"H_fixed_{H:g}_knots={knots}")
                hrows.append({"H": f"{H:g} (fixed)", "peak": fx.info["peak_effort"]["theta"] if fx.success else None,
                              "obj": fx.info["objective"], "iterations": fx.info["iterations"], "status": fx.info["status"],
                              "verify": U.verdict(out / f"H_fixed_{H:g}_knots={knots}")})
        else:
            hrows.append({"H": "co-design", "status": th.info["status"]})
        rec.add(f"### Pole length H for the minimum peak motor torque at 0.3 m ({knots} knots; ollie.yaml with "
                f"objective peak_torque + 1e-6 effort, `--set time_weight=0`: {U.rel(cd_path)})")
        rec.add(U.md_table(hrows, [("H", "H (m)"), ("status", "IPOPT status"), ("peak", "peak motor torque (N m)", ".2f"),
                                   ("obj", "objective", ".6f"), ("iterations", "iterations", "d"), ("verify", "verify")]))
    U.write_csv(out / "codesign.csv", rows)
    rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
