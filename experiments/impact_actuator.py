"""The actuator at the impacts, the true apex and the timing: every result under a declared law.

Each study solves in this process (serially, each value warm-started from its
solved neighbour, cold when that fails) and writes under
``results/impact_actuator/``: one ``<study>.md`` and one ``<study>.csv``.  The
trajectory folders go to ``results/impact_actuator/runs/`` (not committed).

Studies (``--study NAME``, repeatable; default all, in this order):

- ``max_height``: the maximum board CoM height at the middle knot
  (``ollie_max.yaml``) against ``theta_ddot_max``, for the pole motor ``hold``
  (the paper's: theta_dot continuous through every impact, unbounded impulsive
  torque) and ``free`` (no impulsive torque).
- ``motor``: ``ollie_motor.yaml`` on a stall torque x no-load speed grid, for
  ``free`` and ``hold`` bounded by stall x ``impact_duration`` (0.01 s).
- ``energy``: ``ollie.yaml`` at several jump heights, ``hold`` and ``free``: the
  kinetic energy across the tail strike and each impact's actuator impulse and work.
- ``timing``: ``ollie.yaml`` at 0.3 m against the weight of the time term.

Every row reports the middle-knot height and the true peak (from the
trajectory's interpolant), the durations that sit on a bound, and the tail
strike's pole impulse (N m s) and work (J).

    python experiments/impact_actuator.py --knots 40                  # all studies
    python experiments/impact_actuator.py --study max_height --knots 40
"""

from __future__ import annotations

import argparse

import exputil as U

OUT = U.RESULTS / "impact_actuator"
MAX = U.SCHEDULES / "ollie_max.yaml"
MOTOR = U.SCHEDULES / "ollie_motor.yaml"
OLLIE = U.SCHEDULES / "ollie.yaml"


def _row(tr, **extra) -> dict:
    i = tr.info
    r = dict(extra)
    r.update(status=i["status"], success=tr.success, iterations=i["iterations"], start=i.get("start"),
             time_s=i.get("total_time_s"))
    if not tr.success:
        return r
    pk = (i.get("peaks") or {}).get("apex", {})
    r.update(apex=pk.get("value_at_knot"), true_peak=pk.get("peak"), t_peak=pk.get("t_peak_s"),
             kickoff=(i.get("report") or {}).get("kickoff"), duration=i["duration_s"],
             on_bound=" ".join(f"{p['name']}:{p['at_bound']}" for p in i["phases"] if p.get("at_bound")) or "none")
    imps = [t for t in i["transitions"] if t.get("touchdown")]
    for t in imps:
        key = t["touchdown"]
        a = t["actuators"].get("theta", {})
        r[f"P_theta_{key}"] = a.get("impulse")
        r[f"W_theta_{key}"] = a.get("work_J")
        r[f"law_{key}"] = a.get("law")
        if key == "tail":
            r["K_before"], r["K_after"] = t["kinetic_energy_before"], t["kinetic_energy_after"]
            r["P_tail"] = t["contacts"]["tail"]["impulse_Ns"]
            r["W_tail_contact"] = t["contacts"]["tail"]["work_J"]
    land = next((t for t in imps if t["touchdown"] == "front"), None)
    r["landing"] = land["t"] if land else None
    return r


def _chain(schedule, param, values, start, sets, folder, anchor=None):
    """Solve ``values`` of ``param``: ``start`` cold first, then outward, each warm from its neighbour."""
    vals = sorted(values)
    i0 = vals.index(start)
    order = [vals[i0]] + vals[i0 + 1:] + list(reversed(vals[:i0]))
    done = {}
    for v in order:
        solved = [u for u in done if done[u].success]
        nb = min(solved, key=lambda u: abs(u - v)) if solved else None
        warm = done[nb] if nb is not None else anchor
        tr = U.solve_folder(schedule, {**sets, param: v}, folder / f"{param}={v:g}", warm=warm)
        done[v] = tr
        print(f"  {folder.name} {param}={v:g}: {tr.info['status']} ({tr.info['iterations']} it, "
              f"{tr.info.get('total_time_s', 0):.1f} s)" + (f" apex {tr.info['report'].get('apex'):.4f}" if tr.success else ""),
              flush=True)
    return [done[v] for v in vals]


# the pole motor at (the tail strike, the two landings)
LAWS = {"hold": ("hold", "hold"), "free": ("free", "free"), "free_strike": ("free", "hold")}
LAW_WORDS = {"hold": "hold (every impact)", "free": "free (every impact)",
             "free_strike": "free at the tail strike, hold at the landings"}
SELECTED = list(LAWS)
HEIGHTS: list[float] = []

COMMON = [("status", "IPOPT status"), ("apex", "y(T/2) (m)", ".4f"), ("true_peak", "true peak of y (m)", ".4f"),
          ("t_peak", "at t (s)", ".3f"), ("kickoff", "tail strike (s)", ".3f"), ("landing", "landing (s)", ".3f"),
          ("P_theta_tail", "pole impulse at the tail strike (N m s)", ".3g"), ("W_theta_tail", "its work (J)", ".3g"),
          ("on_bound", "durations on a bound"), ("iterations", "iterations", "d")]


def study_max_height(knots, rec):
    rows = []
    values = [10.0, 15.0, 20.0, 25.0, 35.0, 50.0, 75.0, 100.0]
    for key in SELECTED:
        strike, landing = LAWS[key]
        law = LAW_WORDS[key]
        trs = _chain(MAX, "theta_ddot_max", values, 25.0 if strike == "hold" else 50.0,
                     {"knots": knots, "pole_at_impact": strike, "pole_at_landing": landing},
                     OUT / "runs" / f"max_height_{strike}_{landing}_knots={knots}")
        rows += [_row(tr, law=law, theta_ddot_max=v) for v, tr in zip(values, trs)]
    U.write_csv(OUT / f"max_height_{'_'.join(SELECTED)}.csv", rows)
    rec.append(f"### Maximum height against theta_ddot_max, pole `hold` or `free` at the impacts "
               f"(`ollie_max.yaml`, {knots} knots per phase)")
    rec.append(U.md_table(rows, [("law", "pole at impacts"), ("theta_ddot_max", "theta_ddot_max (rad/s^2)")] + COMMON))
    return rows


def study_motor(knots, rec):
    rows = []
    stalls = [100.0, 200.0, 300.0, 400.0]
    free = {}
    for w0 in (10.0, 15.0):
        trs = _chain(MOTOR, "stall", stalls, 300.0, {"knots": knots, "pole_at_impact": "free", "free_speed": w0},
                     OUT / "runs" / f"motor_free_free_speed={w0:g}_knots={knots}")
        for s, tr in zip(stalls, trs):
            free[(s, w0)] = tr
            rows.append(_row(tr, law="free", stall=s, free_speed=w0, impact_duration=None))
    # the bounded hold: each motor warm-started from its free solution (the hold's cold starts fail more often)
    for dur in (0.01, 0.05):
        for w0 in (10.0, 15.0):
            for s in stalls:
                warm = free[(s, w0)] if free[(s, w0)].success else None
                tr = U.solve_folder(MOTOR, {"knots": knots, "pole_at_impact": "hold", "free_speed": w0, "stall": s,
                                            "impact_duration": dur},
                                    OUT / "runs" / f"motor_hold_d={dur:g}_knots={knots}" / f"stall={s:g}_free_speed={w0:g}",
                                    warm=warm)
                print(f"  hold d={dur:g} stall={s:g} free_speed={w0:g}: {tr.info['status']}", flush=True)
                rows.append(_row(tr, law=f"hold, impulse within {dur:g} s x line", stall=s, free_speed=w0, impact_duration=dur))
    U.write_csv(OUT / "motor.csv", rows)
    rec.append(f"### Motor study (`ollie_motor.yaml`, {knots} knots per phase): stall torque x no-load speed, "
               f"pole `free`, or `hold` with its impulse bounded by the torque-speed line at the held speed x "
               f"impact_duration (0.01 s, the schedule's default until round 8, or 0.05 s); the bounded holds warm-started from the "
               f"free solution of the same motor")
    rec.append(U.md_table(rows, [("law", "pole at impacts"), ("stall", "stall (N m)"), ("free_speed", "no-load speed (rad/s)")]
                          + COMMON + [("P_theta_front", "pole impulse, front landing (N m s)", ".3g")]))
    return rows


def study_energy(knots, rec):
    rows = []
    heights = HEIGHTS or [0.25, 0.3, 0.4, 0.5]
    for key in SELECTED:
        strike, landing = LAWS[key]
        law = LAW_WORDS[key]
        trs = _chain(OLLIE, "jump_height", heights, min(heights),
                     {"knots": knots, "pole_at_impact": strike, "pole_at_landing": landing, "time_weight": 0.0},
                     OUT / "runs" / f"energy_{strike}_{landing}_knots={knots}")
        rows += [_row(tr, law=law, jump_height=h) for h, tr in zip(heights, trs)]
    U.write_csv(OUT / f"energy_{'_'.join(SELECTED)}.csv", rows)
    rec.append(f"### Energy of the pop (`ollie.yaml`, paper's objective: time_weight 0, {knots} knots per phase)")
    rec.append("Work at an impact = impulse x the mean of the velocity before and after (for a held joint: x its "
               "velocity); the works of the contacts and of the pole add up to the jump of kinetic energy.")
    rec.append(U.md_table(rows, [("law", "pole at impacts"), ("jump_height", "jump height (m)"), ("status", "IPOPT status"),
                                 ("K_before", "K before tail strike (J)", ".4g"), ("K_after", "K after (J)", ".4g"),
                                 ("P_tail", "tail impulse (N s)", ".4g"), ("W_tail_contact", "tail contact work (J)", ".3g"),
                                 ("P_theta_tail", "pole impulse, tail strike (N m s)", ".3g"),
                                 ("W_theta_tail", "pole work, tail strike (J)", ".3g"),
                                 ("P_theta_front", "pole impulse, front landing (N m s)", ".3g"),
                                 ("W_theta_front", "pole work, front landing (J)", ".3g"),
                                 ("P_theta_back", "pole impulse, back landing (N m s)", ".3g"),
                                 ("W_theta_back", "pole work, back landing (J)", ".3g"),
                                 ("true_peak", "true peak (m)", ".4f")]))
    return rows


def study_timing(knots, rec):
    rows = []
    weights = [0.0, 1.0, 10.0, 100.0]
    trs = []
    for law in ("hold",):
        warm = None
        for w in weights:
            tr = U.solve_folder(OLLIE, {"knots": knots, "pole_at_impact": law, "pole_at_landing": law, "time_weight": w},
                                OUT / "runs" / f"timing_{law}_knots={knots}" / f"time_weight={w:g}", warm=warm)
            warm = tr if tr.success else warm
            trs.append(tr)
            r = _row(tr, law=law, time_weight=w)
            for p in tr.info["phases"]:
                r[f"d_{p['name']}"] = p["duration_s"]
            r["effort"] = None
            rows.append(r)
            print(f"  time_weight={w:g}: {tr.info['status']}", flush=True)
    U.write_csv(OUT / "timing.csv", rows)
    rec.append(f"### Timing against the weight of the time term (`ollie.yaml`, 0.3 m, pole `hold`, {knots} knots per phase)")
    rec.append("Reference (Heinen, Kooijman & Moore 2024, Sports Engineering, video cues): tail strike 0.18 s after the "
               "pre-pop, peak 0.68 s, landing 1.10 s.  Here the pre-pop is the front wheel's lift-off (start of back_only).")
    cols = [("time_weight", "time weight (1/s)")] + [(f"d_{n}", f"{n} (s)", ".3f") for n in
                                                      ("both_down", "back_only", "flight", "front_only", "both_down_end")]
    rec.append(U.md_table(rows, cols + [("on_bound", "durations on a bound"), ("kickoff", "tail strike (s)", ".3f"),
                                        ("t_peak", "peak (s)", ".3f"), ("landing", "landing (s)", ".3f"),
                                        ("true_peak", "true peak (m)", ".4f"),
                                        ("P_theta_tail", "pole impulse, tail (N m s)", ".3g")]))
    ok = [(w, tr) for w, tr in zip(weights, trs) if tr.success]
    if ok:
        for joint, unit in (("y", "m"), ("theta", "rad")):
            U.family_with_phases([tr for _, tr in ok], [f"time weight {w:g}" for w, _ in ok], joint, unit,
                                 OUT / f"timing_{joint}.png",
                                 f"ollie.yaml, 0.3 m at the middle knot, pole hold: {joint} against the time weight")
        rec.append("Figures: results/impact_actuator/timing_y.png, results/impact_actuator/timing_theta.png.")
    return rows


STUDIES = {"max_height": study_max_height, "motor": study_motor, "energy": study_energy, "timing": study_timing}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", action="append", choices=list(STUDIES), help="which study (repeatable; default all)")
    ap.add_argument("--knots", type=int, default=40, help="knots per phase (default 40)")
    ap.add_argument("--law", action="append", choices=list(LAWS),
                    help="pole laws for max_height and energy (repeatable; default all): hold, free (every impact), "
                         "free_strike (free at the tail strike, hold at the landings)")
    ap.add_argument("--heights", help="jump heights of the energy study, comma list (m; default 0.25,0.3,0.4,0.5)")
    args = ap.parse_args(argv)
    HEIGHTS[:] = [float(x) for x in args.heights.split(",")] if args.heights else []
    SELECTED[:] = args.law or list(LAWS)
    OUT.mkdir(parents=True, exist_ok=True)
    for name in args.study or list(STUDIES):
        import time

        t0 = time.perf_counter()
        rec: list[str] = []
        STUDIES[name](args.knots, rec)
        wall = time.perf_counter() - t0
        laws = "".join(f" --law {k}" for k in SELECTED) if name in ("max_height", "energy") else ""
        laws += f" --heights {args.heights}" if name == "energy" and args.heights else ""
        body = (f"<!-- python experiments/impact_actuator.py --study {name}{laws} --knots {args.knots}: {wall:.0f} s wall time -->\n\n"
                + "\n\n".join(rec) + "\n")
        suffix = "_" + "_".join(SELECTED) if name in ("max_height", "energy") else ""
        (OUT / f"{name}{suffix}.md").write_text(body)
        print(body, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
