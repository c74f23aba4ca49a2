"""Contact phases: their active contacts, knots, time bounds, friction and guesses; knot references."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Mapping, Union

from ..errors import ScheduleError
from .base import DEFAULT_STEP, Range, frozen_map
from .contacts import FRICTIONLESS, Friction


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
        object.__setattr__(self, "position", frozen_map({n: (float(r[0]), float(r[1])) for n, r in dict(self.position or {}).items()}))
        if self.clearance is not None:
            object.__setattr__(self, "clearance", tuple(self.clearance))
        object.__setattr__(self, "guess", frozen_map(self.guess))
        fr = {c: Friction(f) if isinstance(f, str) else f for c, f in dict(self.friction or {}).items()}
        object.__setattr__(self, "friction", frozen_map({c: f for c, f in fr.items() if f.law != "frictionless"}))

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


def knot_index(phases, index, phase: str | None = None) -> int:
    """Global knot index (0-based, phases laid end to end) of knot ``index`` (an integer, negative from the
    end, or ``start``/``middle``/``end``) of the whole trajectory (``phase=None``) or of the phase named
    ``phase``.  ``phases``: anything with ``name`` and ``knots``.  ``middle`` is knot ``T // 2`` of ``T``
    knots (the paper's ``y_{T/2}``).  ValueError outside the grid or for an unknown phase."""
    from ..errors import did_you_mean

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
