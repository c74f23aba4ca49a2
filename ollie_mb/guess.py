"""A default initial guess built from the schedule alone (no model-specific words).

1. Waypoints: the initial configuration; at each phase boundary, a configuration
   with the phase's contacts and the next phase's touchdown point on the ground
   (found from the previous waypoint and the phase's ``guess`` hints by
   Gauss-Newton on the model's frames); knot constraints on joint positions;
   the final configuration.
2. Joint positions are interpolated between waypoints, knot by knot, and every
   knot is projected back onto its phase's contacts.
3. Time steps: the middle of the phase's bounds (geometric, for step bounds);
   velocities and accelerations by finite differences; contact forces by least
   squares on the free joints' dynamics.
"""

from __future__ import annotations

import numpy as np

from .errors import ModelError
from .model import solve_configuration
from .schedule import Touchdown, resolve_knot
from .transcription.formulation import nominal_step


def initial_guess(nlp) -> np.ndarray:
    """An initial point ``x0`` for ``nlp`` (a :class:`~ollie_mb.transcription.formulation.HybridNLP`)."""
    sch = nlp.schedule
    spec, model = sch.spec, sch.model
    nv = model.nv
    names = list(model.joint_names)
    jidx = {n: i for i, n in enumerate(names)}
    heights = {n: p.height for n, p in spec.points.items()}
    free_joints = [names[i] for i in nlp.free]
    T = nlp.total_knots

    q0 = np.zeros(nv)
    lbx0 = nlp.lbx[nlp.q_idx[0]]
    ubx0 = nlp.ubx[nlp.q_idx[0]]
    for j in range(nv):
        lo, hi = lbx0[j], ubx0[j]
        q0[j] = lo if lo == hi else (0.5 * (lo + hi) if np.isfinite(lo) and np.isfinite(hi) else np.clip(0.0, lo, hi))
    for n, val in spec.initial.position.items():
        q0[jidx[n]] = val

    def project(q, on_ground: list[str], keep: dict[str, float]):
        targets = {nlp.points[p]: heights[p] for p in on_ground}
        if not targets:
            return q
        movable = [n for n in free_joints if n not in keep]
        for free in (movable, free_joints):
            try:
                return solve_configuration(model, q, targets, free, fixed=keep if free is movable else None)
            except ModelError:
                continue
        return q

    # 1. waypoints per joint: {knot: value}
    way: dict[int, np.ndarray] = {0: q0}
    q = q0.copy()
    for L in nlp.phases[:-1]:
        ph = spec.phases[L.index]
        nxt = spec.phases[L.index + 1]
        td = next((ev.touchdown for ev in nxt.enter if isinstance(ev, Touchdown)), None)
        hints = dict(ph.guess)
        q = q.copy()
        for n, val in hints.items():
            q[jidx[n]] = val
        q = project(q, L.contacts + ([td] if td else []), hints)
        way[L.start + L.knots - 1] = q
    qf = q.copy()
    for n, val in spec.final.position.items():
        qf[jidx[n]] = val
    qf = project(qf, nlp.phases[-1].contacts, dict(spec.final.position))
    way[T - 1] = qf

    knots = sorted(way)
    Q = np.zeros((T, nv))
    for j in range(nv):
        Q[:, j] = np.interp(np.arange(T), knots, [way[k][j] for k in knots])
    # knot constraints on joint positions become waypoints of that joint only
    for c in spec.constraints:
        if c.joint is not None and not c.derivative:
            k = resolve_knot(spec, c.at)
            target = c.equals if c.equals is not None else np.clip(Q[k, jidx[c.joint]], c.min if c.min is not None else -np.inf, c.max if c.max is not None else np.inf)
            ks = sorted(set(knots) | {k})
            vals = [target if kk == k else Q[kk, jidx[c.joint]] for kk in ks]
            Q[:, jidx[c.joint]] = np.interp(np.arange(T), ks, vals)

    # 2. project each knot onto its phase's contacts
    for L in nlp.phases:
        for k in range(L.start, L.start + L.knots):
            Q[k] = project(Q[k], L.contacts, {})

    # 3. times, velocities, accelerations, forces
    h = []
    for L in nlp.phases:
        lo, hi = nlp.lbx[L.h_idx], nlp.ubx[L.h_idx]
        h.append(nominal_step(lo, hi))
    Vel = np.zeros_like(Q)
    Acc = np.zeros_like(Q)
    for L, hv in zip(nlp.phases, h):
        sl = slice(L.start, L.start + L.knots)
        Vel[sl] = np.gradient(Q[sl], hv, axis=0)
        Acc[sl] = np.gradient(Vel[sl], hv, axis=0)
    forces = {p: np.zeros(T) for p in nlp.contact_points}
    sym = nlp.numeric_sym()  # at the start design, if any (the model's numbers are at it too)
    for L in nlp.phases:
        if not L.contacts:
            continue
        for k in range(L.start, L.start + L.knots):
            qk, vk, ak = Q[k], Vel[k], Acc[k]
            rhs = (np.asarray(sym.M(qk)) @ ak + np.asarray(sym.b(qk, vk)).ravel())[nlp.free]
            J = np.column_stack([np.asarray(sym.jacobian(nlp.points[c])(qk))[2, :] for c in L.contacts])[nlp.free]
            lam = np.linalg.lstsq(J, rhs, rcond=None)[0]
            for c, val in zip(L.contacts, lam):
                forces[c][k] = max(val, 0.0)
    return nlp.pack(Q, Vel, Acc, forces, h)
