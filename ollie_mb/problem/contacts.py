"""Where a model may touch a surface: a contact point on a plane (the world's or a body's; a rolling disc),
and friction's law at it (frictionless, stick, slide)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ..errors import ScheduleError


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
