"""The schedule file's schema: pydantic models of every field (after parameters are substituted).

Unions whose branch the value's shape decides (an event, an impact actuator, a knot
reference) are discriminated (:func:`pydantic.Discriminator`), so a mistake is reported
against the branch the user meant.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import (
    BaseModel,
    Discriminator,
    Field,
    Tag,
    field_validator,
    model_validator,
)

from ..schedule_report import (  # the figures/aliases sections (schedule_report.py)
    Alias,
    Figure,
)
from .base import Number, Range, Strict
from .method import Solver, Tracking, Transcription

MAX_KNOTS = 100_000  # knots per phase: a bound against a typo's endless build (5 phases x 100 knots is the ollie)


KNOT_WORDS = ("start", "middle", "end")


def _event_tag(value) -> str | None:
    """Which event a value of ``enter:`` is: ``touchdown`` or ``liftoff`` by its key (None: neither or both)."""
    if isinstance(value, BaseModel):
        return type(value).__name__.lower()
    if isinstance(value, dict):
        keys = {"touchdown", "liftoff"} & set(value)
        return keys.pop() if len(keys) == 1 else None
    return None


def _actuator_tag(value) -> str | None:
    """An impact actuator written as a word (``hold``/``free``) or as a mapping ``{law, duration}``."""
    if isinstance(value, str):
        return "word" if value in ("hold", "free") else None
    if isinstance(value, (dict, BaseModel)):
        return "mapping"
    return None


def _knot_tag(value) -> str | None:
    """A knot reference written as an index, a word (``start``/``middle``/``end``) or a mapping ``{phase, knot}``."""
    if isinstance(value, (dict, BaseModel)):
        return "phase knot"
    return _index_tag(value)


def _index_tag(value) -> str | None:
    """A knot written as an index (an integer, also as text or a whole float) or as a word."""
    if isinstance(value, str):
        if value in KNOT_WORDS:
            return "word"
        try:
            int(value)
        except ValueError:
            return None
        return "index"
    if isinstance(value, (bool, int)) or (isinstance(value, float) and value.is_integer()):
        return "index"
    return None



def _check_range(v: Range | None) -> Range | None:
    if v is not None and v[0] > v[1]:
        raise ValueError(f"expected [lower, upper] with lower <= upper (here lower {v[0]:g} > upper {v[1]:g})")
    return v


class ModelRef(Strict):
    """The model file (``.urdf`` or ``.urdf.xacro``) and its xacro argument values."""

    path: str
    args: dict[str, Union[Number, str]] = {}


class JointSpec(Strict):
    """Bounds of one joint; ``control: acceleration`` makes it motion-controlled, ``control: effort``
    force-controlled (its effort is the control, bounded by ``effort``; it never gives an impulse).

    A motion-controlled joint's acceleration (rad/s^2 or m/s^2) is a control with
    the given bounds; its effort is whatever the motion needs (reported).  Other
    joints are free: their rows of the dynamics hold with zero effort.
    """

    control: Literal["acceleration", "effort"] | None = None
    position: Range | None = None
    velocity: Range | None = None
    acceleration: Range | None = None
    effort: Range | None = None
    torque_speed: "TorqueSpeed | None" = None

    _ranges = field_validator("position", "velocity", "acceleration", "effort")(_check_range)

    @model_validator(mode="after")
    def _control_bounds(self):
        if self.control is None and (self.acceleration is not None or self.effort is not None or self.torque_speed is not None):
            raise ValueError("acceleration, effort and torque_speed bounds need control: acceleration (or effort, "
                             "for effort and torque_speed)")
        if self.control == "effort" and self.acceleration is not None:
            raise ValueError("a force-controlled joint (control: effort) moves as its dynamics say; its acceleration "
                             "is not bounded: expected effort bounds, or control: acceleration")
        return self


class TorqueSpeed(Strict):
    """Motor line ``|effort| <= stall * (1 - |velocity| / free_speed)`` (N m, rad/s)."""

    stall: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    free_speed: Annotated[float, Field(gt=0, allow_inf_nan=False)]


JointSpec.model_rebuild()


class ActuatorLimitSpec(Strict):
    """Limits on motion-controlled joints taken together (a muscle group, a drive): ``effort``, the sum of
    their efforts (N or N m); ``rate``, its rate of change (N/s or N m/s); ``power``, the sum of effort x joint
    velocity (W); at the knots of ``phases`` (default: every phase)."""

    joints: Annotated[list[str], Field(min_length=1)]
    effort: Range | None = None
    rate: Range | None = None
    power: Range | None = None
    phases: list[str] = []
    weights: list[Number] | None = None  # a coefficient per joint in the sums (default 1 each)

    _ranges = field_validator("effort", "rate", "power")(_check_range)


class Point(Strict):
    """A named model frame and the surface it touches: the plane ``normal . p = height`` (world frame; the
    default normal [0, 0, 1] makes ``height`` the ground's z, m); ``mu``, the friction coefficient between the
    point and the surface (needed for a phase's friction: stick or slide); ``facets``, the faces of the
    pyramid standing for the friction cone where the point moves in two directions along the surface;
    ``radius`` (m), a wheel's, when the frame is a wheel's centre (on the wheel's link): the contact is the
    wheel's point nearest the surface, and sticking there is rolling without slipping.  ``surface_frame``: the
    model frame the plane is fixed to (a foot on a platform: a contact between two bodies); ``normal`` and
    ``height`` are then in that frame's axes, from its origin.  Default: the world."""

    frame: str
    height: Number = 0.0
    normal: tuple[Number, Number, Number] = (0.0, 0.0, 1.0)
    mu: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    facets: Annotated[int, Field(ge=3, le=64)] = 8
    radius: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    surface_frame: str | None = None
    bilateral: bool = False  # an idealisation: the surface can pull the point (no friction then)
    along: Range | None = None  # where on its surface it may touch: m along the surface's first tangent

    _along = field_validator("along")(_check_range)

    @field_validator("normal")
    @classmethod
    def _nonzero(cls, v):
        if sum(x * x for x in v) < 1e-24:
            raise ValueError("expected a normal of non-zero length, e.g. [0, 0, 1]")
        return v


class Slide(Strict):
    """A contact sliding along ``slide`` (a world vector, projected onto the surface), its tangential force on
    the friction cone's edge against it."""

    slide: tuple[Number, Number, Number]

    @field_validator("slide")
    @classmethod
    def _nonzero(cls, v):
        if not any(v):
            raise ValueError("expected a direction of non-zero length, e.g. [1, 0, 0]")
        return v


class ImpactActuator(Strict):
    """What a motion-controlled joint's actuator does during an impact (which takes no time).

    ``law: hold`` — the joint is locked: its velocity is continuous through the
    impact and the actuator delivers whatever impulse (N m s for a revolute
    joint, N s for a prismatic one) that needs.  With ``duration`` (s, the
    impact's real duration, an idealisation declared in the schedule) that
    impulse is bounded by the joint's effort limit times the duration:
    ``effort`` gives ``[lo, hi] x duration``; ``torque_speed`` gives
    ``|impulse| <= duration x stall (1 - |velocity| / free_speed)`` at the held
    velocity.  A joint with an effort limit cannot hold without ``duration``.
    ``law: free`` — no impulsive effort: the joint's row of the momentum balance
    holds with zero impulse (its velocity jumps as the impact makes it);
    ``duration`` is then only recorded.
    """

    law: Literal["hold", "free"]
    duration: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None


ActuatorRef = Annotated[
    Union[Annotated[Literal["hold", "free"], Tag("word")], Annotated[ImpactActuator, Tag("mapping")]],
    Discriminator(_actuator_tag)]

DEFAULT_ACTUATOR = ImpactActuator(law="hold")  # a joint without an effort limit that a touchdown does not name


class Touchdown(Strict):
    """A point reaches the ground at the start of a phase, with an impact.

    ``law: newton`` — Newton's restitution at the point: its normal velocity after
    is ``-restitution`` times the one before, by a non-negative normal impulse;
    each motion-controlled joint does what ``actuators`` declares for it
    (:class:`ImpactActuator`: ``hold``, ``free``, or ``hold`` with an impulse
    bound ``duration``); a joint it does not name holds (the paper's
    assumption), unless the joint has an effort limit: then it must be named.
    ``law: guard`` — the paper's guard: the velocity of ``joint`` is multiplied by
    ``-restitution``, every other velocity is unchanged (motion-controlled joints
    hold).  It cannot keep contacts that stay down at rest, so it is refused
    where a contact stays down through the impact.
    A point that is a contact of the new phase must land plastically
    (``restitution: 0``); otherwise it strikes and leaves.  ``friction`` (law
    newton, a point that strikes and leaves; its point's ``mu``): ``stick`` (its
    velocity along the surface is zero after, by a tangential impulse inside the
    cone of the normal one) or ``{slide: [x, y, z]}`` (it slides along that
    direction through the impact: the tangential impulse mu times the normal one
    against it); a point that stays takes the new phase's friction instead.
    """

    touchdown: str
    law: Literal["newton", "guard"] = "newton"
    restitution: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 0.0
    joint: str | None = None
    actuators: dict[str, ActuatorRef] = {}
    friction: Literal["frictionless", "stick"] | Slide | None = None

    def actuator(self, joint: str) -> tuple[ImpactActuator, bool]:
        """``(law, declared)`` of a motion-controlled joint at this impact."""
        a = self.actuators.get(joint)
        if a is None:
            return DEFAULT_ACTUATOR, False
        return (ImpactActuator(law=a) if isinstance(a, str) else a), True

    @model_validator(mode="after")
    def _guard_joint(self):
        if self.law == "guard" and self.joint is None:
            raise ValueError("law: guard needs the joint whose velocity it reverses (joint: NAME)")
        return self


class Liftoff(Strict):
    """A contact of the previous phase leaves the ground: its force is 0 at the phase's last knot."""

    liftoff: str


Event = Annotated[Union[Annotated[Touchdown, Tag("touchdown")], Annotated[Liftoff, Tag("liftoff")]],
                  Discriminator(_event_tag)]


class Phase(Strict):
    """One contact mode: the active contacts, the knots, the time-step bounds (s)."""

    name: str
    contacts: list[str] = []
    knots: Annotated[int, Field(ge=2, le=MAX_KNOTS)]
    step: Range | None = None
    duration: Range | None = None
    clearance: list[str] | None = None
    enter: list[Event] = []
    guess: dict[str, Number] = {}
    friction: dict[str, Literal["frictionless", "stick"] | Slide] = {}
    position: dict[str, Range] = {}  # joint -> [lo, hi] at this phase's knots, beside joints.<name>.position

    _ranges = field_validator("step", "duration")(_check_range)

    @field_validator("position")
    @classmethod
    def _ordered(cls, v):
        for r in v.values():
            _check_range(r)
        return v

    @field_validator("step", "duration")
    @classmethod
    def _positive(cls, v):
        if v is not None and v[0] < 0:
            raise ValueError("expected time bounds >= 0 s")
        return v


class Boundary(Strict):
    """Joint positions, velocities and accelerations imposed at the first or last knot."""

    position: dict[str, Number] = {}
    velocity: dict[str, Number] = {}
    acceleration: dict[str, Number] = {}


KnotIndex = Annotated[Union[Annotated[int, Tag("index")], Annotated[Literal["start", "middle", "end"], Tag("word")]],
                      Discriminator(_index_tag)]
KnotRef = Annotated[Union[Annotated[int, Tag("index")], Annotated[Literal["start", "middle", "end"], Tag("word")],
                          Annotated["PhaseKnot", Tag("phase knot")]], Discriminator(_knot_tag)]


class PhaseKnot(Strict):
    """A knot of one phase: an index from 0 (negative from the end) or start/middle/end."""

    phase: str
    knot: KnotIndex = "start"


class Quantity(Strict):
    """What a knot constraint or objective term reads: a joint coordinate (or its
    velocity with ``derivative: 1``) or one world coordinate of a frame (m)."""

    joint: str | None = None
    derivative: Literal[0, 1] = 0
    frame: str | None = None
    axis: Literal["x", "y", "z"] = "z"

    @model_validator(mode="after")
    def _one(self):
        if (self.joint is None) == (self.frame is None):
            raise ValueError("give exactly one of joint or frame")
        return self


class _Bounded(Strict):
    """A value that ``equals`` a number or lies within ``[min, max]`` (either side may be open)."""

    equals: Number | None = None
    min: Number | None = None
    max: Number | None = None

    @model_validator(mode="after")
    def _bound(self):
        if self.equals is None and self.min is None and self.max is None:
            raise ValueError("give equals, or min and/or max")
        if self.equals is not None and (self.min is not None or self.max is not None):
            raise ValueError("give equals or min/max, not both")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min {self.min:g} is greater than max {self.max:g}")
        return self

    def bounds(self) -> tuple[float, float]:
        """``(lower, upper)`` of the row: ``(equals, equals)``, or ``min``/``max`` with open sides infinite."""
        if self.equals is not None:
            return self.equals, self.equals
        return (-math.inf if self.min is None else self.min, math.inf if self.max is None else self.max)


class KnotConstraint(Quantity, _Bounded):
    """``quantity`` at knot ``at`` equals a value or lies within ``[min, max]``."""

    at: KnotRef


class Term(Strict):
    """One weighted objective term.

    - ``effort``: integral of the sum of squared controls (accelerations) dt;
    - ``torque``: integral of the sum of squared motion-controlled efforts dt, over (total weight x 1 m)^2;
    - ``force``: integral of the sum of squared contact forces dt, over (total weight)^2;
    - ``time``: total duration (s);
    - ``peak_torque``: the largest |effort| of the motion-controlled joints over every knot,
      over (total weight x 1 m) (an epigraph variable bounds each knot's effort);
    - ``maximize`` / ``minimize``: a quantity at a knot, or ``design:`` an expression
      of the design variables (e.g. ``"L + 2*w"``, in their units).
    """

    term: Literal["effort", "torque", "force", "acceleration", "time", "maximize", "minimize", "peak_torque"]
    weight: Number = 1.0
    joint: str | None = None
    derivative: Literal[0, 1] = 0
    frame: str | None = None
    axis: Literal["x", "y", "z"] = "z"
    at: KnotRef | None = None
    design: str | None = None

    @model_validator(mode="after")
    def _quantity(self):
        if self.term in ("maximize", "minimize") and self.design is not None:
            if self.joint is not None or self.frame is not None or self.at is not None:
                raise ValueError(f"term {self.term} with design takes no joint, frame or at")
        elif self.term in ("maximize", "minimize"):
            if (self.joint is None) == (self.frame is None) or self.at is None:
                raise ValueError(f"term {self.term} needs one of joint or frame, and at")
        return self


class DesignVar(Strict):
    """A design variable (a decision variable of the NLP that changes the model).

    For a xacro model its name is a declared xacro argument; for a plain URDF,
    ``urdf`` names the number it sets: ``"joint NAME origin x|y|z"``,
    ``"link NAME mass"``, ``"link NAME com x|y|z"`` or ``"link NAME inertia ixx|..."``.
    ``bounds`` and ``start`` are in the argument's units (default start: the
    model's value, or ``--set NAME=VALUE``).
    """

    bounds: Range
    start: Number | None = None
    urdf: str | None = None

    @field_validator("bounds")
    @classmethod
    def _bounds_ok(cls, v):
        return _check_range(v)


class DesignConstraint(_Bounded):
    """``expr`` (an expression of design variables, e.g. ``"L + 2*w"``) equals a value or lies in ``[min, max]``."""

    expr: str


class ReportItem(Strict):
    """A figure to report in ``solution.json`` and the summary: a quantity at a
    knot (``joint``/``frame`` with ``at``), or the time a phase starts (``phase_start``)."""

    joint: str | None = None
    derivative: Literal[0, 1] = 0
    frame: str | None = None
    axis: Literal["x", "y", "z"] = "z"
    at: KnotRef | None = None
    phase_start: str | None = None

    @model_validator(mode="after")
    def _one(self):
        if self.phase_start is None and ((self.joint is None) == (self.frame is None) or self.at is None):
            raise ValueError("give phase_start, or one of joint or frame with at")
        return self


class Requirement(Strict):
    """A precondition of the request, checked before anything is built: ``value`` within
    ``[min, max]``; ``message`` says why in the field's words."""

    value: Number
    min: Number | None = None
    max: Number | None = None
    message: str


class ScheduleSpec(Strict):
    """The whole schedule file, after parameters are substituted."""

    name: str = "schedule"
    model: ModelRef
    parameters: dict[str, Union[Number, str, bool]] = {}
    joints: dict[str, JointSpec] = {}
    actuator_limits: dict[str, ActuatorLimitSpec] = {}
    points: dict[str, Point] = {}
    phases: Annotated[list[Phase], Field(min_length=1)]
    requires: list[Requirement] = []
    initial: Boundary = Boundary()
    final: Boundary = Boundary()
    constraints: list[KnotConstraint] = []
    objective: list[Term] = [Term(term="effort")]
    report: dict[str, ReportItem] = {}
    figures: dict[str, Figure] = {}
    aliases: dict[str, Alias] = {}
    design: dict[str, DesignVar] = {}
    design_constraints: list[DesignConstraint] = []
    transcription: Transcription = Transcription()
    solver: Solver = Solver()
    tracking: Tracking | None = None


PhaseKnot.model_rebuild()
KnotConstraint.model_rebuild()
Term.model_rebuild()
ReportItem.model_rebuild()
ScheduleSpec.model_rebuild()
