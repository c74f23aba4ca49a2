"""A hybrid trajectory problem, in Python: what the transcription, the guess and the solver take.

:class:`HybridProblem` says, for one model, which joints are motion-controlled
and how they are bounded, where the model may touch the ground (contacts), the
contact phases in order (active contacts, knots, time bounds), what happens
between two phases (events: an impact and its law, contacts lifting off), the
initial and final conditions, knot constraints, the objective's terms and the
solver's options.  Every piece is a frozen dataclass, constructible in Python;
a schedule file is one front end to it (:meth:`ollie_mb.schedule.Schedule.to_problem`).

Frames and units: positions in the world frame (z up, m), joint coordinates in
rad (revolute) or m (prismatic), velocities per s, accelerations per s^2,
forces in N, efforts in N m or N, impulses in N m s or N s, times in s.  The
surface under a contact is the plane ``normal . p = height`` (world frame; by
default the ground ``z = height``); a contact pushes along the normal (a normal
force >= 0) and, where a phase declares friction (:class:`Friction`: stick or
slide, with the contact's ``mu``), along the surface within the friction cone.

Nothing here knows what the model is: names are the model's joints and frames
and the problem's own contact and phase names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Literal, Mapping, Union

from .errors import ScheduleError

Range = tuple[float, float]
DEFAULT_STEP = (1e-4, 0.1)  # s: a phase's time-step bounds when it declares neither step nor duration
IMPULSE_TIME = 0.1  # s: impulses are scaled (NLP) and compared (verify) in units of total weight x this time


def _frozen_map(m) -> Mapping:
    return MappingProxyType(dict(m or {}))


@dataclass(frozen=True)
class TorqueSpeed:
    """Motor line ``|effort| <= stall * (1 - |velocity| / free_speed)`` (stall N m or N, free_speed rad/s or m/s)."""

    stall: float
    free_speed: float


@dataclass(frozen=True)
class JointLimits:
    """Bounds of one joint (its coordinate's units); ``control="acceleration"`` makes it motion-controlled,
    ``control="effort"`` force-controlled.

    A motion-controlled joint's acceleration is a control within ``acceleration``;
    its effort is whatever the motion needs, bounded by ``effort`` (``[lo, hi]``,
    N m or N) and/or ``torque_speed``.  A force-controlled joint's effort is the control, a decision
    variable within ``effort`` (finite at every instant: it never gives an impulse), and its motion is what
    the dynamics make of it, as a free joint's: the actuator of a closed chain (two legs on one platform), whose
    efforts the motion alone does not determine.  Other joints are free: their rows of the
    dynamics hold with zero effort.  ``None`` leaves a side unbounded.
    """

    control: Literal["acceleration", "effort"] | None = None
    position: Range | None = None
    velocity: Range | None = None
    acceleration: Range | None = None
    effort: Range | None = None
    torque_speed: TorqueSpeed | None = None

    @property
    def controlled(self) -> bool:
        return self.control == "acceleration"

    @property
    def force_controlled(self) -> bool:
        return self.control == "effort"


@dataclass(frozen=True)
class ActuatorLimit:
    """Limits on motion-controlled joints taken together (a single joint: its own), what a muscle group or a
    drive can give: ``effort`` bounds the sum of their efforts (N or N m), ``rate`` its rate of change (N/s or N
    m/s, between consecutive knots of a phase: the force a leg can develop per second), ``power`` the sum of
    their powers ``sum_j tau_j v_j`` (W: positive while the actuators do work on the motion), at the knots of
    ``phases`` (names; empty: every phase).  ``weights``: a coefficient per joint in the sums (default 1 each:
    ``[1, -1]`` bounds the difference of two legs' powers).  ``name`` labels the rows."""

    name: str
    joints: tuple[str, ...]
    effort: tuple[float, float] | None = None
    rate: tuple[float, float] | None = None
    power: tuple[float, float] | None = None
    phases: tuple[str, ...] = ()
    weights: tuple[float, ...] | None = None

    def __post_init__(self):
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "phases", tuple(self.phases))
        w = tuple(float(x) for x in (self.weights if self.weights is not None else [1.0] * len(self.joints)))
        if len(w) != len(self.joints) or not all(math.isfinite(x) for x in w):
            raise ScheduleError(f"actuator limit '{self.name}': weights: expected one finite number per joint "
                                f"({len(self.joints)}); found {list(self.weights)}")
        object.__setattr__(self, "weights", w)
        for f in ("effort", "rate", "power"):
            r = getattr(self, f)
            if r is not None:
                lo, hi = (float(x) for x in r)
                if not (lo <= hi) or math.isnan(lo) or math.isnan(hi):
                    raise ScheduleError(f"actuator limit '{self.name}': {f}: expected [lower, upper] with lower <= "
                                        f"upper; found {list(r)}")
                object.__setattr__(self, f, (lo, hi))
        if not self.joints:
            raise ScheduleError(f"actuator limit '{self.name}': joints: expected at least one joint")

    def applies(self, phase: str) -> bool:
        return not self.phases or phase in self.phases


@dataclass(frozen=True)
class Contact:
    """A point that may touch a surface: the model frame ``frame`` (its origin) and the plane it touches,
    ``normal . p = height`` (world frame; ``normal`` a unit vector out of the surface, normalised here;
    ``height`` in m: for the default normal +z the ground's height under the point).  A slope of angle a
    rising along +x through the origin: ``normal=(-sin a, 0, cos a), height=0``; a wall at x = 1 facing -x:
    ``normal=(-1, 0, 0), height=-1``.  ``mu``: the friction coefficient between the point and the surface
    (None: no friction can be declared for it).  ``facets``: the number of faces of the pyramid that stands
    for the friction cone where the point can slide in two directions (3-D; inscribed: it never allows more
    than the cone); in the plane the cone is exact (two rows).  ``radius`` (m): a wheel's, when ``frame`` is
    the centre of a wheel (on the wheel's link, so that it turns with it): the contact is then the wheel's
    point nearest the surface, ``radius`` from the centre against the normal, and sticking there is rolling
    without slipping (sliding, slipping).  ``surface_frame``: the model frame the plane is fixed to, for a
    contact between two bodies (a foot on a platform): then ``normal`` and ``height`` are in that frame
    (``normal . r = height``, ``r`` the point's position relative to the frame's origin in its axes), the
    plane moves with its body, and the contact force acts on both (equal and opposite).  None: the world.
    ``along``: ``(lo, hi)``, the patch of the plane the point may touch: its coordinate (m) along the surface's
    first tangent (world x projected on the plane; for a ``surface_frame`` with normal z, that frame's x), from
    the surface frame's origin (the world's), at every knot where it is active (a foot on a plank, not on
    the plank's plane beyond its end).  ``bilateral``: an idealisation, the surface holds the point on both sides (its normal force and impulses may
    be negative: the ground pulls, as a pin in a slot), without friction; reported beside every result."""

    frame: str
    height: float = 0.0
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    mu: float | None = None
    facets: int = 8
    radius: float = 0.0
    surface_frame: str | None = None
    bilateral: bool = False  # an idealisation: the surface holds the point on both sides (it can pull)
    along: tuple[float, float] | None = None  # where on its surface it may touch (m, along the first tangent)

    def __post_init__(self):
        n = tuple(float(x) for x in self.normal)
        norm = math.sqrt(sum(x * x for x in n)) if len(n) == 3 and all(map(math.isfinite, n)) else 0.0
        if len(n) != 3 or not norm > 1e-12:
            raise ScheduleError(f"contact at frame '{self.frame}': normal: expected a non-zero 3-vector; found {self.normal}")
        object.__setattr__(self, "normal", n if norm == 1.0 else tuple(x / norm for x in n))
        if self.mu is not None and not (math.isfinite(float(self.mu)) and float(self.mu) >= 0):
            raise ScheduleError(f"contact at frame '{self.frame}': mu: expected a friction coefficient >= 0; found {self.mu}")
        if not (math.isfinite(float(self.radius)) and float(self.radius) >= 0):
            raise ScheduleError(f"contact at frame '{self.frame}': radius: expected a wheel radius >= 0 m; found {self.radius}")
        if not isinstance(self.facets, int) or self.facets < 3:
            raise ScheduleError(f"contact at frame '{self.frame}': facets: expected an integer >= 3; found {self.facets}")
        if self.surface_frame is not None and self.radius:
            raise ScheduleError(f"contact at frame '{self.frame}': radius: a rolling disc rolls on a world surface; "
                                f"found radius {self.radius} with surface_frame '{self.surface_frame}'")
        if self.along is not None:
            lo, hi = (float(x) for x in self.along)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ScheduleError(f"contact at frame '{self.frame}': along: expected [lower, upper] in m with lower "
                                    f"<= upper; found {list(self.along)}")
            object.__setattr__(self, "along", (lo, hi))
        if self.bilateral and self.mu is not None:
            raise ScheduleError(f"contact at frame '{self.frame}': bilateral: a contact that can pull has no friction "
                                f"cone; found mu {self.mu}")
        if self.surface_frame is not None and self.surface_frame == self.frame:
            raise ScheduleError(f"contact at frame '{self.frame}': surface_frame: expected another frame than the "
                                f"point's own; found '{self.surface_frame}'")

    @property
    def vertical(self) -> bool:
        """The surface is horizontal (normal +z) and the point is a point (no radius): the contact's rows are
        those of a point on flat ground."""
        return self.normal == (0.0, 0.0, 1.0) and self.radius == 0 and self.surface_frame is None


@dataclass(frozen=True)
class Friction:
    """What friction does at an active contact during a phase (the contact's ``mu``).

    ``frictionless`` (the default): the force is normal.  ``stick``: the point does not move along the
    surface; the force lies in the friction cone ``|f_t| <= mu f_n``.  ``slide``: the point slides along
    ``direction`` (a world vector, projected onto the surface; its velocity along it >= 0), and the
    tangential force is on the cone's edge against it, ``f_t = -mu f_n d`` (Coulomb's law with the sliding
    direction declared: no complementarity, no sign function; in the plane the only direction but its
    opposite)."""

    law: Literal["frictionless", "stick", "slide"] = "frictionless"
    direction: tuple[float, float, float] | None = None

    def __post_init__(self):
        if self.law not in ("frictionless", "stick", "slide"):
            raise ScheduleError(f"friction: law: expected frictionless, stick or slide; found {self.law!r}")
        if self.direction is not None:
            d = tuple(float(x) for x in self.direction)
            if len(d) != 3 or not all(map(math.isfinite, d)) or not any(d):
                raise ScheduleError(f"friction: direction: expected a non-zero 3-vector; found {self.direction}")
            object.__setattr__(self, "direction", d)
        if self.law == "slide" and self.direction is None:
            raise ScheduleError("friction: slide: expected a direction (the world vector the point slides along)")


FRICTIONLESS = Friction()


@dataclass(frozen=True)
class Knot:
    """A knot reference: ``index`` an integer (negative from the end) or ``start``/``middle``/``end``,
    counted over the whole trajectory (``phase=None``) or inside the phase named ``phase``.

    ``middle`` of the whole trajectory is knot ``T // 2`` of ``T`` knots (phases laid end to end)."""

    index: Union[int, Literal["start", "middle", "end"]] = "start"
    phase: str | None = None


@dataclass(frozen=True)
class Phase:
    """One contact mode: its name, the active ``contacts`` (names of :class:`Contact`), the number of
    ``knots`` (>= 2), bounds on the time step ``step`` and/or on the phase's ``duration`` (s, either may be
    None), the points held at or above the ground (``clearance``; None: every contact not active here),
    ``guess``: joint positions (rad or m) the default guess aims for at the phase's end, ``friction``:
    active contact -> :class:`Friction` (or its law's name; not named: frictionless), and ``position``: joint
    -> ``(lo, hi)``, bounds on its position at the phase's knots beside its global ones (a leg that may
    shorten only so far in one phase)."""

    name: str
    contacts: tuple[str, ...] = ()
    knots: int = 2
    step: Range | None = None
    duration: Range | None = None
    clearance: tuple[str, ...] | None = None
    guess: Mapping[str, float] = field(default_factory=dict)
    friction: Mapping[str, Friction] = field(default_factory=dict)
    position: Mapping[str, Range] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "contacts", tuple(self.contacts))
        object.__setattr__(self, "position", _frozen_map({n: (float(r[0]), float(r[1])) for n, r in dict(self.position or {}).items()}))
        if self.clearance is not None:
            object.__setattr__(self, "clearance", tuple(self.clearance))
        object.__setattr__(self, "guess", _frozen_map(self.guess))
        fr = {c: Friction(f) if isinstance(f, str) else f for c, f in dict(self.friction or {}).items()}
        object.__setattr__(self, "friction", _frozen_map({c: f for c, f in fr.items() if f.law != "frictionless"}))

    def friction_of(self, contact: str) -> Friction:
        """The friction law of ``contact`` in this phase (frictionless unless declared)."""
        return self.friction.get(contact, FRICTIONLESS)

    def step_bounds(self) -> Range:
        """The time step's bounds (s): ``step`` (default :data:`DEFAULT_STEP`) within ``duration / (knots - 1)``."""
        lo, hi = self.step if self.step is not None else DEFAULT_STEP
        if self.duration is not None:
            n = self.knots - 1
            lo, hi = max(lo, self.duration[0] / n), min(hi, self.duration[1] / n)
        if lo > hi:
            raise ScheduleError(f"phase '{self.name}': step and duration bounds do not overlap ([{lo:g}, {hi:g}] s per step)")
        return lo, hi


def impact_friction_of(phase: Phase, impact: "Impact | None", point: str) -> Friction:
    """The friction law of ``point`` at the impact into ``phase``: the phase's own where the point is one of
    its contacts (it stays, or lands and stays), else the impact's declared one for its striking point (a
    point that strikes and leaves), else frictionless."""
    if point in phase.contacts:
        return phase.friction_of(point)
    if impact is not None and point == impact.touchdown and impact.friction is not None:
        return impact.friction
    return FRICTIONLESS


@dataclass(frozen=True)
class ImpactActuator:
    """What a motion-controlled joint's actuator does during an impact (which takes no time).

    ``hold``: its velocity is continuous and it gives the impulse (N m s or N s) that needs; with
    ``duration`` (s, the impact's real duration, an idealisation) that impulse is bounded by the
    joint's effort limit times the duration.  ``free``: no impulse (its velocity jumps)."""

    law: Literal["hold", "free"]
    duration: float | None = None


HOLD = ImpactActuator("hold")  # a joint an impact does not name (and that has no effort limit)


@dataclass(frozen=True)
class Impact:
    """The contact ``touchdown`` reaches the ground at the start of a phase, with an impulse.

    ``law="newton"``: its normal velocity after is ``-restitution`` times the one before, by a
    non-negative normal impulse (N s) there and at every contact that stays down; ``together``: the
    points that reach their surfaces at the same instant and stay on them (feet landing at once), each
    with its own non-negative impulse and zero normal velocity after (plastic: so ``restitution`` is 0
    when there are any); each
    motion-controlled joint does what ``actuators`` says (joint name -> :class:`ImpactActuator`;
    not named: ``hold``).  ``law="guard"``: the velocity of ``joint`` is multiplied by
    ``-restitution``, every other velocity is unchanged.
    """

    touchdown: str
    law: Literal["newton", "guard"] = "newton"
    restitution: float = 0.0
    joint: str | None = None
    actuators: Mapping[str, ImpactActuator] = field(default_factory=dict)
    friction: "Friction | None" = None  # the striking point's, when it strikes and leaves (else the new phase's)
    together: tuple[str, ...] = ()  # points landing (plastically) at the same instant, and staying

    def __post_init__(self):
        acts = {n: ImpactActuator(a) if isinstance(a, str) else a for n, a in dict(self.actuators or {}).items()}
        object.__setattr__(self, "actuators", _frozen_map(acts))
        object.__setattr__(self, "together", tuple(self.together))
        if isinstance(self.friction, str):
            object.__setattr__(self, "friction", Friction(self.friction))
        if self.together and (self.law != "newton" or self.restitution != 0):
            raise ScheduleError(f"impact of '{self.touchdown}' with {', '.join(self.together)} landing together: "
                                f"expected law newton with restitution 0 (found {self.law}, {self.restitution:g})")

    @property
    def landing(self) -> tuple[str, ...]:
        """Every point that reaches its surface at this impact: the striking one, then ``together``."""
        return (self.touchdown,) + self.together

    def actuator(self, joint: str) -> tuple[ImpactActuator, bool]:
        """``(law, declared)`` of a motion-controlled joint at this impact."""
        a = self.actuators.get(joint)
        return (HOLD, False) if a is None else (a, True)


@dataclass(frozen=True)
class Event:
    """What happens as phase ``phase`` (its name) starts: at most one ``impact``, and the
    contacts of the previous phase that leave the ground (``liftoffs``).  A phase with no
    event is entered smoothly (velocities continuous)."""

    phase: str
    impact: Impact | None = None
    liftoffs: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "liftoffs", tuple(self.liftoffs))


@dataclass(frozen=True)
class Quantity:
    """What a constraint, a term or a report reads at a knot: a joint coordinate (rad or m; its
    velocity with ``derivative=1``) or one world coordinate ``axis`` of the origin of ``frame`` (m, m/s)."""

    joint: str | None = None
    derivative: Literal[0, 1] = 0
    frame: str | None = None
    axis: Literal["x", "y", "z"] = "z"

    def label(self) -> str:
        what = self.joint if self.joint else f"{self.frame}.{self.axis}"
        return what + ("_dot" if self.derivative else "")


@dataclass(frozen=True)
class KnotBound:
    """``lower <= quantity at knot at <= upper`` (equal bounds: an equality); ``index`` numbers it in labels."""

    quantity: Quantity
    at: Knot
    lower: float = -math.inf
    upper: float = math.inf
    index: int = 0

    @property
    def equals(self) -> float | None:
        return self.lower if self.lower == self.upper else None


@dataclass(frozen=True)
class DesignBound:
    """``lower <= expr <= upper`` for an expression ``expr`` of the design variables (their units)."""

    expr: str
    lower: float = -math.inf
    upper: float = math.inf
    index: int = 0


TermKind = Literal["effort", "torque", "force", "acceleration", "time", "maximize", "minimize", "peak_torque"]


@dataclass(frozen=True)
class Term:
    """One weighted term of the objective (minimized).

    - ``effort``: integral of the sum of squared controls (accelerations) dt;
    - ``torque``: integral of the sum of squared motion-controlled efforts dt, over (total weight x 1 m)^2;
    - ``force``: integral of the sum of squared contact forces dt, over (total weight)^2;
    - ``acceleration``: integral of the sum of squared accelerations of the actuated joints (motion- and
      force-controlled) dt: a regularization where efforts alone leave light limbs' motions nearly free;
    - ``time``: total duration (s);
    - ``peak_torque``: the largest |effort| of the motion-controlled joints over every knot, over (total weight x 1 m);
    - ``maximize`` / ``minimize``: ``quantity`` at knot ``at``, or ``design``: an expression of the design variables.
    """

    kind: TermKind
    weight: float = 1.0
    quantity: Quantity | None = None
    at: Knot | None = None
    design: str | None = None


@dataclass(frozen=True)
class Boundary:
    """Joint positions (rad or m), velocities and accelerations imposed at the first or the last knot (joint name
    -> value); accelerations of every joint at zero start the motion in equilibrium (standing still)."""

    position: Mapping[str, float] = field(default_factory=dict)
    velocity: Mapping[str, float] = field(default_factory=dict)
    acceleration: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "position", _frozen_map(self.position))
        object.__setattr__(self, "velocity", _frozen_map(self.velocity))
        object.__setattr__(self, "acceleration", _frozen_map(self.acceleration))


@dataclass(frozen=True)
class ReportItem:
    """A figure to report: ``quantity`` at knot ``at``, or the time (s) phase ``phase_start`` starts."""

    quantity: Quantity | None = None
    at: Knot | None = None
    phase_start: str | None = None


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
        object.__setattr__(self, "options", _frozen_map(self.options))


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
            object.__setattr__(self, f, _frozen_map(getattr(self, f)))
        problems = self.problems()
        if problems:
            raise ScheduleError(f"problem '{self.name}': " + "; ".join(problems))

    # --- checks ------------------------------------------------------------
    def problems(self) -> list[str]:
        """What makes the problem inconsistent (names that do not exist, events that do not match, laws
        transcribed only for some rules), one line each (:mod:`ollie_mb.problem_checks`)."""
        from .problem_checks import consistency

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


def knot_index(phases, index, phase: str | None = None) -> int:
    """Global knot index (0-based, phases laid end to end) of knot ``index`` (an integer, negative from the
    end, or ``start``/``middle``/``end``) of the whole trajectory (``phase=None``) or of the phase named
    ``phase``.  ``phases``: anything with ``name`` and ``knots``.  ``middle`` is knot ``T // 2`` of ``T``
    knots (the paper's ``y_{T/2}``).  ValueError outside the grid or for an unknown phase."""
    from .errors import did_you_mean

    total = sum(p.knots for p in phases)
    if phase is None:
        if isinstance(index, str):
            return {"start": 0, "middle": total // 2, "end": total - 1}[index]
        k = index if index >= 0 else total + index
        if not 0 <= k < total:
            raise ValueError(f"knot {index} is outside 0..{total - 1}")
        return k
    start = 0
    for ph in phases:
        if ph.name == phase:
            n = ph.knots
            k = {"start": 0, "middle": n // 2, "end": n - 1}.get(index, index)
            k = k if k >= 0 else n + k
            if not 0 <= k < n:
                raise ValueError(f"knot {index} is outside phase '{ph.name}' (0..{n - 1})")
            return start + k
        start += ph.knots
    names = [ph.name for ph in phases]
    raise ValueError(f"no phase '{phase}'{did_you_mean(phase, names)}; phases: {', '.join(names)}")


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
