"""Impact maps at the start of a phase.

The knots before and after an impact share ``q``; their velocities are related
by the declared law.

- Newton: ``M(q) (v+ - v-) = sum_i J_i(q)^T (0, 0, P_i) + S^T P_u``, with
  non-negative normal impulses ``P_i`` (N s) at the striking point and at every
  contact that stays on the ground, and the actuators' impulses ``P_u`` (N m s
  or N s) on the motion-controlled rows: a joint that *holds* keeps its velocity
  (``P_u`` is whatever that needs, possibly bounded); a *free* joint has
  ``P_u = 0`` (its row of the balance holds with zero impulse); free joints have
  no actuator.  The striking point's normal velocity after is ``-e`` times the
  one before; contacts that stay have zero normal velocity after.
- Guard: the velocity of one joint is multiplied by ``-e``; all others are
  unchanged (the paper's rule; it need not conserve momentum).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..problem import IMPULSE_TIME  # noqa: F401 - s: impulses are scaled by (total weight x this time)


def newton_rows(sym, q, v_minus, v_plus, free_rows, controlled_rows, strike: str, stay: list[str], impulses, e: float,
                held_rows=None, normal_rows=None, extra=None):
    """Equality rows of Newton's law and the held actuators' impulses.

    ``free_rows`` are the joints without an actuator, ``controlled_rows`` the
    motion-controlled ones, of which ``held_rows`` (default: all) hold.  Returns
    ``(momentum balance on every row that is not held, held velocities continuous,
    restitution at strike, zero normal velocity at each stay contact,
    the held joints' impulses)``; the last is ``(M (v+ - v-) - sum J^T P)[held]``.

    ``normal_rows``: each point's ``n^T J`` (1 x nv; default the z row, horizontal ground); ``extra``: the
    generalized impulse of friction (N m s, nv), added to the normal impulses' (:func:`transition_rows`).
    """
    held = list(controlled_rows) if held_rows is None else list(held_rows)
    unheld = sorted(set(free_rows) | (set(controlled_rows) - set(held)))
    tau = ca.SX.zeros(sym.nv, 1)
    frames = [strike] + list(stay)
    rows = normal_rows if normal_rows is not None else [sym.jacobian(f)(q)[2, :] for f in frames]
    for i, Jn in enumerate(rows):
        tau += Jn.T * impulses[i]
    if extra is not None:
        tau += extra
    balance = sym.M(q) @ (v_plus - v_minus) - tau
    Jz = rows[0]
    restitution = Jz @ v_plus + e * (Jz @ v_minus)
    stays = [Jn @ v_plus for Jn in rows[1:]]
    return (
        balance[unheld],
        v_plus[held] - v_minus[held],
        restitution,
        ca.vertcat(*stays) if stays else ca.SX(0, 1),
        balance[held],
    )


def guard_rows(v_minus, v_plus, joint_index: int, e: float) -> ca.SX:
    """``v+[j] = -e v-[j]`` and ``v+[i] = v-[i]`` for every other joint."""
    target = ca.SX(v_minus)
    target[joint_index] = -e * v_minus[joint_index]
    return v_plus - target




def impact_actuators(problem, impact, model) -> dict:
    """``{joint: (ImpactActuator, declared)}`` for every motion-controlled joint at ``impact``."""
    return {n: impact.actuator(n) for n in model.joint_names
            if n in problem.joints and problem.joints[n].control == "acceleration"}


def impulse_bounds(js, act, velocity: float = 0.0) -> tuple[float, float]:
    """Numeric bounds (N m s or N s) on a held joint's impulse at an impact; ``velocity`` is the held one.

    ``(-inf, inf)`` for an unbounded hold; ``(0, 0)`` for a free joint.
    """
    if act.law == "free":
        return 0.0, 0.0
    lo, hi = -np.inf, np.inf
    if act.duration is None:
        return lo, hi
    if js.effort is not None:
        lo, hi = js.effort[0] * act.duration, js.effort[1] * act.duration
    if js.torque_speed is not None:
        ts = js.torque_speed
        cap = act.duration * ts.stall * max(0.0, 1.0 - abs(velocity) / ts.free_speed)
        lo, hi = max(lo, -cap), min(hi, cap)
    return lo, hi


def impulse_bound_rows(G, js, act, impulse, velocity, W, label) -> None:
    """Rows bounding a held joint's impulse by its effort limit times the impact's duration (scaled by W x 0.1 s)."""
    if act.duration is None:
        return
    scale = W * IMPULSE_TIME
    if js.effort is not None:
        G.add(impulse / scale, label, js.effort[0] * act.duration / scale, js.effort[1] * act.duration / scale)
    if js.torque_speed is not None:
        ts = js.torque_speed
        cap = act.duration * ts.stall
        for s1 in (1, -1):
            for s2 in (1, -1):
                G.add((s1 * impulse + s2 * cap * velocity / ts.free_speed) / scale, label + " (torque-speed line)",
                      -np.inf, cap / scale)


def _law(lay, L, impact, point: str):
    """``point``'s friction at the impact into phase ``L`` (:func:`ollie_mb.problem.impact_friction_of`)."""
    from ..problem import impact_friction_of

    return impact_friction_of(lay.problem.phases[L.index], impact, point)


def impact_friction(lay, G, L, tr, pts: list[str], q, v_minus, v_plus, imp, where: str) -> ca.SX:
    """Friction at an impact into phase ``L``, by the law each point of ``pts`` (the striking point, then those
    that stay) has in ``L``: the generalized impulse (N m s) beside the normal impulses ``imp`` (/ W x
    IMPULSE_TIME), with its rows.  The law: the new phase's for a point that is one of its contacts, the
    impact's declared one for a striking point that leaves (:func:`ollie_mb.problem.impact_friction_of`).

    stick: tangential impulses (variables, ``tr.tangential_idx[point]``) inside the friction cone of the
    normal impulse, and the point at rest along the surface after (the impact ends its sliding: Coulomb's
    law for an impact that ends in sticking, the tangential impulse what that takes, if the cone allows it).
    slide: the tangential impulse on the cone's edge against the declared direction, ``-mu P_n d``; the striking
    point's velocity along ``d`` non-negative before the impact and, where it leaves, after (sliding along ``d``
    throughout: the impulse opposes its slip, never pushes it).
    frictionless (or a horizontal surface's point without friction): none."""
    from .surfaces import cone_rows

    sym, W = lay.sym, lay.W
    extra = ca.SX.zeros(sym.nv, 1)
    tr.tangential_idx = {}
    for i, c in enumerate(pts):
        s, fr = lay.surfaces[c], _law(lay, L, tr.touchdown, c)
        J = lay.point_jacobian(c, q)
        m = s.tangents.shape[1]
        if fr.law == "stick" and m:
            Pt, tr.tangential_idx[c] = lay.V.add(f"tangential impulse[{L.name}][{c}]", m)
            extra += J.T @ (lay.tangent_dirs(c, q) @ Pt) * W * IMPULSE_TIME
            rows, n = cone_rows(s, imp[i], Pt)
            G.add(rows, [f"{where}: {c}'s impulse inside its friction cone (face {j})" for j in range(n)], -np.inf, 0.0)
            G.add(lay.along_tangents(c, q, J @ v_plus), [f"{where}: {c} at rest along the surface after (tangent {j})"
                                                 for j in range(m)])
        elif fr.law == "slide":
            d = lay.slide_dir(c, q, fr)
            extra += -s.mu * (J.T @ d) * imp[i] * W * IMPULSE_TIME
            if c == tr.touchdown.touchdown:  # the striking point slides along d through the impact: before, and
                # after where no phase row holds it (it leaves); its velocity is linear in the impulse, so both ends
                # >= 0 keep it sliding along d throughout (else the impulse would push it along its slip)
                ends = [("before", v_minus)] + ([] if c in lay.phases[L.index].contacts else [("after", v_plus)])
                for when, vel in ends:
                    G.add(ca.dot(d, J @ vel), f"{where}: {c} slides along {[float(x) for x in np.round(s.slide_direction(fr.direction), 6)]} "
                                              f"{when} the impact", 0.0, np.inf)
    return extra


def transition_rows(lay, G) -> list:
    """Row family *impacts*: what happens at the start of every phase but the first; returns the
    :class:`~ollie_mb.transcription.layout.Transition` of each (impulse variables added to ``lay.V``).

    Entered smoothly: velocities continuous.  At an impact: the striking point is at its
    height before it; the guard law (the point approaching), or Newton's law with its
    impulses (the striking point and each contact that stays down) and what each
    motion-controlled joint's actuator does; a contact that lifts off leaves upward.
    """
    from .layout import Transition

    problem, sym, model, W = lay.problem, lay.sym, lay.problem.model, lay.W
    names = model.joint_names
    transitions = []
    for L in lay.phases[1:]:
        e, s = L.start - 1, L.start
        ev = problem.event(L.index)
        td, lifts = ev.impact, list(ev.liftoffs)
        stay = problem.held_through(L.index)  # those that stay, then those landing with the striking point
        tr = Transition(L.index, s, td, lifts, stay)
        q, v_minus, v_plus = lay.Q[e], lay.Vv[e], lay.Vv[s]
        where = f"entering phase {L.name}"
        if td is None:
            G.add(v_plus - v_minus, [f"{where}: velocity of {n} continuous" for n in names])
        else:
            for c in td.landing:
                G.add(lay.point_z(c, q), f"{where}: {c} touches the ground")
            tr.actuators = impact_actuators(problem, td, model)
            if td.law == "guard":
                # (under Newton's law, approaching follows from the impulse being >= 0)
                vz_minus = lay.normal_velocity(td.touchdown, q, v_minus)
                G.add(vz_minus, f"{where}: {td.touchdown} approaches the ground", -np.inf, 0.0)
                G.add(guard_rows(v_minus, v_plus, lay.jidx[td.joint], td.restitution),
                      [f"{where}: guard law on v[{n}]" for n in names])
            else:
                lo = [-np.inf if problem.contacts[c].bilateral else 0.0 for c in [td.touchdown] + stay]
                imp, tr.impulse_idx = lay.V.add(f"impulse[{L.name}]", 1 + len(stay), lo, np.inf)
                held = sorted(lay.jidx[n] for n, (act, _) in tr.actuators.items() if act.law == "hold")
                unheld = sorted(set(lay.free) | (set(lay.controlled) - set(held)))
                pts = [td.touchdown] + stay
                plain = all(lay.surfaces[c].vertical and _law(lay, L, td, c).law == "frictionless" for c in pts)
                normal_rows = None if plain else [lay.normal_jacobian(c, q) for c in pts]
                extra = None if plain else impact_friction(lay, G, L, tr, pts, q, v_minus, v_plus, imp, where)
                bal, cont, rest, stays, held_imp = newton_rows(
                    sym, q, v_minus, v_plus, lay.free, lay.controlled, lay.points[td.touchdown],
                    [lay.points[c] for c in stay], imp * W * IMPULSE_TIME, td.restitution, held_rows=held,
                    normal_rows=normal_rows, extra=extra)
                G.add(bal / (W * IMPULSE_TIME), [
                    f"{where}: impact momentum of joint {names[j]}" + (" (actuator free: zero impulse)" if j in lay.controlled else "")
                    for j in unheld])
                G.add(cont, [f"{where}: actuator holds v[{names[j]}]" for j in held])
                G.add(rest, f"{where}: restitution at {td.touchdown}")
                G.add(stays, [f"{where}: {c} stays on the ground" for c in stay])
                for j, pj in zip(held, ca.vertsplit(held_imp)):
                    impulse_bound_rows(G, problem.joints[names[j]], tr.actuators[names[j]][0], pj, v_minus[j], W,
                                       f"{where}: impulse of {names[j]} within its effort limit x impact duration")
            for c in lifts:
                vz = lay.normal_velocity(c, q, v_plus)
                G.add(vz, f"{where}: {c} leaves the ground upward", 0.0, np.inf)
        transitions.append(tr)
    return transitions
