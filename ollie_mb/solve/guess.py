"""A default initial guess built from the problem alone (no model-specific words).

1. Waypoints: the initial configuration; at each phase boundary, a configuration
   with the phase's contacts and the next phase's touchdown point on the ground
   (found from the previous waypoint and the phase's ``guess`` hints by
   Gauss-Newton on the model's frames); knot constraints on joint positions;
   the final configuration.
2. Joint positions are interpolated between waypoints, knot by knot, and every
   knot is projected back onto its phase's contacts.
3. Time steps: per phase, the step within its bounds (from a geometric grid)
   whose motion best meets the free joints' dynamics (the residual left after
   the contact forces' least-squares fit), so that an unsupported phase lasts
   about as long as gravity needs for the guessed rise and fall; velocities and
   accelerations by finite differences; contact forces by least squares on the
   free joints' dynamics.

Between waypoints positions follow a shape-preserving cubic (PCHIP: no
overshoot, zero slope at a waypoint that is a local extremum), not straight
lines, so that the accelerations the differences give are finite and smooth.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import ModelError
from ..model import solve_configuration
from ..transcription.layout import nominal_step

if TYPE_CHECKING:
    from ..trajectory import Trajectory
    from ..transcription.formulation import HybridNLP


def default_guess(nlp) -> np.ndarray:
    """An initial point ``x0`` for ``nlp`` (a :class:`~ollie_mb.transcription.formulation.HybridNLP`), from its
    problem alone (see the module docstring)."""
    Q = _positions(nlp, _waypoints(nlp))
    # 2. project each knot onto its phase's contacts
    for L in nlp.phases:
        for k in range(L.start, L.start + L.knots):
            Q[k] = _project(nlp, Q[k], L.contacts, {})
    return _motion(nlp, Q)


def _project(nlp, q, on_ground: list[str], keep: dict[str, float]):
    """``q`` moved (by its free joints, those in ``keep`` held if possible) until the points ``on_ground``
    are at their heights; ``q`` itself when no such configuration is found."""
    model = nlp.problem.model
    targets = {nlp.points[p]: nlp.problem.contacts[p].height for p in on_ground}
    if not targets:
        return q
    free_joints = [model.joint_names[i] for i in nlp.free]
    movable = [n for n in free_joints if n not in keep]
    for free in (movable, free_joints):
        try:
            return solve_configuration(model, q, targets, free, fixed=keep if free is movable else None)
        except ModelError:
            continue
    return q


def _waypoints(nlp) -> dict[int, np.ndarray]:
    """1. Waypoints ``{knot: q}``: the first knot within its bounds at the initial positions, each phase's
    last knot at its hints on the contacts it ends with, the last knot at the final positions."""
    problem = nlp.problem
    nv, jidx = problem.model.nv, {n: i for i, n in enumerate(problem.model.joint_names)}
    q0 = np.zeros(nv)
    lbx0, ubx0 = nlp.lbx[nlp.q_idx[0]], nlp.ubx[nlp.q_idx[0]]
    for j in range(nv):
        lo, hi = lbx0[j], ubx0[j]
        q0[j] = lo if lo == hi else (0.5 * (lo + hi) if np.isfinite(lo) and np.isfinite(hi) else np.clip(0.0, lo, hi))
    for n, val in problem.initial.position.items():
        q0[jidx[n]] = val
    way: dict[int, np.ndarray] = {0: q0}
    q = q0.copy()
    for L in nlp.phases[:-1]:
        impact = problem.event(L.index + 1).impact
        td = list(impact.landing) if impact is not None else []
        hints = dict(problem.phases[L.index].guess)
        q = q.copy()
        for n, val in hints.items():
            q[jidx[n]] = val
        q = _project(nlp, q, L.contacts + td, hints)
        way[L.start + L.knots - 1] = q
    qf = q.copy()
    for n, val in problem.final.position.items():
        qf[jidx[n]] = val
    way[nlp.total_knots - 1] = _project(nlp, qf, nlp.phases[-1].contacts, dict(problem.final.position))
    return way


def _positions(nlp, way: dict) -> np.ndarray:
    """Every knot's positions, smooth through the waypoints; a knot constraint on a joint's position is a
    waypoint of that joint only."""
    problem, T = nlp.problem, nlp.total_knots
    jidx = {n: i for i, n in enumerate(problem.model.joint_names)}
    knots = sorted(way)
    Q = np.zeros((T, problem.model.nv))
    for j in range(problem.model.nv):
        Q[:, j] = _smooth(np.arange(T), knots, [way[k][j] for k in knots])
    for c in problem.constraints:
        jn = c.quantity.joint
        if jn is not None and not c.quantity.derivative:
            k = problem.knot(c.at)
            target = c.equals if c.equals is not None else np.clip(Q[k, jidx[jn]], c.lower, c.upper)
            ks = sorted(set(knots) | {k})
            vals = [target if kk == k else Q[kk, jidx[jn]] for kk in ks]
            Q[:, jidx[jn]] = _smooth(np.arange(T), ks, vals)
    return Q


def _motion(nlp, Q) -> np.ndarray:
    """3. Per phase, the step (among candidates within its bounds) whose velocities, accelerations, forces and
    efforts best satisfy the phase's dynamics along the positions ``Q``; the packed initial point."""
    sym = nlp.numeric_sym()  # at the start design, if any (the model's numbers are at it too)
    T = nlp.total_knots
    h, Vel, Acc, forces = [], np.zeros_like(Q), np.zeros_like(Q), {p: np.zeros(T) for p in nlp.contact_points}
    efforts = np.zeros((T, len(nlp.forced)))
    for L in nlp.phases:
        lo, hi = nlp.lbx[L.h_idx], nlp.ubx[L.h_idx]
        sl = slice(L.start, L.start + L.knots)
        terms = _PhaseTerms(nlp, sym, L, Q[sl])
        best = None
        for hv in _step_candidates(lo, hi):
            vel, acc, frc, eff, res = terms.motion(hv)
            if best is None or res < best[0] - 1e-12:
                best = (res, hv, vel, acc, frc, eff)
        _, hv, Vel[sl], Acc[sl], frc, efforts[sl] = best
        h.append(hv)
        for c, vals in frc.items():
            forces[c][sl] = vals
    return nlp.pack(Q, Vel, Acc, forces, h, efforts=efforts)


def _smooth(x, xp, fp) -> np.ndarray:
    """Shape-preserving cubic through ``(xp, fp)`` (``xp`` increasing) evaluated at ``x`` (linear for two points).

    Fritsch and Carlson's monotone piecewise cubic Hermite interpolant with the end slopes of SciPy's
    ``PchipInterpolator`` (the same values; tests/test_mapped.py compares them), in NumPy: importing
    ``scipy.interpolate`` costs 0.4-0.6 s, a quarter of a whole ``ollie-mb solve --no-verify``."""
    xp, fp = np.asarray(xp, float), np.asarray(fp, float)
    if len(xp) < 3:
        return np.interp(x, xp, fp)
    h, delta = np.diff(xp), np.diff(fp) / np.diff(xp)
    d = np.zeros_like(fp)
    w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
    same = (delta[:-1] * delta[1:]) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    d[1:-1] = np.where(same, harmonic, 0.0)
    d[0], d[-1] = _pchip_end(h[0], h[1], delta[0], delta[1]), _pchip_end(h[-1], h[-2], delta[-1], delta[-2])
    x = np.asarray(x, float)
    i = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(h) - 1)
    s = (x - xp[i]) / h[i]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * fp[i] + h10 * h[i] * d[i] + h01 * fp[i + 1] + h11 * h[i] * d[i + 1]


def _pchip_end(h0: float, h1: float, m0: float, m1: float) -> float:
    """The end slope of a PCHIP: the three-point estimate, kept shape-preserving (SciPy's rule)."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > abs(3 * m0):
        return 3 * m0
    return d


def _step_candidates(lo: float, hi: float, n: int = 13) -> list[float]:
    """Time steps (s) to try within ``[lo, hi]``: a geometric grid (the nominal step when fixed)."""
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo or lo <= 0:
        return [nominal_step(lo, hi)]
    return [float(v) for v in np.geomspace(lo, hi, n)]


class _PhaseTerms:
    """One phase's knots ``Qp`` (K x nv, rad / m) with the terms of their dynamics that do not depend on the
    time step: the mass matrices and the active contacts' vertical Jacobian rows (free joints' part),
    each evaluated once for all knots (one mapped call, not one call per knot and candidate step)."""

    def __init__(self, nlp, sym, L, Qp: np.ndarray):
        from ..symbolic import (
            mapped,  # here: the symbolic module loads the compiled bridge
        )

        self.nlp, self.L, self.Qp = nlp, L, Qp
        K, nv = Qp.shape
        self.b = mapped(sym.b, K)
        cols = Qp.T  # nv x K
        self.M = np.asarray(mapped(sym.M, K)(cols)).reshape(nv, K, nv).transpose(1, 0, 2)  # K x nv x nv
        self.J = [np.asarray(mapped(sym.jacobian(nlp.points[c]), K)(cols))[2].reshape(K, nv) for c in L.contacts]

    def motion(self, hv: float):
        """Velocities, accelerations, contact forces and the force-controlled joints' efforts (K x forced, N) of
        the phase's knots for step ``hv`` (s), and the RMS residual (N, over the free joints) of the dynamics
        they leave."""
        nlp, L, Qp = self.nlp, self.L, self.Qp
        K = len(Qp)
        vel = np.gradient(Qp, hv, axis=0)
        acc = np.gradient(vel, hv, axis=0)
        B = np.asarray(self.b(Qp.T, vel.T)).T  # K x nv
        frc = {c: np.zeros(K) for c in L.contacts}
        forced = nlp.forced
        eff = np.zeros((K, len(forced)))
        # a force-controlled joint's effort is one more unknown of its row (a unit column)
        E = np.eye(len(nlp.free))[:, [nlp.free.index(j) for j in forced]] if forced else np.zeros((len(nlp.free), 0))
        res = 0.0
        for i in range(K):
            rhs = (self.M[i] @ acc[i] + B[i])[nlp.free]
            if L.contacts or forced:
                J = np.column_stack([Jc[i][nlp.free] for Jc in self.J] + [E])
                sol = np.linalg.lstsq(J, rhs, rcond=None)[0]
                lam = np.maximum(sol[:len(L.contacts)], 0.0)
                for c, val in zip(L.contacts, lam):
                    frc[c][i] = val
                eff[i] = sol[len(L.contacts):]
                rhs = rhs - J @ np.concatenate([lam, eff[i]])
            res += float(rhs @ rhs)
        return vel, acc, frc, eff, np.sqrt(res / K)


def warm_start_point(nlp: HybridNLP, warm: Trajectory) -> np.ndarray:
    """Resample ``warm`` onto ``nlp``'s knots, phase by phase (by fraction of the phase's duration)."""
    T = nlp.total_knots
    nv = len(warm.joints)
    Q, V, A = np.zeros((T, nv)), np.zeros((T, nv)), np.zeros((T, nv))
    forces = {p: np.zeros(T) for p in nlp.contact_points}
    h = []
    for L in nlp.phases:
        if L.name not in warm.phase:
            return default_guess(nlp)
        sl = warm.phase_slice(L.name)
        tw = warm.t[sl]
        dur = tw[-1] - tw[0]
        s_old = (tw - tw[0]) / dur if dur > 0 else np.linspace(0, 1, len(tw))
        s_new = np.linspace(0, 1, L.knots)
        for j in range(nv):
            Q[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.q[sl, j])
            V[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.v[sl, j])
            A[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.a[sl, j])
        for p in forces:
            if p in warm.forces:
                forces[p][L.start : L.start + L.knots] = np.interp(s_new, s_old, warm.forces[p][sl])
        h.append(dur / (L.knots - 1) if dur > 0 else nlp.lbx[L.h_idx])
    # free joints' accelerations are not in the CSV: recover them by differencing the velocities
    for L, hv in zip(nlp.phases, h):
        sl = slice(L.start, L.start + L.knots)
        if hv > 0:
            acc = np.gradient(V[sl], hv, axis=0)
            A[sl][:, nlp.free] = acc[:, nlp.free]
    design = None
    if nlp.design_names:
        wd = ((warm.info or {}).get("design") or {}).get("values") or {}
        design = {n: float(wd.get(n, s)) for n, s in zip(nlp.design_names, nlp.sym.design.start)}
    efforts = None
    if nlp.forced:  # the force-controlled joints' efforts, interpolated as the states
        names = list(nlp.problem.model.joint_names)
        efforts = np.zeros((T, len(nlp.forced)))
        for L in nlp.phases:
            sl = warm.phase_slice(L.name)
            tw = warm.t[sl]
            s_old = (tw - tw[0]) / (tw[-1] - tw[0]) if tw[-1] > tw[0] else np.linspace(0, 1, len(tw))
            for i, j in enumerate(nlp.forced):
                if names[j] in warm.efforts:
                    efforts[L.start:L.start + L.knots, i] = np.interp(np.linspace(0, 1, L.knots), s_old,
                                                                     warm.efforts[names[j]][sl])
    return nlp.pack(Q, V, A, forces, h, design=design, efforts=efforts)
