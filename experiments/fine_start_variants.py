"""The fine grid's start after the coarse solve, measured: variants of the resampled point, per height.

    OMP_NUM_THREADS=1 taskset -c 0 python experiments/fine_start_variants.py MODES HEIGHTS [TIME_WEIGHT]

``MODES``: comma-separated, each a combination of
``base`` (the shipped start, :func:`ollie_mb.solve.solver.warm_start_point`: ``q, v, a`` and the forces
linear in the phase's fraction, the free joints' accelerations by differencing the velocities, the
impulses zero), ``imp`` (the coarse solution's impulses carried over), ``quad`` (``q, v`` by the rule's
interpolant of the coarse knots), ``acoarse`` (every joint's acceleration linear from the coarse NLP's),
``int`` (``v`` and ``q`` integrated by the rule from the first knot with those accelerations, so
every integration row of the fine grid holds at the start).  ``HEIGHTS``: comma-separated jump
heights (m) of the default schedule.  One line per case (``RES``): coarse and fine iterations, IPOPT's
wall time (the lower of 2 runs), the objective.  With ``--rows`` after the arguments, also the
largest violation of each row family at the fine start (``ROWS`` lines; units of each row, the
integration rows divided by the phase's nominal step).

This patches :func:`ollie_mb.solve.coarse.map_point` (which receives the fine start before IPOPT does)
to rewrite the point in place; nothing in the package changes.
"""
import sys
import numpy as np
import ollie_mb.solve.solver as S
import ollie_mb.solve.coarse as C
from ollie_mb.problem import as_problem
from ollie_mb.schedule import load_schedule
from ollie_mb.transcription.formulation import build_nlp
from ollie_mb.transcription.rules import RULES

orig_map = C.map_point
MODE = {"v": "base"}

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


START = {}


def worst_rows(nlp, x, top=8):
    """The ``top`` row families (labels without their knots) with the largest violation at ``x``."""
    import re
    import casadi as ca

    g = np.asarray(ca.Function("g", [nlp.x], [nlp.g])(x)).ravel()
    viol = np.maximum(nlp.lbg - g, 0) + np.maximum(g - nlp.ubg, 0)
    fam = {}
    for lab, vi in zip(nlp.g_labels, viol):
        key = re.sub(r" at k$", "", re.sub(r"knots? \d+(-\d+)?", "k", lab))
        fam[key] = max(fam.get(key, 0.0), vi)
    return sorted(fam.items(), key=lambda kv: -kv[1])[:top]

C.map_point = patched
ROWS = "--rows" in sys.argv
sys.argv = [a for a in sys.argv if a != "--rows"]
modes = sys.argv[1].split(",")
heights = [float(h) for h in sys.argv[2].split(",")]
tw = float(sys.argv[3]) if len(sys.argv) > 3 else 10
sched = sys.argv[4] if len(sys.argv) > 4 else None
S._NLPSOL_CACHE.size = 40
for hgt in heights:
    over = {"jump_height": hgt, "time_weight": tw} if sched is None else {}
    p = as_problem(load_schedule(sched, over))
    nlp = build_nlp(p)
    for m in modes:
        MODE["v"] = m
        res = []
        for rep in range(2):
            solver = S.Solver.create(p, nlp=nlp)
            i = solver.run().info
            res.append(i)
        i = res[-1]
        st = i.get("start") if isinstance(i.get("start"), dict) else {}
        c = st.get("coarse", {}) or {}
        first = st.get("coarse_first")
        cit = (f"{first['iterations']}+" if first else "") + str(c.get("iterations", 0))
        print(f"RES {m:14s} h={hgt:.2f} coarse {cit:>7s} fine {i['iterations']:4d} IPOPT {min(r['ipopt_time_s'] for r in res):.3f}s "
              f"f={i['objective']:.8f} ok={i['success']} {i['status']}" + (" then-cold" if st.get("then") else ""), flush=True)
        if ROWS:
            for what, v in worst_rows(nlp, START["x"]):
                print(f"ROWS {m:14s} h={hgt:.2f} {v:10.3g}  {what}", flush=True)
