"""The schedule as a :class:`~ollie_mb.problem.HybridProblem`: the one place that converts."""

from __future__ import annotations

from .spec import Liftoff, PhaseKnot, Touchdown


def _knot_of(ref):
    from ..problem import Knot

    if ref is None:
        return None
    if isinstance(ref, PhaseKnot):
        return Knot(ref.knot, ref.phase)
    return Knot(ref)


def _quantity_of(item):
    from ..problem import Quantity as Q

    if item.joint is None and item.frame is None:
        return None
    return Q(joint=item.joint, derivative=item.derivative, frame=item.frame, axis=item.axis)


def to_problem(schedule):
    """The :class:`~ollie_mb.problem.HybridProblem` a validated schedule states (its model, values and file)."""
    from .. import problem as P

    spec = schedule.spec
    joints = {
        n: P.JointLimits(control=js.control, position=js.position, velocity=js.velocity, acceleration=js.acceleration,
                         effort=js.effort,
                         torque_speed=None if js.torque_speed is None else P.TorqueSpeed(js.torque_speed.stall, js.torque_speed.free_speed))
        for n, js in spec.joints.items()
    }
    limits = tuple(P.ActuatorLimit(n, tuple(a.joints), a.effort, a.rate, a.power, tuple(a.phases),
                                   None if a.weights is None else tuple(a.weights))
                   for n, a in spec.actuator_limits.items())
    contacts = {n: P.Contact(p.frame, p.height, tuple(p.normal), p.mu, p.facets, p.radius, p.surface_frame, p.bilateral,
                           None if p.along is None else tuple(p.along)) for n, p in spec.points.items()}
    phases, events = [], []
    for ph in spec.phases:
        friction = {c: P.Friction(f) if isinstance(f, str) else P.Friction("slide", tuple(f.slide))
                    for c, f in ph.friction.items()}
        phases.append(P.Phase(ph.name, tuple(ph.contacts), ph.knots, ph.step, ph.duration,
                              None if ph.clearance is None else tuple(ph.clearance), dict(ph.guess), friction,
                              {n: tuple(r) for n, r in ph.position.items()}))
        tds = [ev for ev in ph.enter if isinstance(ev, Touchdown)]
        td = tds[0] if tds else None  # the striking point; the others land with it (plastically)
        lifts = tuple(ev.liftoff for ev in ph.enter if isinstance(ev, Liftoff))
        if td is None and not lifts:
            continue
        impact = None
        if td is not None:
            acts = {n: (P.ImpactActuator(a) if isinstance(a, str) else P.ImpactActuator(a.law, a.duration))
                    for ev in reversed(tds) for n, a in ev.actuators.items()}
            fr = td.friction
            impact = P.Impact(td.touchdown, td.law, td.restitution, td.joint, acts,
                              None if fr is None else P.Friction(fr) if isinstance(fr, str) else P.Friction("slide", tuple(fr.slide)),
                              together=tuple(ev.touchdown for ev in tds[1:]))
        events.append(P.Event(ph.name, impact, lifts))
    constraints = tuple(P.KnotBound(_quantity_of(c), _knot_of(c.at), *c.bounds(), index=i)
                        for i, c in enumerate(spec.constraints))
    design = tuple(P.DesignBound(c.expr, *c.bounds(), index=i) for i, c in enumerate(spec.design_constraints))
    terms = tuple(P.Term(t.term, t.weight, _quantity_of(t), _knot_of(t.at), t.design) for t in spec.objective)
    report = {n: P.ReportItem(_quantity_of(r), _knot_of(r.at), r.phase_start) for n, r in spec.report.items()}
    so = spec.solver
    solver = P.SolverOptions(**so.model_dump())
    return P.HybridProblem(
        model=schedule.model, phases=tuple(phases), joints=joints, contacts=contacts, events=tuple(events),
        initial=P.Boundary(spec.initial.position, spec.initial.velocity, spec.initial.acceleration),
        final=P.Boundary(spec.final.position, spec.final.velocity, spec.final.acceleration),
        constraints=constraints, design_constraints=design, terms=terms, report=report, actuator_limits=limits,
        rule=spec.transcription.rule, contact_projection=spec.transcription.contact_projection, solver=solver, name=spec.name, parameters=dict(schedule.parameters),
        source=(str(schedule.path), schedule.sha256), origin=schedule)
