"""The consistency of a :class:`~ollie_mb.problem.HybridProblem`: each check a function of the problem that
returns its problems, one line each, in the order :func:`consistency` runs them."""

from __future__ import annotations

import math


def consistency(pb) -> list[str]:
    """Every problem of ``pb``: phases, friction, the rules' limits, events, new contacts, actuators."""
    return (_phases(pb) + _impact_friction(pb) + _rule_limits(pb) + _events(pb) + _new_contacts(pb)
            + _actuator_limits(pb) + _impact_actuators(pb))


def _phases(pb) -> list[str]:
    """At least one phase, unique names; each phase's contacts, knots, position bounds and friction."""
    out, names = [], [p.name for p in pb.phases]
    if not pb.phases:
        out.append("expected at least one phase")
    if len(set(names)) != len(names):
        out.append(f"phase names must be unique; found {', '.join(names)}")
    for ph in pb.phases:
        for c in ph.contacts + (ph.clearance or ()):
            if c not in pb.contacts:
                out.append(f"phase '{ph.name}': no contact '{c}'; contacts: {', '.join(pb.contacts) or 'none'}")
        if ph.knots < 2:
            out.append(f"phase '{ph.name}': expected at least 2 knots; found {ph.knots}")
        for n, (lo, hi) in ph.position.items():
            if n not in pb.model.joint_names:
                out.append(f"phase '{ph.name}': position.{n}: the model has no joint '{n}'")
            elif not lo <= hi:
                out.append(f"phase '{ph.name}': position.{n}: expected [lower, upper]; found [{lo:g}, {hi:g}]")
        out += _phase_friction(pb, ph)
    return out


def _phase_friction(pb, ph) -> list[str]:
    """Friction only at the phase's active contacts, with a coefficient, a sliding direction along the surface,
    under the trapezoidal rule without contact projection."""
    out = []
    for c, fr in ph.friction.items():
        where = f"phase '{ph.name}': friction.{c}"
        if c not in ph.contacts:
            out.append(f"{where}: '{c}' is not an active contact of the phase ({', '.join(ph.contacts) or 'none'})")
            continue
        if pb.contacts[c].mu is None:
            out.append(f"{where}: {fr.law} needs the contact's friction coefficient; give contact '{c}' a mu")
        if fr.direction is not None:
            n, d = pb.contacts[c].normal, fr.direction
            along = sum(a * b for a, b in zip(n, d))
            if math.sqrt(max(sum(x * x for x in d) - along * along, 0.0)) < 1e-9 * math.sqrt(sum(x * x for x in d)):
                out.append(f"{where}: direction {list(d)} is along the surface's normal; expected a direction "
                           f"along the surface")
        if pb.rule != "trapezoidal" or pb.contact_projection:
            out.append(f"{where}: friction is transcribed for the trapezoidal rule without contact_projection "
                       f"(found rule {pb.rule}" + (", contact_projection" if pb.contact_projection else "")
                       + "); expected rule trapezoidal")
    return out


def _impact_friction(pb) -> list[str]:
    """Friction at an impact: under Newton's law, with a coefficient, under the trapezoidal rule."""
    out = []
    for ev in pb.events:
        imp = ev.impact
        if imp is not None and imp.friction is not None and imp.friction.law != "frictionless":
            where = f"event into '{ev.phase}': friction"
            if imp.law != "newton":
                out.append(f"{where}: friction at an impact is transcribed for law 'newton' (found '{imp.law}')")
            if imp.touchdown in pb.contacts and pb.contacts[imp.touchdown].mu is None:
                out.append(f"{where}: {imp.friction.law} needs the contact's friction coefficient; give contact "
                           f"'{imp.touchdown}' a mu")
            if pb.rule != "trapezoidal" or pb.contact_projection:
                out.append(f"{where}: friction is transcribed for the trapezoidal rule without contact_projection")
    return out


def _rule_limits(pb) -> list[str]:
    """What some rules or contacts do not transcribe: the torque term beside friction or tilted surfaces;
    effort control and tilted surfaces under Hermite-Simpson."""
    out = []
    plain = (all(c.vertical for c in pb.contacts.values()) and not any(ph.friction for ph in pb.phases)
             and not any(ev.impact is not None and ev.impact.friction is not None
                         and ev.impact.friction.law != "frictionless" for ev in pb.events))
    if not plain and any(t.kind == "torque" and t.weight != 0 for t in pb.terms):
        out.append("objective: the torque term is transcribed for frictionless contacts on horizontal ground; "
                   "expected the effort term (accelerations) where a contact has friction or a tilted surface")
    if pb.force_controlled_joints and pb.rule == "hermite_simpson":
        out.append(f"joints {', '.join(pb.force_controlled_joints)}: control effort is transcribed for the "
                   f"trapezoidal and euler rules; expected rule trapezoidal (found hermite_simpson)")
    if pb.rule == "hermite_simpson":
        tilted = [n for n, c in pb.contacts.items() if not c.vertical]
        if tilted:
            out.append(f"contacts {', '.join(tilted)}: a surface whose normal is not +z is transcribed for the "
                       f"trapezoidal and euler rules; expected rule trapezoidal (found hermite_simpson)")
    return out


def _events(pb) -> list[str]:
    """Each event into a phase that exists and is not the first, its points contacts, one event per phase."""
    out, names = [], [p.name for p in pb.phases]
    for ev in pb.events:
        if ev.phase not in names:
            out.append(f"event: no phase '{ev.phase}'; phases: {', '.join(names)}")
        elif names.index(ev.phase) == 0:
            out.append(f"event: the first phase '{ev.phase}' has no transition into it")
        for c in ev.liftoffs + (ev.impact.landing if ev.impact else ()):
            if c not in pb.contacts:
                out.append(f"event into '{ev.phase}': no contact '{c}'")
    if len({ev.phase for ev in pb.events}) != len(pb.events):
        out.append("at most one event per phase")
    return out


def _new_contacts(pb) -> list[str]:
    """A contact that starts with a phase lands at its impact."""
    out = []
    for i in range(1, len(pb.phases)):
        impact = pb.event(i).impact
        landing = impact.landing if impact is not None else ()
        for c in pb.phases[i].contacts:
            if c not in pb.phases[i - 1].contacts and c not in landing:
                out.append(f"phase '{pb.phases[i].name}': contact '{c}' is not in contact in the phase before and "
                           f"does not land at its impact; expected it as the touchdown or among its together points")
    return out


def _actuator_limits(pb) -> list[str]:
    """Each actuator limit over actuated joints and existing phases."""
    out, names = [], [p.name for p in pb.phases]
    actuated = pb.controlled_joints + pb.force_controlled_joints
    for al in pb.actuator_limits:
        for n in al.joints:
            if n not in actuated:
                out.append(f"actuator limit '{al.name}': joint '{n}' has no actuator (its effort is zero); "
                           f"expected a joint with control: acceleration or effort; actuated: "
                           f"{', '.join(actuated) or 'none'}")
        for pn in al.phases:
            if pn not in names:
                out.append(f"actuator limit '{al.name}': no phase '{pn}'; phases: {', '.join(names)}")
    return out


def _impact_actuators(pb) -> list[str]:
    """An effort-limited joint cannot give an unbounded impulse: no plain hold at an impact."""
    out = []
    for ev in pb.events:
        if ev.impact is None:
            continue
        for n in pb.controlled_joints:
            js, (act, _) = pb.joints[n], ev.impact.actuator(n)
            limited = js.effort is not None or js.torque_speed is not None
            if limited and act.law == "hold" and (act.duration is None or ev.impact.law == "guard"):
                out.append(f"event into '{ev.phase}': joint '{n}' is effort-limited, so it cannot hold through "
                           f"the impact by an unbounded impulse; expected ImpactActuator('free') or "
                           f"ImpactActuator('hold', duration=S) under law 'newton'")
    return out
