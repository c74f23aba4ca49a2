"""Row family *costs*: the objective, the weighted sum of the problem's terms (minimized).

Running terms (``effort``, ``torque``, ``force``, ``acceleration``) are integrated with the rule's
quadrature (:meth:`~ollie_mb.transcription.rules.Rule.weights`: the trapezoidal
weights ``h/2`` at each end of an interval, or Simpson's ``h/6, 4h/6, h/6`` with the
midpoint); ``time`` is the sum of the steps (s); ``maximize``/``minimize`` read a
quantity at a knot or an expression of the design variables; ``peak_torque`` is
the epigraph variable of :mod:`.layout` (bounded by the limits' rows).
"""

from __future__ import annotations

import casadi as ca

from . import dynamics
from .constraints import quantity


def objective(lay) -> ca.SX:
    """The objective of ``lay``'s problem, a CasADi expression of the decision variables."""
    problem, sym = lay.problem, lay.sym
    f = ca.SX(0)
    for term in problem.terms:
        if term.weight == 0:
            continue
        if term.kind == "peak_torque":
            f += term.weight * (lay.peak if lay.peak is not None else 0)
        elif term.kind == "time":
            f += term.weight * sum(lay.H[k] for L in lay.phases for k in range(L.start, L.end))
        elif term.kind in ("maximize", "minimize"):
            if term.design is not None:
                from ..design import design_expression

                val = design_expression(term.design, lay.design_syms)
            else:
                k = problem.knot(term.at)
                val = quantity(sym, problem.model, term.quantity, lay.Q[k], lay.Vv[k])
            f += (-1 if term.kind == "maximize" else 1) * term.weight * val
        else:
            f += term.weight * _integral(lay, term.kind)
    return f


def _running(lay, kind: str, q, v, a, fs, contacts, u=None):
    """The integrand of a running term at one knot or midpoint."""
    controlled = lay.controlled
    if kind == "effort":  # the controls: motion-controlled joints' accelerations, force-controlled ones' efforts / W
        out = ca.sumsqr(a[controlled]) if controlled else 0
        return out + ca.sumsqr(u) if u is not None else out
    if kind == "force":
        return sum(fs[c] ** 2 for c in contacts) if contacts else 0
    if kind == "acceleration":  # the actuated joints' accelerations (rad/s^2 or m/s^2)
        act = sorted(set(controlled) | set(lay.forced))
        return ca.sumsqr(a[act]) if act else 0
    tau = dynamics.inverse_dynamics(lay.sym, q, v, a, [lay.points[c] for c in contacts],  # torque
                                    [fs[c] * lay.W for c in contacts])
    return ca.sumsqr(tau[controlled] / lay.W) if controlled else 0


def _integrand(lay, kind: str, L, points) -> ca.SX:
    """The running term ``kind`` at ``points`` of phase ``L`` (each a ``(q, v, a, forces)`` tuple), a row: one
    function of a point's variables, mapped over the points (the graph grows by one call, not a copy per point)."""
    nv, contacts = lay.sym.nv, L.contacts
    q, v, a = (ca.SX.sym(n, nv) for n in "qva")
    fs = {c: ca.SX.sym(f"f_{c}") for c in contacts}
    # a co-design's model depends on its design variables: one more input, the same for every point (broadcast)
    design = [P for P, _ in getattr(lay, "design_block", [])]
    forced = kind == "effort" and len(points[0]) > 4  # (knots carry the efforts of force-controlled joints)
    u = ca.SX.sym("u", len(lay.forced)) if forced else None
    fn = ca.Function(f"{kind}_integrand", [q, v, a, ca.vertcat(*fs.values()) if fs else ca.SX(0, 1), *([u] if forced else []),
                                          *design],
                     [ca.SX(_running(lay, kind, q, v, a, fs, contacts, u))])
    cols = [ca.horzcat(*[p[i] for p in points]) for i in range(3)]
    forces = ca.vertcat(*[ca.horzcat(*[p[3][c] for p in points]) for c in contacts]) if contacts else ca.SX(0, len(points))
    us = [ca.horzcat(*[p[4] for p in points])] if forced else []
    return fn.map(len(points))(*cols, forces, *us, *design)


def _integral(lay, kind: str) -> ca.SX:
    """The rule's quadrature of a running term over every phase: each knot weighs ``w_end`` times its adjacent
    steps, each midpoint ``w_mid`` times its interval's step."""
    w_end, w_mid = lay.rule.weights()
    acc = ca.SX(0)
    for L in lay.phases:
        knots = range(L.start, L.start + L.knots)
        h = ca.vertcat(*[lay.H[k] for k in range(L.start, L.end)])
        w = w_end * (ca.vertcat(ca.SX(0), h) + ca.vertcat(h, ca.SX(0)))
        vals = _integrand(lay, kind, L, [(lay.Q[k], lay.Vv[k], lay.A[k], lay.F[k]) + ((lay.U[k],) if lay.forced else ())
                                         for k in knots])
        acc += ca.mtimes(vals, w)
        mids = [lay.mids[k] for k in range(L.start, L.end) if lay.mids[k] is not None]
        if mids:  # Simpson: 4/6 of the step at the midpoint
            vals = _integrand(lay, kind, L, [(m.q, m.v, m.a, m.f) for m in mids])
            acc += w_mid * ca.mtimes(vals, h)
    return acc
