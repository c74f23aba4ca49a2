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

from .base import DEFAULT_STEP, IMPULSE_TIME, Range
from .contacts import FRICTIONLESS, Contact, Friction
from .events import HOLD, Event, Impact, ImpactActuator, impact_friction_of
from .goals import (
           Boundary,
           DesignBound,
           KnotBound,
           Quantity,
           ReportItem,
           Term,
           TermKind,
)
from .hybrid import HybridProblem, SolverOptions, as_problem
from .joints import ActuatorLimit, JointLimits, TorqueSpeed
from .phases import Knot, Phase, knot_index

__all__ = ["HybridProblem", "Phase", "Contact", "Friction", "FRICTIONLESS", "Knot", "Event", "Impact", "ImpactActuator",
           "HOLD", "Quantity", "KnotBound", "DesignBound", "Term", "TermKind", "Boundary", "ReportItem", "SolverOptions",
           "JointLimits", "TorqueSpeed", "ActuatorLimit", "as_problem", "knot_index", "impact_friction_of",
           "DEFAULT_STEP", "IMPULSE_TIME", "Range"]
