"""Coarse-to-fine start: solve the schedule on a coarse grid, then start the fine NLP from it.

``solver.start: coarse`` in a schedule makes :class:`~ollie_mb.solve.solver.Solver` do this:

1. :func:`coarse_schedule` — the same problem with fewer knots per phase
   (``solver.coarse_knots``, in proportion to each phase's knots; step bounds
   widened by the ratio of the intervals, so the phase durations allowed are
   the same);
2. the coarse NLP is solved cold from its default guess;
3. :func:`map_point` — the fine grid's primal point, resampled phase by phase
   from the coarse solution, and its multipliers: every fine row (variable) takes
   the multiplier of the coarse row (variable) of the same label at the nearest
   knot, multiplied by the ratio of the time steps for rows that repeat at
   every knot or interval of a phase (their multipliers are densities in time:
   a row of the fine grid stands for a shorter piece of the motion);
4. the fine NLP starts from that point with IPOPT's ``warm_start_init_point``
   and a small barrier parameter.

Nothing here knows the model: rows are matched by the transcription's labels
(``phase P, knot k: ...``, ``phase P, knots k-(k+1): ...``) and variables by the
NLP's index arrays.
"""

from __future__ import annotations

import re

import numpy as np

COARSE_KNOTS = 20  # default knots per phase of the coarse grid (for the longest phase)

_KNOT = re.compile(r"^phase (?P<phase>.+?), knot (?P<k>\d+): (?P<what>.*)$")
_KNOTS = re.compile(r"^phase (?P<phase>.+?), knots (?P<a>\d+)-(?P<b>\d+): (?P<what>.*)$")
_AT_KNOT = re.compile(r" at knot \d+$")


def coarse_schedule(schedule, knots: int = COARSE_KNOTS):
    """The problem of ``schedule`` (a Schedule, converted, or a :class:`~ollie_mb.problem.HybridProblem`) with
    at most ``knots`` knots in its longest phase (others in proportion): :meth:`HybridProblem.coarsened`.

    Returns None when the problem is already that coarse.  Knot constraints that
    name an absolute knot index (not ``start``/``middle``/``end`` or a phase
    reference) keep their index, so such a problem may not coarsen: the caller
    falls back to a cold start when building the coarse NLP fails.
    """
    from ..problem import as_problem

    return as_problem(schedule).coarsened(knots)


def _nearest(local: int, n_fine: int, n_coarse: int) -> int:
    """The coarse knot at the same fraction of the phase as fine knot ``local``."""
    return int(round(local * (n_coarse - 1) / max(n_fine - 1, 1)))


def _interval(local: int, n_fine: int, n_coarse: int, span: int) -> int:
    """The coarse interval (first knot of ``span`` knots) covering fine interval ``local``."""
    s = (local + 0.5 * span) * (n_coarse - 1) / max(n_fine - 1, 1) - 0.5 * span
    return int(min(max(round(s), 0), n_coarse - 1 - span))  # (np.clip on a scalar: 10x the time, once per fine row)


def map_point(fine, coarse, x_c: np.ndarray, lam_x_c: np.ndarray, lam_g_c: np.ndarray, x_f: np.ndarray):
    """Multipliers ``(lam_x, lam_g)`` for ``fine`` from the coarse solution's; ``x_f`` the fine primal point.

    ``fine`` and ``coarse`` are :class:`~ollie_mb.transcription.formulation.HybridNLP`
    of the same schedule on two grids.
    """
    cl = {L.name: L for L in coarse.phases}
    ratio = {L.name: (cl[L.name].knots - 1) / max(L.knots - 1, 1) for L in fine.phases}

    # --- constraint rows, by label -------------------------------------------
    index_c = {lab: i for i, lab in enumerate(coarse.g_labels)}
    index_c.update({_AT_KNOT.sub("", lab): i for i, lab in enumerate(coarse.g_labels) if _AT_KNOT.search(lab)})
    lam_g = np.zeros(len(fine.g_labels))
    nf = {L.name: L.knots for L in fine.phases}
    for i, lab in enumerate(fine.g_labels):
        scale = 1.0
        m = _KNOT.match(lab)
        if m and m["phase"] in cl:
            p = m["phase"]
            kc = _nearest(int(m["k"]), nf[p], cl[p].knots)
            # the nearest coarse knot that has this row (a shared first knot or a touching last
            # knot has no clearance row, say)
            keys = [f"phase {p}, knot {kk}: {m['what']}" for kk in (kc, kc + 1, kc - 1) if 0 <= kk < cl[p].knots]
            key, scale = next((kk for kk in keys if kk in index_c), keys[0]), ratio[p]
        else:
            m = _KNOTS.match(lab)
            if m and m["phase"] in cl:
                p = m["phase"]
                span = int(m["b"]) - int(m["a"])
                kc = _interval(int(m["a"]), nf[p], cl[p].knots, span)
                key, scale = f"phase {p}, knots {kc}-{kc + span}: {m['what']}", ratio[p]
            else:
                key = _AT_KNOT.sub("", lab)
        j = index_c.get(key)
        if j is not None:
            lam_g[i] = lam_g_c[j] * scale

    # --- variables, by index arrays --------------------------------------------
    lam_x = np.zeros(len(fine.x_labels))
    kmap = np.zeros(fine.total_knots, int)
    kscale = np.ones(fine.total_knots)
    for L in fine.phases:
        C = cl[L.name]
        for loc in range(L.knots):
            kmap[L.start + loc] = C.start + _nearest(loc, L.knots, C.knots)
            kscale[L.start + loc] = ratio[L.name]
    for arr_f, arr_c in ((fine.q_idx, coarse.q_idx), (fine.v_idx, coarse.v_idx), (fine.a_idx, coarse.a_idx)):
        for k in range(fine.total_knots):
            lam_x[arr_f[k]] = lam_x_c[arr_c[kmap[k]]] * kscale[k]
    for k in range(fine.total_knots):
        for c, i in fine.f_idx[k].items():
            j = coarse.f_idx[kmap[k]].get(c)
            if j is not None:
                lam_x[i] = lam_x_c[j] * kscale[k]
    for L in fine.phases:
        C = cl[L.name]
        for loc, i in enumerate(L.h_all):
            lam_x[i] = lam_x_c[C.h_all[_interval(loc, L.knots, C.knots, 1)]] * ratio[L.name]
    for tf, tc in zip(fine.transitions, coarse.transitions):
        if len(tf.impulse_idx) and len(tf.impulse_idx) == len(tc.impulse_idx):
            lam_x[tf.impulse_idx] = lam_x_c[tc.impulse_idx]
    return lam_x, lam_g
