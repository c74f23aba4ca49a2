"""What every check reads: the written trajectory, its problem and the re-simulation of it, in one place;
and the list of problems the checks find."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..numeric import NumericModel, SimulationFailure, joint_units
from ..problem import IMPULSE_TIME
from .simulate import phase_keys, resimulate
from .tolerances import Tolerances


@dataclass
class Findings:
    """The problems found so far, one line each, in the order the checks ran (the verdict names the first)."""

    problems: list[str] = field(default_factory=list)

    def flag(self, cond, text: str) -> bool:
        """Record ``text`` when ``cond`` holds; True when it does not (the check passed)."""
        if cond:
            self.problems.append(text)
        return not cond

    def add(self, text: str) -> None:
        self.problems.append(text)

    def mark(self) -> int:
        return len(self.problems)

    def since(self, mark: int) -> list[str]:
        return self.problems[mark:]


@dataclass
class Evidence:
    """A written trajectory ``traj`` beside its ``problem`` and their re-simulation ``R``
    (:func:`~ollie_mb.verify.simulate.resimulate`).

    Written knots: ``Qw``, ``Vw``, ``Aw`` (K x nv, SI), ``Cw`` the controls the numeric model takes at each knot
    (the motion-controlled joints' accelerations, then the force-controlled joints' efforts); re-simulated
    states at the knots: ``Qr``, ``Vr``.  ``units`` per coordinate (``mm`` or ``mrad``), ``pos_tol`` and
    ``vel_tol`` in them; ``W`` the total weight (N); ``heights`` each contact's height above its surface (m).
    """

    traj: object
    problem: object
    tol: Tolerances
    R: dict
    names: list
    units: list
    W: float

    def __post_init__(self):
        R = self.R
        self.model = self.problem.model
        self.dyn: NumericModel = R["dyn"]
        self.Qw, self.Vw, self.Aw = R["q_written"], R["v_written"], R["a_written"]
        self.Cw = np.hstack([self.Aw[:, R["controlled"]], R["u_written"]])
        self.Qr, self.Vr = R["q"], R["v"]
        self.points = R["points"]
        self.controlled = R["controlled"]
        self.heights = {p: float(pt.height) for p, pt in self.problem.contacts.items()}
        self.pos_tol = self.tol.positions(self.units)
        self.vel_tol = self.tol.velocities(self.units)
        self.btol = self.tol.bounds
        self.impulse_tol = self.tol.force_rel * self.W * IMPULSE_TIME

    @classmethod
    def gather(cls, traj, problem, tol: Tolerances, W: float, shadow: bool = True) -> Evidence:
        """Re-simulate ``traj`` (shadowing open-loop unstable phases when ``shadow``) and collect the evidence."""
        units = joint_units(problem.model.pinocchio)
        R = resimulate(traj, problem, weights=tol.weights(units), shadow=shadow)
        return cls(traj, problem, tol, R, list(problem.model.joint_names), units, W)

    def per_joint(self, arr) -> dict:
        return {j: float(arr[i]) for i, j in enumerate(self.names)}

    def keys(self, ph) -> list[str]:
        """The numeric model's contact keys of phase ``ph`` (by each contact's friction there)."""
        return phase_keys(self.dyn, ph)

    def multipliers_needed(self, k: int, keys) -> dict | None:
        """``{point: its multipliers}`` (N) that written knot ``k`` needs with ``keys`` active; None: singular."""
        dyn = self.dyn
        try:
            return dyn.blocks(dyn.solve(self.Qw[k], self.Vw[k], self.Cw[k], keys)[1], keys)
        except SimulationFailure:
            return None

    def force_needed(self, k: int, keys, point: str) -> float:
        """The normal force (N) at ``point`` that written knot ``k`` needs with ``keys`` active (NaN: singular)."""
        blocks = self.multipliers_needed(k, keys)
        return float("nan") if blocks is None else float(blocks[point][0])
