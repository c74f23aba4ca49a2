"""Accuracy study: how close the transcription's trajectories are to the model's real motion.

For the default ollie at jump heights 0.3 and 0.5 m, total knots 50 to 1000 (knots
per phase = total / 5), and each integration rule (euler, trapezoidal, hermite_simpson), solve
(warm-starting each finer solve from the previous coarser one of the same height
and rule), then re-simulate with :mod:`ollie_mb.verify`'s independent dynamics
(SciPy DOP853 + numeric Pinocchio; no optimizer) the phase holding the apex knot
(the middle knot, ``report.apex``) from its first written knot, and record:

- ``apex_err_mm``: re-simulated minus written board CoM height y at the apex knot;
- ``td_pos_err_mm`` / ``td_ang_err_mrad`` / ``td_vel_err``: the state error at the
  end of the flight phase (the touchdown), the largest length (mm), angle (mrad) and
  velocity (mm/s or mrad/s) error;
- ``force_err_rel``: the largest difference between a written contact force and the
  one the written knot state needs, over the weight (the knot forces' consistency);
- solve time, iterations, status.

Writes ``experiments/results/accuracy/accuracy[_quick].csv`` and ``.png`` (log-log:
error against knots and against solve time), prints each rule's observed order
(slope of log error against log knots) and which rule reaches 1 mm apex error at
the lowest solve time.

    python experiments/accuracy.py            # the full study (long: up to 1000 knots)
    python experiments/accuracy.py --quick    # 0.3 m only, 50 / 100 / 200 knots
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from ollie_mb.model import total_weight
from ollie_mb.schedule import load_schedule, resolve_knot
from ollie_mb.solve.solver import Solver
from ollie_mb.verify.checks import _force_at
from ollie_mb.numeric import joint_units
from ollie_mb.verify.simulate import resimulate

RESULTS = Path(__file__).resolve().parent / "results" / "accuracy"
HEIGHTS = (0.3, 0.5)
TOTAL_KNOTS = (50, 100, 200, 500, 1000)
RULES = ("euler", "trapezoidal", "hermite_simpson")
TARGET_MM = 1.0
FIELDS = ["rule", "jump_height", "total_knots", "knots_per_phase", "success", "status", "iterations", "solve_time_s",
          "chain_time_s", "build_time_s", "total_time_s", "warm_start", "objective", "apex", "apex_err_mm", "td_pos_err_mm",
          "td_ang_err_mrad", "td_vel_err", "force_err_rel", "flight_step_s"]


def measure(traj, sch) -> dict:
    """Re-simulation errors of one solved trajectory."""
    spec, model = sch.spec, sch.model
    names = list(model.joint_names)
    k_apex = resolve_knot(spec, spec.report["apex"].at) if "apex" in spec.report else sch.total_knots // 2
    phase = traj.phase[k_apex]
    R = resimulate(traj, sch, shadow=False, only=[phase, "flight"], one_step=False)
    iy = names.index("y")
    apex_err = (R["q"][k_apex, iy] - R["q_written"][k_apex, iy]) * 1000
    sl = traj.phase_slice("flight")
    k_td = sl.stop - 1
    units = joint_units(model.pinocchio)
    dq = (R["q"][k_td] - R["q_written"][k_td]) * 1000
    dv = (R["v"][k_td] - R["v_written"][k_td]) * 1000
    lin = [i for i, u in enumerate(units) if u == "mm"]
    ang = [i for i, u in enumerate(units) if u != "mm"]
    # knot-force consistency: written force against the force the written state needs
    dyn = R["dyn"]
    W = total_weight(model)
    ferr = 0.0
    for ph in spec.phases:
        if not ph.contacts:
            continue
        s = traj.phase_slice(ph.name)
        for k in range(s.start, s.stop):
            for c in ph.contacts:
                need = _force_at(dyn, R["q_written"][k], R["v_written"][k], R["a_written"][k, R["controlled"]], list(ph.contacts), c)
                if math.isfinite(need):
                    ferr = max(ferr, abs(need - float(traj.forces[c][k])) / W)
    return {
        "apex": float(R["q_written"][k_apex, iy]),
        "apex_err_mm": float(abs(apex_err)),
        "td_pos_err_mm": float(np.max(np.abs(dq[lin]))) if lin else 0.0,
        "td_ang_err_mrad": float(np.max(np.abs(dq[ang]))) if ang else 0.0,
        "td_vel_err": float(np.max(np.abs(dv))),
        "force_err_rel": ferr,
        "flight_step_s": float(traj.t[sl.start + 1] - traj.t[sl.start]),
    }


def run_chain(rule: str, height: float, totals, log, done=None, seeds=None, cold=False) -> list[dict]:
    """Solve one warm-start chain (coarse to fine) for one rule and height.

    Each solve starts from the previous successful (coarser) one of the chain, else from
    ``seeds[total]`` (the same knots solved at an earlier height: continuation in the jump
    height); when that fails the other start and then the default guess are tried, and
    the solve time counts every attempt.  ``done(rows)`` is called after every solve;
    successful trajectories are stored back into ``seeds``.  ``cold``: every solve starts
    from the schedule's default guess (no chain, no continuation).
    """
    rows, prev, chain = [], None, 0.0
    seeds = {} if seeds is None else seeds
    for total in totals:
        n = total // 5
        sch = load_schedule(None, {"knots": n, "jump_height": height, "rule": rule})
        solver = Solver.create(sch)
        starts = ([] if cold else [w for w in (prev, seeds.get(total)) if w is not None]) + [None]
        spent, tries = 0.0, []
        for w in starts:
            traj = solver.run(warm=w) if w is not None else solver.run()
            spent += traj.info["solve_time_s"]
            tries.append("coarser" if w is prev and w is not None else ("lower height" if w is not None else "default guess"))
            if traj.success:
                break
        info = traj.info
        info["solve_time_s"] = spent
        chain += spent
        row = {"rule": rule, "jump_height": height, "total_knots": 5 * n, "knots_per_phase": n,
               "success": bool(info["success"]), "status": info["status"], "iterations": info["iterations"],
               "solve_time_s": spent, "chain_time_s": chain, "build_time_s": info["build_time_s"],
               "total_time_s": spent + info["build_time_s"],
               "warm_start": "+".join(tries), "objective": info["objective"]}
        t0 = time.perf_counter()
        try:
            row.update(measure(traj, sch))
        except Exception as exc:  # noqa: BLE001 - a failed measurement is a result of the study
            log(f"  measurement failed: {exc}")
        row["verify_time_s"] = time.perf_counter() - t0
        rows.append(row)
        log(f"{rule:<12} h={height:.2f} knots={5 * n:>5}  {'ok ' if row['success'] else 'FAIL'} {info['status']:<28} "
            f"solve {spent:7.2f} s ({info['iterations']:>4} it; from {row['warm_start']})  "
            f"apex err {row.get('apex_err_mm', float('nan')):.3g} mm  "
            f"touchdown {row.get('td_pos_err_mm', float('nan')):.3g} mm / {row.get('td_ang_err_mrad', float('nan')):.3g} mrad  "
            f"knot forces off by {100 * row.get('force_err_rel', float('nan')):.3g}% W")
        if traj.success:
            prev = traj
            seeds[total] = traj
        if done is not None:
            done(rows)
    return rows


def slope(x, y) -> float:
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def summarize(rows, log) -> None:
    log("")
    log("observed order (error ~ knots^-p; fit over successful solves):")
    for rule in RULES:
        if not any(r["rule"] == rule for r in rows):
            continue
        for h in sorted({r["jump_height"] for r in rows}):
            sel = [r for r in rows if r["rule"] == rule and r["jump_height"] == h and r["success"] and "apex_err_mm" in r]
            if len(sel) < 2:
                log(f"  {rule:<12} h={h:.2f}: too few successful solves")
                continue
            k = [r["total_knots"] for r in sel]
            pa = -slope(k, [r["apex_err_mm"] for r in sel])
            pt = -slope(k, [r["td_pos_err_mm"] for r in sel])
            pq = -slope(k, [r["td_ang_err_mrad"] for r in sel])
            pf = -slope(k, [r["force_err_rel"] for r in sel])
            log(f"  {rule:<12} h={h:.2f}: apex p = {pa:.2f}, touchdown position p = {pt:.2f}, angle p = {pq:.2f}; "
                f"knot-force error p = {pf:.2f}")
    log("")
    log(f"lowest total time (NLP build + solve) reaching {TARGET_MM:g} mm apex error:")
    for h in sorted({r["jump_height"] for r in rows}):
        best = {}
        for rule in RULES:
            sel = [r for r in rows if r["rule"] == rule and r["jump_height"] == h and r["success"]
                   and r.get("apex_err_mm", np.inf) <= TARGET_MM]
            if sel:
                b = min(sel, key=_total)
                best[rule] = b
                log(f"  h={h:.2f} {rule:<16}: {_total(b):.2f} s at {b['total_knots']} knots (build {b['build_time_s']:.2f} s "
                    f"+ solve {b['solve_time_s']:.2f} s, {b['iterations']} it; apex error {b['apex_err_mm']:.3g} mm; "
                    f"warm-start chain {b['chain_time_s']:.2f} s)")
            elif any(r["rule"] == rule and r["jump_height"] == h for r in rows):
                log(f"  h={h:.2f} {rule:<16}: never reaches {TARGET_MM:g} mm in this study")
        if best:
            w = min(best.values(), key=_total)
            log(f"  h={h:.2f}: {w['rule']} reaches {TARGET_MM:g} mm apex error at the lowest total time")


def _total(r) -> float:
    """Build + solve time (s) of one row (older CSVs have no build + solve column)."""
    return float(r.get("total_time_s", r["solve_time_s"] + r.get("build_time_s", 0.0)))


def plot(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    styles = {"euler": "o-", "trapezoidal": "s-", "hermite_simpson": "^-"}
    colors = {0.3: "tab:blue", 0.5: "tab:red"}
    for rule in RULES:
        for h in sorted({r["jump_height"] for r in rows}):
            sel = [r for r in rows if r["rule"] == rule and r["jump_height"] == h and "apex_err_mm" in r]
            if not sel:
                continue
            ok = [r for r in sel if r["success"]]
            lab = f"{rule}, {h:g} m"
            c = colors.get(h, None)
            for ax, key in ((axes[0, 0], "apex_err_mm"), (axes[1, 0], "td_pos_err_mm")):
                ax.loglog([r["total_knots"] for r in ok], [max(r[key], 1e-12) for r in ok], styles[rule], color=c, label=lab)
                bad = [r for r in sel if not r["success"]]
                if bad:
                    ax.loglog([r["total_knots"] for r in bad], [max(r[key], 1e-12) for r in bad], "x", color=c, ms=10)
            for ax, key in ((axes[0, 1], "apex_err_mm"), (axes[1, 1], "td_pos_err_mm")):
                ax.loglog([r["solve_time_s"] for r in ok], [max(r[key], 1e-12) for r in ok], styles[rule], color=c, label=lab)
    # reference slopes
    ks = np.array([50, 1000], float)
    for ax in (axes[0, 0], axes[1, 0]):
        ylo, yhi = ax.get_ylim()
        y0 = math.sqrt(ylo * yhi) if ylo > 0 else 1.0
        ax.loglog(ks, y0 * (ks / ks[0]) ** -1, "k:", lw=1, label="order 1")
        ax.loglog(ks, y0 * (ks / ks[0]) ** -2, "k--", lw=1, label="order 2")
        ax.loglog(ks, y0 * (ks / ks[0]) ** -4, "k-.", lw=1, label="order 4")
    for ax in axes.ravel():
        ax.axhline(TARGET_MM, color="grey", lw=0.8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0, 0].set(xlabel="total knots", ylabel="apex height error (mm)", title="apex: re-simulated minus written y")
    axes[0, 1].set(xlabel="solve time (s)", ylabel="apex height error (mm)", title="apex error against solve time")
    axes[1, 0].set(xlabel="total knots", ylabel="touchdown position error (mm)", title="end of flight: largest length error")
    axes[1, 1].set(xlabel="solve time (s)", ylabel="touchdown position error (mm)", title="touchdown error against solve time")
    fig.suptitle("ollie-mb accuracy: independent re-simulation of the flight phase (x: solver failed)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="jump height 0.3 m only, 50 / 100 / 200 total knots")
    ap.add_argument("--out", default=str(RESULTS), help=f"output folder (default {RESULTS})")
    ap.add_argument("--heights", type=float, nargs="+", metavar="M", help=f"jump heights (default {' '.join(map(str, HEIGHTS))})")
    ap.add_argument("--knots", type=int, nargs="+", metavar="N", help=f"total knots, multiples of 5 (default {' '.join(map(str, TOTAL_KNOTS))})")
    ap.add_argument("--rules", nargs="+", choices=RULES, help="integration rules (default all)")
    ap.add_argument("--cold", action="store_true", help="every solve from the default guess (no warm-start chain)")
    ap.add_argument("--stem", help="output file name stem (default accuracy, or accuracy_quick with --quick)")
    ap.add_argument("--from-csv", nargs="+", metavar="CSV", help="do not solve: summarize and plot these CSV files of earlier runs")
    args = ap.parse_args(argv)
    heights = tuple(args.heights) if args.heights else ((0.3,) if args.quick else HEIGHTS)
    totals = tuple(args.knots) if args.knots else ((50, 100, 200) if args.quick else TOTAL_KNOTS)
    rules = tuple(args.rules) if args.rules else RULES
    if any(t % 5 for t in totals):
        ap.error("--knots: each total must be a multiple of 5 (five phases)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = args.stem or ("accuracy_quick" if args.quick else "accuracy")
    lines = []

    def log(text=""):
        print(text, flush=True)
        lines.append(text)

    t0 = time.perf_counter()
    rows = []
    if args.from_csv:
        for path in args.from_csv:
            rows += _read_csv(Path(path))
        _write_csv(rows, out / f"{stem}.csv")
    else:
        seeds = {rule: {} for rule in rules}
        for h in heights:
            for rule in rules:
                # keep what is done if the study is stopped
                rows += run_chain(rule, h, totals, log, done=lambda part: _write_csv(rows + part, out / f"{stem}.csv"),
                                  seeds=seeds[rule], cold=args.cold)
                _write_csv(rows, out / f"{stem}.csv")
    summarize(rows, log)
    plot(rows, out / f"{stem}.png")
    log("")
    log(f"wrote {out / (stem + '.csv')} and {out / (stem + '.png')} ({time.perf_counter() - t0:.0f} s)")
    (out / f"{stem}.log").write_text("\n".join(lines) + "\n")
    return 0


def _read_csv(path: Path) -> list[dict]:
    out = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            row = {}
            for k, v in r.items():
                if v in ("", None):
                    continue
                if k in ("rule", "status"):
                    row[k] = v
                elif k == "warm_start":
                    row[k] = v
                elif k == "success":
                    row[k] = v == "True"
                elif k in ("total_knots", "knots_per_phase", "iterations"):
                    row[k] = int(float(v))
                else:
                    row[k] = float(v)
            out.append(row)
    return out


def _write_csv(rows, path: Path) -> None:
    fields = FIELDS + ["verify_time_s"]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


if __name__ == "__main__":
    sys.exit(main())
