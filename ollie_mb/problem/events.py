"""What happens between two phases: an impact (its law, the actuators' laws through it, friction) and the
contacts lifting off."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Mapping

from ..errors import ScheduleError
from .base import frozen_map
from .contacts import FRICTIONLESS, Friction
from .phases import Phase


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
        object.__setattr__(self, "actuators", frozen_map(acts))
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
