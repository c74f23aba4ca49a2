"""Row family *constraints*: the problem's knot constraints and design constraints.

- a knot constraint bounds a quantity at one knot: a joint coordinate (rad or m) or
  its velocity, or one world coordinate of a frame's origin (m) or its velocity;
- a design constraint bounds an expression of the design variables (their units).

The initial and final conditions are bounds on the variables (:mod:`.layout`), not rows.
"""

from __future__ import annotations


def quantity(sym, model, q_, q, v):
    """The value of the problem's :class:`~ollie_mb.problem.Quantity` ``q_`` at configuration ``q``, velocity ``v``."""
    if q_.joint is not None:
        j = model.joint_index(q_.joint)
        return v[j] if q_.derivative else q[j]
    axis = "xyz".index(q_.axis)
    if q_.derivative:
        return (sym.jacobian(q_.frame)(q) @ v)[axis]
    return sym.position(q_.frame)(q)[axis]


def knot_constraint_rows(lay, G) -> None:
    """``lower <= quantity at knot <= upper`` for every knot constraint (labels ``constraints[i]: ... at knot k``)."""
    problem = lay.problem
    for c in problem.constraints:
        k = problem.knot(c.at)
        expr = quantity(lay.sym, problem.model, c.quantity, lay.Q[k], lay.Vv[k])
        G.add(expr, f"constraints[{c.index}]: {c.quantity.label()} at knot {k}", c.lower, c.upper)


def design_constraint_rows(lay, G) -> None:
    """``lower <= expression of the design variables <= upper`` for every design constraint."""
    if not lay.problem.design_constraints:
        return
    from ..design import design_expression

    for c in lay.problem.design_constraints:
        G.add(design_expression(c.expr, lay.design_syms), f"design_constraints[{c.index}]: {c.expr}", c.lower, c.upper)
