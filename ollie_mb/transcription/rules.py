"""The integration rules between two knots of a phase: each carries its defects and its interpolant.

A rule ties knot ``k`` (``q0, v0, a0``) to knot ``k + 1`` (``q1, v1, a1``) over the
phase's time step ``h`` (s) by its defects (rows that must vanish), says at which
level an active contact is held at the knots (:attr:`Rule.contact_level`), weighs
the knots (and midpoints) in the objective's integrals (:meth:`Rule.weights`), and
interpolates the state between the knots the way its defects define the motion
(:meth:`Rule.interpolate`: what :meth:`~ollie_mb.trajectory.Trajectory.state` returns).

- :class:`Euler`: semi-implicit (symplectic) Euler, first order.
- :class:`Trapezoidal`: second order.
- :class:`HermiteSimpson`: the separated form, a midpoint per interval with variables
  of its own (:mod:`ollie_mb.transcription.hermite_simpson`), fourth order.
"""

from __future__ import annotations

import numpy as np

from . import hermite_simpson
from .contacts import project_defects


class Rule:
    """One integration rule (see the module docstring)."""

    name = ""
    order = 0
    # How an active contact is held at the knots of a phase: ``position`` (the point's
    # height at every knot) or ``acceleration`` (zero normal acceleration at every knot,
    # from a first knot on the ground at rest along the normal).
    contact_level = "acceleration"
    midpoint = False  # a midpoint per interval, with variables of its own

    def defects(self, h, q0, v0, a0, q1, v1, a1, mid=None) -> list[tuple[str, object]]:
        """The defect blocks of one interval, ``[(what, expression)]`` (each must vanish)."""
        raise NotImplementedError

    def weights(self) -> tuple[float, float]:
        """Quadrature weights of an integral over one interval of step ``h``: each end knot gets
        ``weights()[0] * h``, the midpoint (if any) ``weights()[1] * h``."""
        raise NotImplementedError

    def interpolate(self, s: float, h: float, q0, v0, q1, v1) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` at fraction ``s`` in [0, 1] of an interval of ``h`` s between two knots."""
        raise NotImplementedError


class Euler(Rule):
    """``v1 = v0 + h a0``, ``q1 = q0 + h v1`` (first order).

    The point's height holds an active contact at every knot (its velocities are
    secants, so the discrete motion stays on the ground exactly); at the phase's last
    knot also zero normal acceleration, which fixes that knot's force.  Interpolant:
    positions linear, the velocity the interval's secant (``v1``) after its start."""

    name, order, contact_level = "euler", 1, "position"

    def defects(self, h, q0, v0, a0, q1, v1, a1, mid=None):
        return [("integration of q", q1 - q0 - h * v1), ("integration of v", v1 - v0 - h * a0)]

    def weights(self):
        return 0.5, 0.0

    def interpolate(self, s, h, q0, v0, q1, v1):
        return q0 + s * (q1 - q0), (v1 if s > 0 else v0)


class Trapezoidal(Rule):
    """``v1 = v0 + h (a0 + a1) / 2``, ``q1 = q0 + h (v0 + v1) / 2`` (second order).

    Active contacts: zero normal acceleration at every knot (index 1, like an ODE);
    position- or velocity-level rows at every knot in place of it would fix only the sum of
    neighbouring forces and leave an alternating force pattern nearly free (beside it, with
    the updates projected: the problem's ``contact_projection``, :mod:`.contacts`).
    Interpolant: velocities linear, positions their integral, plus the share ``s`` of what
    the interval's update of ``q`` leaves (zero without a projection), so that it meets both knots."""

    name, order = "trapezoidal", 2

    def defects(self, h, q0, v0, a0, q1, v1, a1, mid=None):
        return [("integration of q", q1 - q0 - 0.5 * h * (v0 + v1)), ("integration of v", v1 - v0 - 0.5 * h * (a0 + a1))]

    def weights(self):
        return 0.5, 0.0

    def interpolate(self, s, h, q0, v0, q1, v1):
        rest = q1 - q0 - 0.5 * h * (v0 + v1)  # a projection's share of the update (zero without one)
        return q0 + h * (s * v0 + 0.5 * s * s * (v1 - v0)) + s * rest, v0 + s * (v1 - v0)


class HermiteSimpson(Rule):
    """The separated Hermite-Simpson rule (fourth order): see :mod:`ollie_mb.transcription.hermite_simpson`.

    Interpolant: positions the cubic Hermite of the knots' ``q, v``, velocities its
    derivative (quadratic; at the midpoint it is the rule's ``v_m``)."""

    name, order, midpoint = "hermite_simpson", 4, True

    def defects(self, h, q0, v0, a0, q1, v1, a1, mid=None):
        if mid is None:
            raise ValueError("the hermite_simpson rule's defects need the interval's midpoint")
        return hermite_simpson.defects(h, q0, v0, a0, mid, q1, v1, a1)

    def weights(self):
        return 1 / 6, 4 / 6

    def interpolate(self, s, h, q0, v0, q1, v1):
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        return q, (d00 * q0 + d01 * q1) / h + d10 * v0 + d11 * v1


RULES = {r.name: r for r in (Euler(), Trapezoidal(), HermiteSimpson())}


def get_rule(name: str) -> Rule:
    """The rule named ``name`` (ValueError naming the known ones otherwise)."""
    try:
        return RULES[name]
    except KeyError:
        raise ValueError(f"unknown integration rule {name!r}; known: {', '.join(RULES)}") from None


def integration_rows(lay, G, L, k: int) -> None:
    """Row family *integration* for the interval ``k -> k + 1`` of phase ``L`` (none at its last knot):
    equal time steps (``h[k+1] = h[k]``), a midpoint's own rows, and the rule's defects, each divided
    by the phase's nominal step (in units of velocity and acceleration)."""
    if k >= L.end:
        return
    local, hn, names = k - L.start, lay.h_nominal[L.index], lay.joint_names
    if k + 1 < L.end:
        G.add((lay.H[k + 1] - lay.H[k]) / hn, f"phase {L.name}, knots {local}-{local + 2}: equal time steps")
    where = f"phase {L.name}, knots {local}-{local + 1}"
    mid = lay.mids[k]
    if mid is not None:
        hermite_simpson.add_rows(G, lay.sym, mid, f"{where}, midpoint", names, lay.free, L.contacts,
                                 lay.points, lay.W, lay.problem.joints, lay.jidx, L.clearance, lay.point_z)
    defects = lay.rule.defects(lay.H[k], lay.Q[k], lay.Vv[k], lay.A[k], lay.Q[k + 1], lay.Vv[k + 1], lay.A[k + 1], mid)
    if lay.projections and lay.projections[k] is not None:  # the contacts' projection of the updates
        (wq, dq), (wv, dv) = defects
        assert (wq, wv) == ("integration of q", "integration of v"), (wq, wv)
        defects = list(zip((wq, wv), project_defects(lay, L, k, dq / hn, dv / hn)))
    else:
        defects = [(what, d / hn) for what, d in defects]
    for what, d in defects:
        G.add(d, [f"{where}: {what}[{n}]" for n in names])
