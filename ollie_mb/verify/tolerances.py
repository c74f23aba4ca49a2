"""How far a written trajectory may be from its re-simulation and its problem (the ``--tol-*`` options)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Tolerances:
    """Verify's tolerances, each in the unit its name ends with.

    Lengths are in mm and angles in mrad (a prismatic coordinate is a length, any other an angle);
    ``force_rel`` is a fraction of the model's total weight (an impulse's tolerance is that force over
    :data:`ollie_mb.problem.IMPULSE_TIME`); ``bounds`` is in the bound's own SI unit (forces: times the
    weight); ``impact_mm_s`` bounds the velocity after an impact against its declared law.
    """

    position_mm: float = 1.0
    angle_mrad: float = 1.0
    velocity_mm_s: float = 20.0
    angular_mrad_s: float = 20.0
    force_rel: float = 0.05
    penetration_mm: float = 1.0
    bounds: float = 1e-6
    impact_mm_s: float = 1.0

    @classmethod
    def of(cls, given=None) -> Tolerances:
        """The defaults with ``given`` (a mapping of field to a number >= 0, or None to keep the default; or a
        :class:`Tolerances`) on top; an unknown field or a bad value is an :class:`~ollie_mb.errors.InputError`."""
        if isinstance(given, Tolerances):
            return given
        known = [f.name for f in dataclasses.fields(cls)]
        values = {}
        for k, v in (given or {}).items():
            if k not in known:
                raise InputError(f"unknown tolerance '{k}'; known: {', '.join(known)}")
            if v is None:
                continue
            v = float(v)
            if not math.isfinite(v) or v < 0:
                raise InputError(f"tolerance {k}: expected a number >= 0, got {v}")
            values[k] = v
        return cls(**values)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def positions(self, units) -> list[float]:
        """Per coordinate of ``units`` (``mm`` or ``mrad``): the position tolerance in that unit."""
        return [self.position_mm if u == "mm" else self.angle_mrad for u in units]

    def velocities(self, units) -> list[float]:
        """Per coordinate of ``units``: the velocity tolerance in that unit per second."""
        return [self.velocity_mm_s if u == "mm" else self.angular_mrad_s for u in units]

    def weights(self, units) -> np.ndarray:
        """``1 / tolerance`` per state coordinate (positions then velocities) in SI units (1/m, 1/rad, ...):
        the weights of the shadowing search, where 1 is the tolerance."""
        return 1.0 / np.maximum(np.array(self.positions(units) + self.velocities(units)) / 1000.0, 1e-15)


DEFAULT_TOLERANCES = Tolerances()
