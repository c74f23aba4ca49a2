"""Row families *contacts* and *clearance*: where the model touches the ground, and where it must not go below it.

An active contact is a point on its surface's plane ``n . p = height`` (world frame; by default
``z = height``, :mod:`.surfaces`) pushing with a normal force >= 0 (the force's bound, :mod:`.layout`),
and, with friction, held or sliding along the surface (:func:`friction_rows`).  At which
level it is held depends on the rule (:attr:`~ollie_mb.transcription.rules.Rule.contact_level`):
zero normal acceleration at every knot from a first knot on the ground at rest along
the normal (``acceleration``), or the point's height at every knot (``position``, with
zero normal acceleration at the phase's last knot).  Every other point of the phase
stays at or above its ground (clearance).

*Projection* (the problem's ``contact_projection``, for the trapezoidal rule).
Zero normal acceleration at the knots does not keep the discrete motion on the
ground: the rule's updates drift off it by their truncation error (the trapezoidal
rule: O(h^2) over a phase).  With the projection every knot after a phase's first
also holds the point's height and its normal velocity (:func:`projection_rows`), and
the interval ``k -> k+1`` gets two slacks per active contact ``c``, ``gamma_c`` and
``mu_c`` (variables of the layout), along the normal Jacobian ``J_c = d z_c / d q`` at
the interval's end, restricted to the free joints (``S``: the free joints' selection;
rows of :mod:`.rules`, in the defects' scale, the phase's nominal step ``h_n``):

    q[k+1] = (the rule's update of q) + h_n S^T S sum_c J_c(q[k+1])^T gamma_c
    v[k+1] = (the rule's update of v) + h_n S^T S sum_c J_c(q[k+1])^T mu_c

as in Posa, Kuindersma & Tedrake, "Optimization and stabilization of trajectories for
constrained dynamical systems" (ICRA 2016), whose slack projects the collocated
velocity; here both updates get one, since the rule has no interval force of its own
to absorb the velocity-level rows; and only the free joints move, so that the
motion-controlled joints remain the rule's integral of their accelerations (what
:mod:`ollie_mb.verify` re-simulates; the free joints must move every active contact
along its normal, as they must for the forces to be determined at all).  Two new rows
and two new variables per contact and knot: the rows stay consistent, and the slacks
come out at the size of the rule's truncation error (measured on the shipped schedule:
experiments/studies/tracking.md, "Round five").
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import ScheduleError
from .surfaces import cone_rows


def contact_rows(lay, G, L, k: int) -> None:
    """The rows holding phase ``L``'s active contacts at knot ``k`` (labels ``phase P, knot i: contact C ...``)."""
    q, v, a = lay.Q[k], lay.Vv[k], lay.A[k]
    local = k - L.start
    shared = local == 0 and L.index > 0
    level = lay.rule.contact_level
    last = k == L.end
    for c in L.contacts:
        if level == "acceleration" or (last and c not in lay.zero_force_at_end.get(L.index, ())):
            # zero normal acceleration: every knot for the trapezoidal rule (the
            # phase starts on the ground at rest along the normal); the last knot
            # for Euler, whose position rows leave that knot's force undetermined
            az = lay.along_normal(c, q, lay.point_acceleration(c, q, v, a))
            if lay.surfaces[c].body and level == "acceleration":
                az = az + baumgarte(lay, L, c, q, v)
            G.add(az, f"phase {L.name}, knot {local}: contact {c} does not accelerate off the ground")
        if lay.friction(L, c).law != "frictionless":
            friction_rows(lay, G, L, c, k)
        if lay.surfaces[c].along is not None and not (shared and c in lay.phases[L.index - 1].contacts):
            lo, hi = lay.surfaces[c].along
            G.add(lay.point_along(c, q), f"phase {L.name}, knot {local}: contact {c} within its patch", lo, hi)
        if shared:
            # shared q: held on the ground by the previous phase's rows (or its touchdown row)
            continue
        if k == 0:
            _first_knot_rows(lay, G, L, c)
            continue
        if level == "position":
            G.add(lay.point_z(c, q), f"phase {L.name}, knot {local}: contact {c} on the ground")
    if lay.projections and not shared and k > 0 and L.contacts and lay.projections[k - 1] is not None:
        projection_rows(lay, G, L, k)


def baumgarte(lay, L, c: str, q, v):
    """``2 alpha g' + alpha^2 g`` of contact ``c``'s gap ``g`` (m) on a body's surface, added to its zero normal
    acceleration rows (Baumgarte's stabilization, ``alpha = 0.03 / h_n``: a time constant of 33 of the phase's nominal steps;
    0.1 / h_n made the rows so stiff in the gap that IPOPT stopped at an acceptable point, 1e-6 off).
    On a world plane the gap is linear in the coordinates the trapezoidal rule integrates, so zero normal
    acceleration at the knots keeps the point on it; on a turning body's plane it is not, and the knots drift
    off it at the rule's truncation error, accumulated (measured: experiments/rider/README.md).
    The added terms vanish on the surface at rest along the normal, so they change no exact solution; off it,
    they pull the discrete motion back."""
    alpha = 0.03 / lay.h_nominal[L.index]
    return 2.0 * alpha * lay.normal_velocity(c, q, v) + alpha * alpha * lay.point_z(c, q)


def friction_rows(lay, G, L, c: str, k: int) -> None:
    """Contact ``c``'s friction at knot ``k`` of phase ``L`` (:class:`~ollie_mb.problem.Friction`, the forces of
    :mod:`.surfaces`).

    stick: zero acceleration along the surface's tangents ``T^T (J a + Jdot v) = 0`` (as the normal
    rows, at acceleration level: the point starts the phase at rest along the surface, a row at the
    trajectory's first knot or after a smooth entry from a phase where it did not stick, the impact's rows
    after an impact) and the force inside the cone (:func:`.surfaces.cone_rows`, rows <= 0).
    slide: the point's velocity along the declared direction ``d`` is >= 0 (the tangential force, on the
    cone's edge against ``d``, is in the dynamics).  Labels ``phase P, knot i: contact C ...``."""
    q, v, a, local = lay.Q[k], lay.Vv[k], lay.A[k], k - L.start
    s, fr = lay.surfaces[c], lay.friction(L, c)
    where = f"phase {L.name}, knot {local}: contact {c}"
    m = s.tangents.shape[1]
    if fr.law == "slide":
        if m != 1:
            raise ScheduleError(f"{_source(lay)}: phase {L.name}: friction.{c}: slide is transcribed where the point "
                                f"moves along one direction of its surface (a planar model); here it moves along {m}")
        d = s.slide_direction(fr.direction)
        vp = lay.point_jacobian(c, q) @ v
        if s.body:
            vt = ca.dot(lay.slide_dir(c, q, fr), vp)
        else:
            vt = sum(float(d[i]) * vp[i] for i in range(3) if d[i] != 0.0)
        G.add(vt, f"{where} slides along {list(np.round(d, 6))}" + (f" (in {s.body}'s axes)" if s.body else ""),
              0.0, np.inf)
        return
    if not m:
        return
    acc = lay.along_tangents(c, q, lay.point_acceleration(c, q, v, a))
    G.add(acc, [f"{where} does not accelerate along the surface (tangent {i})" for i in range(m)])
    rows, n = cone_rows(s, lay.F[k][c], lay.Ft[k][c])
    G.add(rows, [f"{where}: force inside its friction cone (face {i})" for i in range(n)], -np.inf, 0.0)
    if local == 0 and not _stuck_before(lay, L, c):
        vt = lay.along_tangents(c, q, lay.point_jacobian(c, q) @ v)
        if k == 0:
            for i in range(m):
                _row_or_check(lay, G, L, c, 0, ("velocity", f"at rest along the surface (tangent {i})", vt[i], "m/s"),
                              "knot 0", "initial", fixed=True)
        elif lay.problem.event(L.index).impact is None:
            G.add(vt, [f"{where} at rest along the surface (tangent {i})" for i in range(m)])


def _stuck_before(lay, L, c: str) -> bool:
    """Contact ``c`` stuck in the phase before ``L``, entered smoothly (its tangential velocity carries over)."""
    if L.index == 0 or lay.problem.event(L.index).impact is not None:
        return False
    prev = lay.phases[L.index - 1]
    return c in prev.contacts and lay.friction(prev, c).law == "stick"


def _source(lay) -> str:
    return lay.problem.source[0] if lay.problem.source else f"problem '{lay.problem.name}'"


def projection_rows(lay, G, L, k: int) -> None:
    """Phase ``L``'s active contacts on the ground and at rest along the normal at knot ``k`` (the projection, see
    the module docstring): the rows a knot's projected update must meet; where the bounds fix a row's variables
    (the trajectory's last knot), a check instead of a row."""
    q, v, local = lay.Q[k], lay.Vv[k], k - L.start
    for c in L.contacts:
        for row in _ground_rows(lay, c, q, v, velocity=True):
            _row_or_check(lay, G, L, c, k, row, f"knot {local}", "final", fixed=k == lay.T - 1, suffix=" (projection)")

def project_defects(lay, L, k: int, dq, dv) -> tuple:
    """The interval ``k -> k+1``'s defects ``dq, dv`` (in the defects' scale, divided by the phase's nominal step)
    less the projection's slacks, ``S^T S J(q[k+1])^T gamma`` and ``S^T S J(q[k+1])^T mu`` (``J`` the active
    contacts' normal Jacobian, one row per contact; ``S^T S`` keeps the free joints' entries; see the module
    docstring); unchanged without a projection on that interval.

    (Along ``M_ff^-1 J_f^T`` instead, a normal impulse, for either slack or both: measured and not kept,
    experiments/studies/tracking.md, "Round five".)"""
    proj = lay.projections[k] if lay.projections else None
    if proj is None:
        return dq, dv
    J = ca.vertcat(*[lay.normal_jacobian(c, lay.Q[k + 1]) for c in L.contacts])
    free = lay.free

    def less(d, slack):
        corr = ca.SX.zeros(d.shape[0], 1)
        corr[free] = J[:, free].T @ slack
        return d - corr

    return less(dq, proj[0]), less(dv, proj[1])


def _first_knot_rows(lay, G, L, c: str) -> None:
    """The trajectory starts on the ground (and, at acceleration level, at rest along the normal):
    rows where the initial conditions leave freedom, a check where they fix everything."""
    velocity = lay.rule.contact_level == "acceleration"
    for row in _ground_rows(lay, c, lay.Q[0], lay.Vv[0], velocity):
        _row_or_check(lay, G, L, c, 0, row, "knot 0", "initial", fixed=True)


def _ground_rows(lay, c: str, q, v, velocity: bool) -> list:
    """``(kind, what, expression, unit)`` of point ``c`` on its ground, and at rest along the normal if ``velocity``."""
    rows = [("position", "on the ground", lay.point_z(c, q), "m")]
    if velocity:
        rows.append(("velocity", "at rest along the normal", lay.normal_velocity(c, q, v), "m/s"))
    return rows


def _row_or_check(lay, G, L, c: str, k: int, row, where: str, end: str, fixed: bool, suffix: str = "") -> None:
    """Add ``row`` (knot ``k``'s) as a constraint, or, when ``fixed`` may hold and the bounds fix every variable it
    depends on, check it instead: a value off zero is a :class:`ScheduleError` naming the ``end`` conditions."""
    kind, what, expr, unit = row
    val = (fixed_value(expr, [(lay.Q[k], lay.q_idx[k]), (lay.Vv[k], lay.v_idx[k])] + lay.design_block, lay.lbx, lay.ubx)
           if fixed else None)
    if val is None:
        G.add(expr, f"phase {L.name}, {where}: contact {c} {what}{suffix}")
    elif abs(val) > 1e-9:
        raise ScheduleError(
            f"{_source(lay)}: {end}.{kind} gives point '{c}' {val:+.4g} {unit} where phase '{L.name}' holds it {what}; "
            f"expected {end} conditions consistent with the contacts")

def clearance_rows(lay, G, L, k: int) -> None:
    """Every clearance point of phase ``L`` at or above its ground at knot ``k`` (none at a shared first knot,
    none for a point touching down at the phase's last knot, none where the fixed bounds decide it)."""
    if k - L.start == 0 and L.index > 0:
        return
    q, T = lay.Q[k], lay.T
    for c in L.clearance:
        if c in lay.touching_at_end.get(L.index, ()) and k == L.end:
            continue  # held at its height by the touchdown row: no duplicate
        expr = lay.point_z(c, q)
        if (k in (0, T - 1) and depends_only_on(expr, q, lay.fixed_at(k))
                and not (lay.design_block and ca.depends_on(expr, lay.design_block[0][0]))):
            continue
        G.add(expr, f"phase {L.name}, knot {k - L.start}: clearance of {c}", 0.0, np.inf)


def fixed_value(expr, blocks, lbx, ubx) -> float | None:
    """The value of ``expr`` when every variable it depends on is fixed by its bounds, else None.

    ``blocks`` pairs each symbol vector with its indices into ``x``.
    """
    syms, vals = [], []
    for sym, idx in blocks:
        for j in range(sym.shape[0]):
            if ca.depends_on(expr, sym[j]):
                if lbx[idx[j]] != ubx[idx[j]]:
                    return None
            syms.append(sym[j])
            vals.append(lbx[idx[j]] if np.isfinite(lbx[idx[j]]) else 0.0)
    f = ca.Function("fixed", [ca.vertcat(*syms)], [expr])
    return float(f(vals))


def depends_only_on(expr, q, fixed: set[int]) -> bool:
    """True when ``expr`` depends on no coordinate of ``q`` outside ``fixed``."""
    return all(j in fixed or not ca.depends_on(expr, q[j]) for j in range(q.shape[0]))
