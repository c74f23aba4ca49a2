"""Co-design under a motor (issue 14 item 4): the optimal (L, w) for maximum height with a torque-limited pole.

``schedules/ollie_motor.yaml`` (maximum middle-knot height; the pole's effort limited by a
DC motor's torque-speed line, stall 300 N m, no-load 10 rad/s; at every impact the pole
motor holds theta_dot with its impulse bounded by the line at the held speed x
``impact_duration``: never an unbounded impulse) with a ``design:`` section appended, as
``codesign.py`` does for ``ollie_max.yaml``: the wheelbase ``L`` in [0.35, 0.60] m and the
tail length ``w`` in [0.10, 0.25] m free, the deck ``L + 2 w <= 0.82`` m (Table 1's).

For each impact duration (0.01 s, the schedule's default, and 0.05 s):

1. the co-design solve (``results/codesign_motor/Lw_deck.yaml``);
2. fixed designs along the deck bound L + 2 w = 0.82 m (L = 0.50, 0.55, 0.60; a small sweep);
3. the co-design's optimal design fixed and solved again from the default guess (and, if that
   does not converge, warm-started from the co-design's motion).

With ``--effort-weights 1e-4,1e-6`` the second weight (objective ~ height) is solved only for the
impact durations whose co-design solved at the first.

Writes ``results/codesign_motor/report.md``.

    python experiments/codesign_motor.py               # 20 knots per phase
    python experiments/codesign_motor.py --knots 40 --durations 0.05 --effort-weights 1e-6 --name codesign_motor_k40
"""

from __future__ import annotations

import argparse
import time

import exputil as U

BASE = U.SCHEDULES / "ollie_motor.yaml"
DESIGN = ("design:\n  L: {bounds: [0.35, 0.60], start: 0.5}\n  w: {bounds: [0.10, 0.25], start: 0.16}\n"
          "design_constraints:\n  - {expr: 'L + 2*w', max: 0.82}\n")
DECK_LINE = [(0.50, 0.16), (0.55, 0.135), (0.60, 0.11)]


def write_schedule(folder):
    text = BASE.read_text().replace("name: ollie_motor", "name: codesign_motor_Lw_deck", 1)
    path = folder / "Lw_deck.yaml"
    body = text + "\n" + DESIGN
    if not path.exists() or path.read_text() != body:
        path.write_text(body)
    return path


def row(label, tr, t):
    d = tr.info.get("design") or {}
    vals = d.get("values", {})
    bounds = d.get("at_bound", {})
    return {"case": label, "status": tr.info["status"],
            "design": ", ".join(f"{k}={v:.4f}" + (f" ({bounds[k]} bound)" if k in bounds else "") for k, v in vals.items())
            + (" (last iterate)" if vals and not tr.success else ""),
            "h": tr.info.get("apex") if tr.success else None,
            "true_peak": _true_peak(tr) if tr.success else None,
            "obj": tr.info.get("objective"), "iterations": tr.info.get("iterations"),
            # a reused folder: the time of the run that solved it (solve_folder records it in solution.json)
            "time": tr.info.get("total_time_s", t) if tr.info.get("reused") else t,
            "why": "" if tr.success else (f"max violation {tr.info.get('max_violation', float('nan')):.3g} at: "
                                          f"{tr.info.get('worst_constraint', '?')}")}


def _true_peak(tr):
    """The summary's true peak of the apex (solution.json ``peaks``, between knots); else the highest knot."""
    pk = ((tr.info.get("peaks") or {}).get("apex") or {}).get("peak")
    return float(pk) if pk is not None else float(tr.joint("y").max())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--knots", type=int, default=20, help="knots per phase (default 20)")
    ap.add_argument("--durations", default="0.01,0.05", help="impact durations (s) bounding the held impulse")
    ap.add_argument("--effort-weights", default="1e-4,1e-6",
                    help="effort weights (the schedule's 1e-4; 1e-6: objective ~ height); the second only where "
                         "the impact duration's co-design solved")
    ap.add_argument("--name", default="codesign_motor", help="results folder under experiments/results/")
    args = ap.parse_args(argv)
    rec = U.Record(args.name, False, argv)
    out = rec.dir
    sched = write_schedule(out)
    k = args.knots
    weights = [float(x) for x in args.effort_weights.split(",")]
    solved = set()
    for ew, dur in [(ew, float(x)) for ew in weights for x in args.durations.split(",")]:
        if ew != weights[0] and dur not in solved:
            continue
        over = {"knots": k, "pole_at_impact": "hold", "impact_duration": dur, "effort_weight": ew}
        tag = f"dur={dur:g}" + ("" if ew == 1e-4 else f"_ew={ew:g}")
        rows = []
        t0 = time.perf_counter()
        cd = U.solve_folder(sched, over, out / f"Lw_deck_{tag}_knots={k}")
        rows.append(row("L, w free (co-design)", cd, time.perf_counter() - t0))
        curves = []  # (trajectory, label) of the solved designs, for the figure
        if cd.success:
            v = cd.info["design"]["values"]
            curves.append((cd, f"co-design L={v['L']:.3f}, w={v['w']:.3f}"))
        for L, w in DECK_LINE:
            t0 = time.perf_counter()
            fx = U.solve_folder(BASE, {**over, "L": L, "w": w}, out / f"fixed_L={L:g}_w={w:g}_{tag}_knots={k}")
            rows.append(row(f"fixed L={L:g}, w={w:g}", fx, time.perf_counter() - t0))
            if fx.success:
                curves.append((fx, f"fixed L={L:g}, w={w:g}"))
        if cd.success:
            solved.add(dur)
            v = cd.info["design"]["values"]
            L, w = round(v["L"], 6), round(v["w"], 6)
            t0 = time.perf_counter()
            fx = U.solve_folder(BASE, {**over, "L": L, "w": w}, out / f"fixed_opt_{tag}_knots={k}")
            rows.append(row(f"fixed at the optimum L={L:.4f}, w={w:.4f}", fx, time.perf_counter() - t0))
            if not fx.success:  # the cold re-solve did not converge: start it from the co-design's motion
                t0 = time.perf_counter()
                fw = U.solve_folder(BASE, {**over, "L": L, "w": w}, out / f"fixed_opt_warm_{tag}_knots={k}", warm=cd)
                rows.append(row(f"fixed at the optimum, warm from the co-design", fw, time.perf_counter() - t0))
        rec.add(f"### Co-design under the motor, pole `hold` at every impact with its impulse bounded by "
                f"the torque-speed line x {dur:g} s (effort weight {ew:g}; {k} knots per phase; stall 300 N m, no-load 10 rad/s; "
                f"co-design schedule {U.rel(sched)}; fixed: `ollie-mb solve --schedule experiments/schedules/"
                f"ollie_motor.yaml --set knots={k} --set pole_at_impact=hold --set impact_duration={dur:g} --set effort_weight={ew:g} --set L=L --set w=W`, from the default guess)")
        rec.add(U.md_table(rows, [("case", "case"), ("status", "IPOPT status"), ("design", "optimal design (m)"),
                                  ("h", "max y(T/2) (m)", ".4f"), ("true_peak", "true peak of y (m)", ".4f"),
                                  ("obj", "objective", ".6f"), ("iterations", "iterations", "d"),
                                  ("time", "time incl. build (s)", ".1f"), ("why", "failure: largest violation")]))
        if curves:
            fig = out / f"y_{tag}_knots={k}.png"
            U.family_with_phases([c[0] for c in curves], [c[1] for c in curves], "y", "m", fig,
                                 f"board CoM height y(t) under the motor (hold within {dur:g} s x line, effort weight "
                                 f"{ew:g}, {k} knots; markers: phase changes)")
            rec.add(f"Figure: {U.rel(fig)}")
    rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
