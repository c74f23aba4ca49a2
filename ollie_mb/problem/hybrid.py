"""The whole problem: :class:`HybridProblem` and the solver's options it carries."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal, Mapping

from ..errors import ScheduleError
from .base import frozen_map
from .contacts import Contact
from .events import Event
from .goals import Boundary, DesignBound, KnotBound, ReportItem, Term
from .joints import ActuatorLimit, JointLimits
from .phases import Knot, Phase, knot_index


@dataclass(frozen=True)
class SolverOptions:
    """IPOPT's options and how a cold solve starts (``cold``: the default guess; ``coarse``: first the same
    problem with ``coarse_knots`` knots in its longest phase, at most ``coarse_max_iter`` iterations; a fine
    solve after a failed coarse one gets at most ``coarse_fail_iter``, 0: none; ``coarse_retry_knots``: a
    second coarse grid tried when the first fails, started from the first grid's last iterate
    (``coarse_retry_from`` ``first_grid``) or from the default guess (``guess``), and taking over from the first
    grid at its iteration ``coarse_retry_after`` (0: never) when its largest violation is still above
    ``coarse_retry_violation``).  ``max_wall_time`` in s."""

    max_iter: int = 1000
    tol: float = 1e-8
    linear_solver: str = "mumps"
    print_level: int = 0
    max_wall_time: float = 300.0
    options: Mapping[str, object] = field(default_factory=dict)
    start: Literal["cold", "coarse"] = "cold"
    coarse_knots: int = 20
    coarse_max_iter: int = 200
    coarse_fail_iter: int = 150
    coarse_retry_knots: int = 0  # a second coarse grid (knots in the longest phase), solved only when the first fails
    coarse_retry_from: Literal["first_grid", "guess"] = "first_grid"  # the retry grid's start
    coarse_retry_after: int = 0  # the first grid gives way to the retry grid at this iteration (0: never) ...
    coarse_retry_violation: float = 0.5  # ... when its largest violation (the NLP's units) is still above this

    def __post_init__(self):
        object.__setattr__(self, "options", frozen_map(self.options))


@dataclass(frozen=True)
class HybridProblem:
    """One hybrid trajectory problem (see the module docstring for frames and units).

    ``model``: the :class:`~ollie_mb.model.Model` (its design variables, if any, are decision
    variables).  ``joints``: limits by joint name (a joint not listed is free and unbounded).
    ``contacts``: by name.  ``phases``: in order.  ``events``: what starts a phase (by its name).
    ``rule``: the integration rule (``euler``, ``trapezoidal``, ``hermite_simpson``).
    ``contact_projection``: for the ``trapezoidal`` rule (which holds active contacts at acceleration level), hold
    them at position and velocity level at every knot too, each interval's update projected back onto the
    contacts (:mod:`ollie_mb.transcription.contacts`); no drift off the contacts in the written knots.
    ``parameters``: the values the problem was made with (reported); ``origin``: the
    :class:`~ollie_mb.schedule.Schedule` it came from, or None (never read by the transcription).
    """

    model: object
    phases: tuple[Phase, ...]
    joints: Mapping[str, JointLimits] = field(default_factory=dict)
    contacts: Mapping[str, Contact] = field(default_factory=dict)
    events: tuple[Event, ...] = ()
    initial: Boundary = Boundary()
    final: Boundary = Boundary()
    constraints: tuple[KnotBound, ...] = ()
    design_constraints: tuple[DesignBound, ...] = ()
    terms: tuple[Term, ...] = (Term("effort"),)
    report: Mapping[str, ReportItem] = field(default_factory=dict)
    actuator_limits: tuple[ActuatorLimit, ...] = ()
    rule: str = "trapezoidal"
    contact_projection: bool = False
    solver: SolverOptions = SolverOptions()
    name: str = "problem"
    parameters: Mapping[str, object] = field(default_factory=dict)
    source: tuple[str, str] | None = None  # (path, sha256) of the file it came from
    origin: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        for f in ("phases", "events", "constraints", "design_constraints", "terms", "actuator_limits"):
            object.__setattr__(self, f, tuple(getattr(self, f)))
        for f in ("joints", "contacts", "report", "parameters"):
            object.__setattr__(self, f, frozen_map(getattr(self, f)))
        problems = self.problems()
        if problems:
            raise ScheduleError(f"problem '{self.name}': " + "; ".join(problems))

    # --- checks ------------------------------------------------------------
    def problems(self) -> list[str]:
        """What makes the problem inconsistent (names that do not exist, events that do not match, laws
        transcribed only for some rules), one line each (:mod:`ollie_mb.problem.checks`)."""
        from .checks import consistency

        return consistency(self)

    # --- reading it ----------------------------------------------------------
    @property
    def total_knots(self) -> int:
        return sum(p.knots for p in self.phases)

    def event(self, phase: int) -> Event:
        """The event that starts phase number ``phase`` (an empty one when it is entered smoothly)."""
        name = self.phases[phase].name
        return next((ev for ev in self.events if ev.phase == name), Event(name))

    def held_through(self, phase: int) -> list[str]:
        """The contacts held at zero normal velocity through the impact into phase number ``phase``, beside its
        striking point: those of the previous phase that stay, then the points that land together with it (in
        this order everywhere: the impulses' order after the striking point's)."""
        prev, cur = self.phases[phase - 1].contacts, self.phases[phase].contacts
        impact = self.event(phase).impact
        return [c for c in prev if c in cur] + list(impact.together if impact is not None else ())

    @property
    def controlled_joints(self) -> list[str]:
        """Names of the motion-controlled joints, in the order of ``joints``."""
        return [n for n, js in self.joints.items() if js.controlled]

    @property
    def force_controlled_joints(self) -> list[str]:
        """Names of the force-controlled joints (their efforts are controls), in the order of ``joints``."""
        return [n for n, js in self.joints.items() if js.force_controlled]

    def controlled_split(self) -> tuple[list[int], list[int]]:
        """``(controlled, free)``: the model's velocity indices of the motion-controlled joints (ascending)
        and of every other coordinate (ascending)."""
        controlled = sorted(self.model.joint_index(n) for n in self.controlled_joints)
        return controlled, [i for i in range(self.model.nv) if i not in controlled]

    def knot(self, ref: Knot) -> int:
        """Global index (0-based, phases laid end to end) of a :class:`Knot`; ValueError outside the grid."""
        return knot_index(self.phases, ref.index, ref.phase)

    def frames_used(self) -> list[str]:
        """Every model frame the problem refers to (contacts, constraints, terms), once each."""
        frames = [p.frame for p in self.contacts.values()]
        frames += [p.surface_frame for p in self.contacts.values() if p.surface_frame]
        frames += [c.quantity.frame for c in self.constraints if c.quantity.frame]
        frames += [t.quantity.frame for t in self.terms if t.quantity is not None and t.quantity.frame]
        return list(dict.fromkeys(frames))

    def all_parameters(self) -> dict:
        """The model's arguments, the problem's parameters and ``g`` (m/s^2), by name."""
        out = dict(getattr(self.model, "args", {}) or {})
        out.update(self.parameters)
        out["g"] = self.model.gravity
        return out

    def impact_law(self) -> str | None:
        """The law of the first impact with restitution > 0 (None without one)."""
        laws = [ev.impact.law for ev in self.events if ev.impact is not None and ev.impact.restitution > 0]
        return laws[0] if laws else None

    # --- variants --------------------------------------------------------------
    def replace(self, **changes) -> "HybridProblem":
        """A copy with some fields changed (:func:`dataclasses.replace`)."""
        return replace(self, **changes)

    def coarsened(self, knots: int) -> "HybridProblem | None":
        """The same problem with at most ``knots`` knots in its longest phase (others in proportion, at least 3;
        step bounds widened by the ratio of the intervals, so the phase durations allowed are the same).
        None when it is already that coarse."""
        longest = max(ph.knots for ph in self.phases)
        if longest <= knots:
            return None
        ratio = knots / longest
        phases = []
        for ph in self.phases:
            n = max(3, int(round(ph.knots * ratio)))
            step = ph.step
            if step is not None:
                widen = (ph.knots - 1) / (n - 1)
                step = (step[0] * widen, step[1] * widen)
            phases.append(replace(ph, knots=n, step=step))
        return replace(self, phases=tuple(phases))


def as_problem(obj) -> HybridProblem:
    """``obj`` itself when it is a :class:`HybridProblem`, else ``obj.to_problem()`` (a schedule: the front ends,
    ``ollie_mb.solve`` and the CLI, read a schedule file into one)."""
    if isinstance(obj, HybridProblem):
        return obj
    to_problem = getattr(obj, "to_problem", None)
    if to_problem is None:
        raise TypeError(f"expected a HybridProblem, a Schedule (ollie_mb.load_schedule) or a schedule file's path; "
                        f"found {type(obj).__name__} {_short_repr(obj)}")
    return to_problem()


def _short_repr(obj) -> str:
    text = repr(obj)
    return text if len(text) <= 60 else text[:57] + "..."
