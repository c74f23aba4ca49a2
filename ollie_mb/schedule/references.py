"""Checks of a validated schedule against itself and its model: names, transitions, requirements."""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import ScheduleError, did_you_mean
from .spec import JointSpec, PhaseKnot, ScheduleSpec, Touchdown


class RequestRefused(ScheduleError):
    """A request the schedule declares it cannot meet (``requires:``): refused before solving."""


def check_requirements(spec: ScheduleSpec, path: Path, written=None) -> None:
    """Raise :class:`RequestRefused` naming the first ``requires`` entry the values do not meet."""
    for i, req in enumerate(spec.requires):
        lo = -math.inf if req.min is None else req.min
        hi = math.inf if req.max is None else req.max
        if not lo <= req.value <= hi:
            src = ""
            if isinstance(written, list) and i < len(written) and isinstance(written[i], dict):
                src = f" ('{written[i].get('value')}')"
            bound = f"below the minimum {lo:.4g}" if req.value < lo else f"above the maximum {hi:.4g}"
            raise RequestRefused(f"{path}: requires[{i}]: value {req.value:.4g}{src} is {bound}: {req.message}")


def resolve_knot(spec: ScheduleSpec, ref) -> int:
    """Global knot index (0-based, phases laid end to end) of a knot reference
    (:func:`ollie_mb.problem.knot_index`: ``middle`` is knot ``T // 2`` of the whole
    trajectory, the paper's ``y_{T/2}``; a phase reference counts inside the phase)."""
    from ..problem import knot_index

    if isinstance(ref, PhaseKnot):
        return knot_index(spec.phases, ref.knot, ref.phase)
    return knot_index(spec.phases, ref)


def duplicate_problems(spec: ScheduleSpec) -> list[str]:
    """A name listed twice where each may appear once: a contact (its force would be split in two), a
    clearance point, a point in one transition's events; two contacts of a phase on one frame."""
    problems: list[str] = []

    def once(items, where: str, what: str):
        seen: dict = {}
        for j, x in enumerate(items):
            if x in seen:
                problems.append(f"{where}[{j}]: '{x}' is listed twice (also at {where}[{seen[x]}]); expected each {what} once")
            else:
                seen.setdefault(x, j)

    for i, ph in enumerate(spec.phases):
        where = f"phases[{i}]"
        once(ph.contacts, f"{where}.contacts", "contact")
        once(ph.clearance or [], f"{where}.clearance", "point")
        events = [ev.touchdown if isinstance(ev, Touchdown) else ev.liftoff for ev in ph.enter]
        once(events, f"{where}.enter", "point (one event per point and transition)")
        frames: dict = {}
        for j, c in enumerate(dict.fromkeys(ph.contacts)):
            p = spec.points.get(c)
            if p is None:
                continue
            if p.frame in frames:
                problems.append(f"{where}.contacts: '{frames[p.frame]}' and '{c}' are both the frame '{p.frame}'; "
                                f"expected contacts at distinct frames")
            frames.setdefault(p.frame, c)
    return problems


def check_references(spec: ScheduleSpec, model) -> list[str]:
    """Every name the schedule uses must exist: frames and joints in the model,
    points, phases; transitions must agree with the change of contacts.  The problems, one line each, in
    the order of the schedule's sections."""
    r = _References(spec, model)
    r.model_and_joints()
    r.points()
    r.problems += duplicate_problems(spec)
    r.phases()
    r.conditions()
    r.quantities()
    from ..schedule_report import check_figures

    return r.problems + check_figures(spec)


class _References:
    """The names a schedule's sections use, each looked up in the model or the schedule; ``problems`` the
    lines of those that are not there (or disagree)."""

    def __init__(self, spec: ScheduleSpec, model):
        self.spec, self.model, self.m = spec, model, model.pinocchio
        self.frames = set(model.frame_names)
        self.joints = list(model.joint_names)
        self.phase_names = [p.name for p in spec.phases]
        self.problems: list[str] = []

    # --- look-ups, each adding its problem ------------------------------------
    def joint_ok(self, name, where) -> bool:
        if name not in self.joints:
            self.problems.append(f"{where}: the model {self.model.path.name} has no joint '{name}'"
                                 f"{did_you_mean(name, self.joints)}; its joints: {', '.join(self.joints)}")
            return False
        return True

    def point_ok(self, name, where) -> bool:
        points = self.spec.points
        if name not in points:
            declared = (f"expected one of the declared points: {', '.join(points)}" if points else
                        "the schedule declares no points (points: {NAME: {frame: FRAME, height: H}})")
            self.problems.append(f"{where}: no point '{name}'{did_you_mean(name, points)}; {declared}")
            return False
        return True

    def frame_problem(self, name, where) -> str:
        hint = did_you_mean(name, self.frames)
        listed = "" if hint else f"; its frames: {', '.join(f for f in self.model.frame_names if f != 'universe')}"
        return f"{where}: the model {self.model.path.name} has no frame '{name}'{hint}{listed}"

    def quantity_ok(self, q, where) -> None:
        if q.joint is not None:
            self.joint_ok(q.joint, f"{where}.joint")
        if q.frame is not None and q.frame not in self.frames:
            self.problems.append(self.frame_problem(q.frame, f"{where}.frame"))
        if q.at is not None:
            try:
                resolve_knot(self.spec, q.at)
            except ValueError as exc:
                self.problems.append(f"{where}.at: {exc}")

    def design_ok(self, text, where) -> None:
        from ..design import design_expression

        design = getattr(self.model, "design", None)
        try:
            design_expression(text, {n: 1.0 for n in (list(design.names) if design is not None else [])})
        except (ValueError, ZeroDivisionError) as exc:
            self.problems.append(f"{where}: {exc}")

    # --- the sections -----------------------------------------------------------
    def model_and_joints(self) -> None:
        """One coordinate per velocity; the joints named by ``joints:``, the actuator limits and the phases'
        position bounds; each actuator limit's joints actuated, its phases declared, one weight per joint."""
        spec, m, problems = self.spec, self.m, self.problems
        if m.nq != m.nv:
            problems.append(f"model: {self.model.path.name} has nq={m.nq} != nv={m.nv}; only models with one "
                            f"coordinate per velocity are supported")
        for jn in spec.joints:
            self.joint_ok(jn, f"joints.{jn}")
        for an, al in spec.actuator_limits.items():
            for i, jn in enumerate(al.joints):
                if self.joint_ok(jn, f"actuator_limits.{an}.joints[{i}]") and (
                        jn not in spec.joints or spec.joints[jn].control is None):
                    problems.append(f"actuator_limits.{an}.joints[{i}]: joint '{jn}' has no actuator (its effort is "
                                    f"zero); expected joints.{jn}.control: acceleration or effort")
            for i, pn in enumerate(al.phases):
                if pn not in self.phase_names:
                    problems.append(f"actuator_limits.{an}.phases[{i}]: no phase '{pn}'"
                                    f"{did_you_mean(pn, self.phase_names)}; phases: {', '.join(self.phase_names)}")
            if al.weights is not None and len(al.weights) != len(al.joints):
                problems.append(f"actuator_limits.{an}.weights: expected one per joint ({len(al.joints)}); found "
                                f"{len(al.weights)}")
        for i, ph in enumerate(spec.phases):
            for jn in ph.position:
                self.joint_ok(jn, f"phases[{i}].position.{jn}")

    def points(self) -> None:
        """Each point's frame (and its surface's frame) in the model, on a moving body, the surface on another
        body than the point; a rolling disc only on a world surface."""
        m, frames, name = self.m, self.frames, self.model.path.name
        for pn, p in self.spec.points.items():
            if p.frame not in frames:
                self.problems.append(self.frame_problem(p.frame, f"points.{pn}.frame"))
            elif m.frames[m.getFrameId(p.frame)].parentJoint == 0:
                self.problems.append(f"points.{pn}.frame: '{p.frame}' is fixed to the world (no joint of {name} "
                                     f"moves it), so it cannot touch or leave the ground; expected a frame on a moving body")
            if p.surface_frame is not None and p.surface_frame not in frames:
                self.problems.append(self.frame_problem(p.surface_frame, f"points.{pn}.surface_frame"))
            elif p.surface_frame is not None and p.frame in frames and (
                    m.frames[m.getFrameId(p.surface_frame)].parentJoint == m.frames[m.getFrameId(p.frame)].parentJoint):
                self.problems.append(f"points.{pn}.surface_frame: '{p.surface_frame}' is on the same body as '{p.frame}' "
                                     f"(no joint of {name} moves one against the other); expected a frame on another body")
            if p.surface_frame is not None and p.radius:
                self.problems.append(f"points.{pn}.radius: a rolling disc rolls on a world surface; found radius "
                                     f"{p.radius} with surface_frame '{p.surface_frame}'")

    def phases(self) -> None:
        """Unique phase names; each phase's contacts, clearance points, guesses and friction; its transition."""
        names = self.phase_names
        for i, n in enumerate(names):
            if names.index(n) != i:
                self.problems.append(f"phases[{i}].name: '{n}' is used by phases[{names.index(n)}] too; phase names "
                                     f"must be unique")
        prev: set[str] = set()
        for i, ph in enumerate(self.spec.phases):
            where = f"phases[{i}]"
            for j, c in enumerate(ph.contacts):
                self.point_ok(c, f"{where}.contacts[{j}]")
            for j, c in enumerate(ph.clearance or []):
                self.point_ok(c, f"{where}.clearance[{j}]")
            for gn in ph.guess:
                self.joint_ok(gn, f"{where}.guess.{gn}")
            self.friction(ph, where)
            cur = set(ph.contacts)
            if i == 0 and ph.enter:
                self.problems.append(f"{where}.enter: the first phase has no transition into it; found "
                                     f"{len(ph.enter)} event(s)")
            if i > 0:
                self.transition(i, ph, prev, cur)
            prev = cur

    def friction(self, ph, where) -> None:
        """Friction only at the phase's contacts, with a coefficient, under the trapezoidal rule."""
        tr = self.spec.transcription
        for c, fr in ph.friction.items():
            law = fr if isinstance(fr, str) else "slide"
            if c not in ph.contacts:
                self.problems.append(f"{where}.friction.{c}: '{c}' is not a contact of the phase "
                                     f"({', '.join(ph.contacts) or 'none'}); expected friction for its active contacts")
            elif law != "frictionless" and self.spec.points[c].mu is None:
                self.problems.append(f"{where}.friction.{c}: {law} needs a friction coefficient; expected "
                                     f"points.{c}.mu (e.g. mu: 0.8)")
            elif law != "frictionless" and (tr.rule != "trapezoidal" or tr.contact_projection):
                self.problems.append(f"{where}.friction.{c}: {law} is transcribed for the trapezoidal rule without "
                                     f"contact_projection; expected transcription.rule: trapezoidal (found {tr.rule}"
                                     + (", contact_projection: true" if tr.contact_projection else "") + ")")

    def transition(self, i: int, ph, prev: set, cur: set) -> None:
        """The events entering phase ``i`` against the change of contacts from ``prev`` to ``cur``."""
        where, touched, lifted = f"phases[{i}]", set(), set()
        for j, ev in enumerate(ph.enter):
            w = f"{where}.enter[{j}]"
            if isinstance(ev, Touchdown):
                if self.point_ok(ev.touchdown, f"{w}.touchdown"):
                    self.touchdown(ev, w, i, prev, cur)
                touched.add(ev.touchdown)  # an unknown point is reported once: not again as an undeclared landing
            else:
                if self.point_ok(ev.liftoff, f"{w}.liftoff") and (ev.liftoff not in prev or ev.liftoff in cur):
                    self.problems.append(f"{w}.liftoff: '{ev.liftoff}' must be a contact of phases[{i - 1}] and not "
                                         f"of this phase")
                lifted.add(ev.liftoff)
        self.together(ph, where, cur)
        for c in sorted(cur - prev - touched):
            self.problems.append(f"{where}.contacts: '{c}' is not in contact in phases[{i - 1}]; declare how it "
                                 f"lands: enter: [{{touchdown: {c}}}]")
        for c in sorted(prev - cur - lifted):
            self.problems.append(f"{where}.contacts: '{c}' leaves the ground; declare enter: [{{liftoff: {c}}}]")

    def touchdown(self, ev, w: str, i: int, prev: set, cur: set) -> None:
        """A declared point landing: not already down, plastic if it stays, its joint known, its actuators'
        laws."""
        if ev.touchdown in prev:
            self.problems.append(f"{w}.touchdown: '{ev.touchdown}' is already in contact in phases[{i - 1}]")
        if ev.touchdown in cur and ev.restitution != 0:
            self.problems.append(f"{w}.restitution: '{ev.touchdown}' stays in contact in this phase, so it must land "
                                 f"plastically (0); found {ev.restitution:g}")
        if ev.law == "guard" and ev.joint is not None:
            self.joint_ok(ev.joint, f"{w}.joint")
        if ev.law == "newton" and ev.joint is not None and ev.joint not in self.joints:
            self.joint_ok(ev.joint, f"{w}.joint")
        self.problems += impact_actuator_problems(self.spec, ev, w, prev & cur)

    def together(self, ph, where: str, cur: set) -> None:
        """Several points landing at one instant: each plastically under Newton's law, each staying down, one
        actuator law per joint."""
        tds = [(j, ev) for j, ev in enumerate(ph.enter) if isinstance(ev, Touchdown)]
        if len(tds) <= 1:
            return
        for j, ev in tds:
            w = f"{where}.enter[{j}]"
            if ev.law != "newton" or ev.restitution != 0:
                self.problems.append(f"{w}: '{ev.touchdown}' lands together with {len(tds) - 1} other point(s), so it "
                                     f"must land plastically under Newton's law (law: newton, restitution: 0); found "
                                     f"law {ev.law}, restitution {ev.restitution:g}")
            elif ev.touchdown not in cur:
                self.problems.append(f"{w}.touchdown: '{ev.touchdown}' lands together with other points, so it must "
                                     f"stay in contact in this phase; expected it in contacts")
        seen = {}
        for j, ev in tds:
            for jn, a in ev.actuators.items():
                if jn in seen and seen[jn][1] != a:
                    self.problems.append(f"{where}.enter[{j}].actuators.{jn}: {a!r} differs from enter[{seen[jn][0]}]'s "
                                         f"{seen[jn][1]!r} at the same impact")
                seen.setdefault(jn, (j, a))

    def conditions(self) -> None:
        """Initial and final values within their joints' bounds; knot constraints the bounds allow."""
        spec = self.spec
        for section in ("initial", "final"):
            b = getattr(spec, section)
            for kind in ("position", "velocity", "acceleration"):
                for jn, val in getattr(b, kind).items():
                    if self.joint_ok(jn, f"{section}.{kind}.{jn}"):
                        bounds = getattr(spec.joints[jn], kind) if jn in spec.joints else None
                        if bounds is not None and not bounds[0] <= val <= bounds[1]:
                            self.problems.append(f"{section}.{kind}.{jn}: {val:g} is outside joints.{jn}.{kind} "
                                                 f"[{bounds[0]:g}, {bounds[1]:g}]; expected a value within the bounds")
        for i, c in enumerate(spec.constraints):
            if c.joint is None or c.joint not in spec.joints:
                continue
            kind = "velocity" if c.derivative else "position"
            bounds = getattr(spec.joints[c.joint], kind)
            lo, hi = (c.equals, c.equals) if c.equals is not None else (c.min, c.max)
            if bounds is not None and ((lo is not None and lo > bounds[1]) or (hi is not None and hi < bounds[0])):
                asked = (f"= {c.equals:g}" if c.equals is not None else
                         " and ".join(t for t in (c.min is not None and f">= {c.min:g}", c.max is not None and f"<= {c.max:g}") if t))
                self.problems.append(f"constraints[{i}]: asks {c.joint} {asked}, outside joints.{c.joint}.{kind} "
                                     f"[{bounds[0]:g}, {bounds[1]:g}]; expected a value the bounds allow")

    def quantities(self) -> None:
        """The quantities named by the constraints, the objective's terms, the design constraints and the
        report."""
        spec, names = self.spec, self.phase_names
        for i, c in enumerate(spec.constraints):
            self.quantity_ok(c, f"constraints[{i}]")
        for i, t in enumerate(spec.objective):
            if t.term in ("maximize", "minimize") and t.design is not None:
                self.design_ok(t.design, f"objective[{i}].design")
            elif t.term in ("maximize", "minimize"):
                self.quantity_ok(t, f"objective[{i}]")
        for i, c in enumerate(spec.design_constraints):
            self.design_ok(c.expr, f"design_constraints[{i}].expr")
        for name, r in spec.report.items():
            if r.phase_start is None:
                self.quantity_ok(r, f"report.{name}")
            elif r.phase_start not in names:
                self.problems.append(f"report.{name}.phase_start: no phase '{r.phase_start}'"
                                     f"{did_you_mean(r.phase_start, names)}; phases: {', '.join(names)}")


def torque_limited(js: JointSpec) -> bool:
    """True when the joint's effort is bounded (``effort`` or ``torque_speed``)."""
    return js.effort is not None or js.torque_speed is not None


def impact_actuator_problems(spec: ScheduleSpec, ev: Touchdown, where: str, stay: set[str]) -> list[str]:
    """What is wrong with a touchdown's actuator declarations (and the guard's scope)."""
    problems = []
    controlled = [n for n, js in spec.joints.items() if js.control == "acceleration"]
    for jn in ev.actuators:
        if jn not in controlled:
            problems.append(f"{where}.actuators.{jn}: '{jn}' is not a motion-controlled joint{did_you_mean(jn, controlled)}; "
                            f"expected one of: {', '.join(controlled) or '(none: no joint has control: acceleration)'}")
    if ev.law == "guard":
        if stay:
            problems.append(f"{where}.law: guard changes only v[{ev.joint}] and keeps every other velocity, so it cannot keep "
                            f"{', '.join(sorted(stay))} (staying down through the impact) at rest on the ground; "
                            f"expected law: newton here (it zeroes the staying contacts' normal velocity)")
        for jn in controlled:
            act, declared = ev.actuator(jn)
            if declared and act.law == "free":
                problems.append(f"{where}.actuators.{jn}: the guard keeps v[{jn}] (hold); found free; expected law: newton for a free actuator")
            elif torque_limited(spec.joints[jn]):
                problems.append(f"{where}.law: guard keeps v[{jn}] by an unbounded impulse, but joints.{jn} is torque-limited; "
                                f"expected law: newton with actuators: {{{jn}: free}} or {{{jn}: {{law: hold, duration: S}}}}")
        return problems
    for jn in controlled:
        act, declared = ev.actuator(jn)
        limited = torque_limited(spec.joints[jn])
        if act.law == "hold" and act.duration is None and limited:
            found = "hold with no duration" if declared else "nothing (the default is an unbounded hold)"
            problems.append(f"{where}.actuators.{jn}: joints.{jn} is torque-limited, so it cannot take an unbounded impulse at the "
                            f"impact; found {found}; expected {jn}: free or {jn}: {{law: hold, duration: S}} "
                            f"(impulse <= effort limit x S)")
        if act.law == "hold" and act.duration is not None and not limited:
            problems.append(f"{where}.actuators.{jn}.duration: a bounded hold needs an effort limit on joints.{jn} "
                            f"(effort or torque_speed); found none")
    return problems
