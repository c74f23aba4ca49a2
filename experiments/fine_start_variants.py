"""The fine grid's start after the coarse solve, measured: variants of the resampled point, per height.

    OMP_NUM_THREADS=1 taskset -c 0 python experiments/fine_start_variants.py MODES HEIGHTS [--tw 10] [--rows]

``MODES``: comma-separated, each a combination of
``base`` (the shipped start, :func:`ollie_mb.solve.guess.warm_start_point`: ``q, v, a`` and the forces
linear in the phase's fraction, the free joints' accelerations by differencing the velocities, the
impulses zero), ``imp`` (the coarse solution's impulses carried over), ``quad`` (``q, v`` by the rule's
interpolant of the coarse knots), ``acoarse`` (every joint's acceleration linear from the coarse NLP's),
``int`` (``v`` and ``q`` integrated by the rule from the first knot with those accelerations, so
every integration row of the fine grid holds at the start).  ``HEIGHTS``: comma-separated jump
heights (m) of the default schedule.  One line per case (``RES``): coarse and fine iterations, IPOPT's
wall time (the lower of 2 runs), the objective; ``--tw`` the schedule's ``time_weight`` (default 10,
the shipped objective).  With ``--rows``, also the
largest violation of each row family at the fine start (``ROWS`` lines; units of each row, the
integration rows divided by the phase's nominal step).

This patches :func:`ollie_mb.solve.coarse.map_point` (which receives the fine start before IPOPT does)
to rewrite the point in place; nothing in the package changes.
"""
import argparse
import re

import casadi as ca
import numpy as np
import ollie_mb.solve.solver as S
import ollie_mb.solve.coarse as C
from ollie_mb.problem import as_problem
from ollie_mb.schedule import load_schedule
from ollie_mb.transcription.formulation import build_nlp
from ollie_mb.transcription.rules import RULES

orig_map = C.map_point
MODE = {"v": "base"}
START = {}  # the fine start of the last solve, as IPOPT receives it

def phase_arrays(nlp, x, L):
    sl = slice(L.start, L.start + L.knots)
    return x[nlp.q_idx[sl]], x[nlp.v_idx[sl]], x[nlp.a_idx[sl]], float(x[L.h_all][0])

def patched(fine, coarse, x_c, lam_x_c, lam_g_c, x_f):
    mode = MODE["v"]
    if mode != "base":
        if "imp" in mode:
            for tf, tc in zip(fine.transitions, coarse.transitions):
                if len(tf.impulse_idx) and len(tc.impulse_idx):
                    x_f[tf.impulse_idx] = x_c[tc.impulse_idx]
        cl = {L.name: L for L in coarse.phases}
        rule = RULES[fine.rule]
        for L in fine.phases:
            Lc = cl[L.name]
            qc, vc, ac, Hc = phase_arrays(coarse, x_c, Lc)
            qf, vf, af, hf = phase_arrays(fine, x_f, L)
            nf, nc = L.knots, Lc.knots
            s_all = np.linspace(0, nc - 1, nf)
            if "acoarse" in mode or "int" in mode:  # every joint's acceleration from the coarse NLP's, linear
                for j in range(af.shape[1]):
                    af[:, j] = np.interp(s_all, np.arange(nc), ac[:, j])
            if "quad" in mode:
                for i, sg in enumerate(s_all):
                    K = min(int(np.floor(sg)), nc - 2)
                    s = sg - K
                    qf[i], vf[i] = rule.interpolate(s, Hc, qc[K], vc[K], qc[K + 1], vc[K + 1])
            if "int" in mode:
                for i in range(nf - 1):
                    vf[i + 1] = vf[i] + 0.5 * hf * (af[i] + af[i + 1])
                    qf[i + 1] = qf[i] + 0.5 * hf * (vf[i] + vf[i + 1])
            sl = slice(L.start, L.start + L.knots)
            x_f[fine.q_idx[sl]] = qf
            x_f[fine.v_idx[sl]] = vf
            x_f[fine.a_idx[sl]] = af
        np.clip(x_f, fine.lbx, fine.ubx, out=x_f)
    START["x"] = x_f.copy()
    return orig_map(fine, coarse, x_c, lam_x_c, lam_g_c, x_f)


def worst_rows(nlp, g_of, x, top=8):
    """The ``top`` row families (labels without their knots) with the largest violation at ``x``."""
    g = np.asarray(g_of(x)).ravel()
    viol = np.maximum(nlp.lbg - g, 0) + np.maximum(g - nlp.ubg, 0)
    fam = {}
    for lab, vi in zip(nlp.g_labels, viol):
        key = re.sub(r" at k$", "", re.sub(r"knots? \d+(-\d+)?", "k", lab))
        fam[key] = max(fam.get(key, 0.0), vi)
    return sorted(fam.items(), key=lambda kv: -kv[1])[:top]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("modes", help="comma-separated start variants (base, imp, quad, acoarse, int, combined)")
    ap.add_argument("heights", help="comma-separated jump heights (m)")
    ap.add_argument("--tw", type=float, default=10.0, help="time_weight of the default schedule")
    ap.add_argument("--rows", action="store_true", help="the worst row families at each fine start")
    args = ap.parse_args()
    C.map_point = patched
    S._NLPSOL_CACHE.size = 40
    for hgt in (float(h) for h in args.heights.split(",")):
        p = as_problem(load_schedule(None, {"jump_height": hgt, "time_weight": args.tw}))
        nlp = build_nlp(p)
        g_of = ca.Function("g", [nlp.x], [nlp.g]) if args.rows else None
        for m in args.modes.split(","):
            MODE["v"] = m
            res = [S.Solver.create(p, nlp=nlp).run().info for _ in range(2)]
            i = res[-1]
            st = i.get("start") if isinstance(i.get("start"), dict) else {}
            c = st.get("coarse", {}) or {}
            first = st.get("coarse_first")
            cit = (f"{first['iterations']}+" if first else "") + str(c.get("iterations", 0))
            print(f"RES {m:14s} h={hgt:.2f} coarse {cit:>7s} fine {i['iterations']:4d} "
                  f"IPOPT {min(r['ipopt_time_s'] for r in res):.3f}s f={i['objective']:.8f} ok={i['success']} "
                  f"{i['status']}" + (" then-cold" if st.get("then") else ""), flush=True)
            if args.rows:
                for what, v in worst_rows(nlp, g_of, START["x"]):
                    print(f"ROWS {m:14s} h={hgt:.2f} {v:10.3g}  {what}", flush=True)
    C.map_point = orig_map


if __name__ == "__main__":
    main()
