"""What a problem asks: quantities at knots and their bounds, design bounds, the objective's terms, initial
and final conditions, reported quantities."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Mapping

from .base import frozen_map
from .phases import Knot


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
        object.__setattr__(self, "position", frozen_map(self.position))
        object.__setattr__(self, "velocity", frozen_map(self.velocity))
        object.__setattr__(self, "acceleration", frozen_map(self.acceleration))


@dataclass(frozen=True)
class ReportItem:
    """A figure to report: ``quantity`` at knot ``at``, or the time (s) phase ``phase_start`` starts."""

    quantity: Quantity | None = None
    at: Knot | None = None
    phase_start: str | None = None
