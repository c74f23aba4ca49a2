"""The joints' side of a problem: bounds, effort limits, a motor's torque-speed line, limits on sums of
efforts (N, N m; rad or m; per s)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ..errors import ScheduleError
from .base import Range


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
