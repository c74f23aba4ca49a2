"""Transitions: the knots where one phase ends and the next begins.  A smooth one (lift-offs only) keeps the
state; an impact keeps the positions and jumps the velocities by the declared law, with ground impulses that
push, inside friction's cone, and actuator impulses within each joint's declared law (impulses in N s,
velocities in mm/s or mrad/s)."""

from __future__ import annotations

import numpy as np

from ..problem import IMPULSE_TIME, impact_friction_of
from .evidence import Evidence, Findings


def transition(ev: Evidence, i: int, found: Findings) -> tuple[bool, dict]:
    """``(is_impact, record)`` of the transition into phase ``i`` (>= 1): the two knots share the positions and
    the time; lift-offs, then the smooth transition's or the impact's own checks."""
    ph, s = ev.problem.phases[i], ev.traj.phase_slice(ev.problem.phases[i].name).start
    e, where, mark = s - 1, f"entering {ph.name}", found.mark()
    jump = (ev.Qw[s] - ev.Qw[e]) * 1000
    td = ev.problem.event(i).impact
    item = {"phase": ph.name, "knot": int(s), "t": float(ev.traj.t[s]),
            "position_jump": {j: float(jump[k]) for k, j in enumerate(ev.names)}}
    for k, j in enumerate(ev.names):
        found.flag(abs(jump[k]) > ev.pos_tol[k], f"{where}: {j} jumps by {jump[k]:+.4g} {ev.units[k]} between knots {e} "
                                                 f"and {s} (they share q)")
    found.flag(abs(ev.traj.t[s] - ev.traj.t[e]) > 1e-9, f"{where}: time jumps between knots {e} and {s}")
    _liftoffs_before(ev, i, e, item, td is None, found)
    if td is None:
        dv = (ev.Vw[s] - ev.Vw[e]) * 1000
        item["velocity_jump"] = {j: float(dv[k]) for k, j in enumerate(ev.names)}
        for k, j in enumerate(ev.names):
            found.flag(abs(dv[k]) > ev.tol.impact_mm_s, f"{where}: {j}_dot jumps by {dv[k]:+.4g} {ev.units[k]}/s without an impact")
    else:
        _impact(ev, i, s, item, found)
    item["problems"] = found.since(mark)
    item["ok"] = len(item["problems"]) == 0
    return td is not None, item


def _liftoffs_before(ev: Evidence, i: int, e: int, item: dict, smooth: bool, found: Findings) -> None:
    """Each point lifting off into phase ``i``: its force at the last knot before (written, re-simulated, needed
    by the written state).  A smooth lift-off needs the ground's push gone to zero (an impact's impulse may lift
    a contact whose force before is not zero, so that case is judged by the velocity after instead)."""
    prev, where = ev.problem.phases[i - 1], f"entering {ev.problem.phases[i].name}"
    for c in ev.problem.event(i).liftoffs:
        fw = float(ev.traj.forces[c][e]) if c in ev.traj.forces else 0.0
        fn = ev.force_needed(e, ev.keys(prev), c)
        item.setdefault("liftoff", {})[c] = {"force_written_N": fw, "force_resim_N": float(ev.R["forces"][c][e]),
                                             "force_needed_N": fn}
        if smooth:
            found.flag(not abs(fn) <= ev.tol.force_rel * ev.W,
                       f"{where}: {c} lifts off while the written state still needs {fn:.4g} N from the ground "
                       f"(tol {100 * ev.tol.force_rel:g}% of the weight)")


def _impact(ev: Evidence, i: int, s: int, item: dict, found: Findings) -> None:
    """The impact into phase ``i`` at knot ``s`` (before: knot ``s - 1``)."""
    ph, td, where = ev.problem.phases[i], ev.problem.event(i).impact, f"entering {ev.problem.phases[i].name}"
    q, vm, vp = ev.Qw[s], ev.Vw[s - 1], ev.Vw[s]
    pts = [td.touchdown] + ev.problem.held_through(i)  # the striking point, those staying, those landing with it
    laws = {c: impact_friction_of(ph, td, c) for c in pts}
    keys = [ev.dyn.key(c, laws[c]) for c in pts]
    _strike(ev, td, q, vm, item, where, found)
    if laws[td.touchdown].law == "slide":
        _slide_through(ev, td, laws[td.touchdown], q, vm, vp, item, where, found)
    v_law, P = _impulses(ev, td, pts, keys, q, vm, vp, item, where, found)
    dlaw = (vp - v_law) * 1000
    item["velocity_error"] = {j: float(dlaw[k]) for k, j in enumerate(ev.names)}
    item["velocity_error_max"] = float(np.max(np.abs(dlaw)))
    for k, j in enumerate(ev.names):
        found.flag(abs(dlaw[k]) > ev.tol.impact_mm_s, f"{where}: {j}_dot after the impact differs from the {td.law} law by "
                                                      f"{dlaw[k]:+.4g} {ev.units[k]}/s (tol {ev.tol.impact_mm_s:g})")
    for c in ev.problem.event(i).liftoffs:
        vz = float(ev.dyn.jz(q, [c])[0] @ vp)
        item["liftoff"][c]["velocity_after"] = vz
        found.flag(vz < -ev.tol.impact_mm_s / 1000, f"{where}: {c} moves into the ground after the impact ({vz:+.4g} m/s)")
    motor = _energy(ev, q, vm, vp, keys, P, item)
    if td.law == "newton":
        actuator_impulses(ev, td, motor, vm, item, where, found)


def _strike(ev: Evidence, td, q, vm, item: dict, where: str, found: Findings) -> None:
    """The striking point (and those landing with it) at its height at the impact, approaching the surface."""
    dyn, strike, ptol = ev.dyn, td.touchdown, ev.tol.penetration_mm
    zs = float(dyn.heights(q, [strike])[0] - ev.heights[strike]) * 1000
    vz_minus = float(dyn.jz(q, [strike])[0] @ vm)
    item.update(touchdown=strike, law=td.law, restitution=td.restitution, strike_height_mm=zs, approach_velocity=vz_minus)
    found.flag(abs(zs) > ptol, f"{where}: {strike} is {zs:+.3g} mm from its height at the impact")
    for c in td.together:
        zc = float(dyn.heights(q, [c])[0] - ev.heights[c]) * 1000
        item.setdefault("together_height_mm", {})[c] = zc
        found.flag(abs(zc) > ptol, f"{where}: {c} (landing with {strike}) is {zc:+.3g} mm from its height at the impact")
    found.flag(vz_minus > ev.tol.impact_mm_s / 1000,
               f"{where}: {strike} moves away from the ground before the impact ({vz_minus:+.4g} m/s)")


def _slide_through(ev: Evidence, td, law, q, vm, vp, item: dict, where: str, found: Findings) -> None:
    """A striking point sliding along ``d`` through the impact: its velocity along ``d`` >= 0 at both ends
    (else its friction impulse would push it along its slip)."""
    strike = td.touchdown
    d = ev.dyn.surfaces[strike].slide_direction(law.direction)
    ends = {"before": ev.dyn.slide_velocity(q, vm, strike, d), "after": ev.dyn.slide_velocity(q, vp, strike, d)}
    item["sliding_velocity_m_s"] = ends
    for when, vt in ends.items():
        found.flag(vt < -ev.tol.velocity_mm_s / 1000,
                   f"{where}: {strike} slides against its declared direction {[float(x) for x in np.round(d, 6)]} {when} the "
                   f"impact ({vt:+.4g} m/s): its friction impulse would push it along its slip")


def _impulses(ev: Evidence, td, pts, keys, q, vm, vp, item: dict, where: str, found: Findings):
    """``(v_law, P)``: the velocity after by the declared law (guard: the joint's velocity reversed; newton:
    the impact map with each motion-controlled joint held or free as declared) and the contact impulses
    (N s).  Fails a written jump no vertical ground impulse can give, a pulling impulse, and a sticking
    tangential impulse outside the cone."""
    dyn, names, imp_tol = ev.dyn, ev.names, ev.impulse_tol
    if td.law == "guard":
        jg = ev.model.joint_index(td.joint)
        v_law = np.array(vm, float).copy()
        v_law[jg] = -td.restitution * vm[jg]
        P, resid = dyn.impulses_for(q, vm, vp, keys)
    else:
        held = [j for j in ev.controlled if td.actuator(names[j])[0].law == "hold"]
        v_law, P = dyn.newton(q, vm, keys[0], keys[1:], td.restitution, held=held)
        _, resid = dyn.impulses_for(q, vm, vp, keys)
    item["unproducible_momentum_Ns"] = resid  # the part of the jump's momentum change no ground impulse can give
    found.flag(not resid <= imp_tol, f"{where}: the written velocity jump needs {resid:.4g} N s of momentum no vertical "
                                     f"ground impulse can give (tol {imp_tol:.3g} N s)")
    blocks = dyn.blocks(P, keys)
    item["impulses_Ns"] = {p: float(blocks[p][0]) for p in pts}
    rec = next((t for t in (ev.traj.info.get("transitions") or []) if t.get("phase") == item["phase"]), {})
    if rec.get("impulses"):
        item["impulses_written_Ns"] = rec["impulses"]
    for p in pts:
        x = float(blocks[p][0])
        found.flag(not ev.problem.contacts[p].bilateral and not x >= -ev.btol * ev.W * IMPULSE_TIME,
                   f"{where}: the impact needs the ground to pull at {p} (impulse {x:.4g} N s)")
        if len(blocks[p]) > 1:  # sticking after: the tangential impulse inside the cone
            mu, pt = dyn.surfaces[p].mu, float(np.linalg.norm(blocks[p][1:]))
            item.setdefault("tangential_impulses_Ns", {})[p] = blocks[p][1:].tolist()
            found.flag(pt > mu * x + imp_tol, f"{where}: sticking after the impact takes a tangential impulse {pt:.4g} N s "
                                              f"at {p}, outside its friction cone (mu x normal = {mu * x:.4g} N s)")
    return v_law, P


def _energy(ev: Evidence, q, vm, vp, keys, P, item: dict):
    """The energy balance ``dK = contact work + motor work`` (J; work at the mean velocity); returns the
    generalized impulse the joints take (``M dv - J^T P``, whose controlled rows are the motors')."""
    dyn, controlled = ev.dyn, ev.controlled
    Jp = dyn.force_rows(q, keys)
    contact = Jp.T @ P if len(keys) else np.zeros(len(vm))
    motor = dyn.mass(q) @ (vp - vm) - contact
    mean_v = 0.5 * (vm + vp)
    item.update(kinetic_energy_before=dyn.kinetic(q, vm), kinetic_energy_after=dyn.kinetic(q, vp),
                contact_work=float(contact @ mean_v), motor_work=float(motor[controlled] @ mean_v[controlled]),
                motor_impulse={ev.names[j]: float(motor[j]) for j in controlled})
    return motor


def actuator_impulses(ev: Evidence, td, motor, vm, item: dict, where: str, found: Findings) -> None:
    """Each motion-controlled joint's impulse at an impact against its declared law: zero when free,
    within effort limit x duration for a bounded hold (``motor``: the joint rows of M dv - J^T P)."""
    from ..transcription.impacts import impulse_bounds

    law, slack = {}, ev.btol * ev.W * IMPULSE_TIME
    for j in ev.controlled:
        n = ev.names[j]
        act, declared = td.actuator(n)
        lo, hi = impulse_bounds(ev.problem.joints[n], act, float(vm[j]))
        x = float(motor[j])
        law[n] = {"law": act.law, "declared": declared, "duration_s": act.duration, "impulse": x,
                  "bounds": [lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None]}
        if act.law == "free":
            found.flag(not abs(x) <= slack, f"{where}: {n} is free at the impact but takes an impulse of {x:+.4g} (tol {slack:.3g})")
        elif not (lo - slack <= x <= hi + slack):
            found.add(f"{where}: {n}'s impulse {x:+.4g} is outside its declared bound [{lo:.4g}, {hi:.4g}] "
                      f"(effort limit x {act.duration:g} s)")
    item["actuators"] = law
