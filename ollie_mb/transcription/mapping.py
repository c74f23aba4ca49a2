"""Knots of one kind built once and mapped: the NLP's size grows with the knot count, its graph does not.

The interior knots of a phase (all but its first knot and its last two) carry the
same rows: the same row families, the same contacts, the same bounds, each a
function of that knot's variables and of its interval's.  The variables of knot
``k + j`` are those of knot ``k`` shifted by ``j`` strides (the layout adds them
knot by knot, :mod:`.layout`), and the design variables and the peak-torque
epigraph variable are the same for all.  So the rows of one interior knot, built
once as a CasADi ``Function`` of its variables, give every interior knot's rows
through ``Function.map``: one call node for the phase, whose Jacobian and Hessian
are mapped functions too.

:func:`knot_block` builds the rows of three knots of the run (its first, second
and last) with the row families, and accepts the run as one block only when the
three agree: the same number of rows with the same bounds, variables that shift by
one stride per knot, labels whose numbers shift with the knot, and values at a
random point that the first knot's function reproduces at the other two.
Otherwise it returns None and the caller builds each knot's rows as they are.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .variables import ConstraintSet

_NUMBER = re.compile(r"(\d+)")


@dataclass
class MappedRows:
    """The rows of ``n`` consecutive knots of one kind: ``fn`` (the rows of one knot, a function of its
    variables) mapped over the columns of ``idx`` (``n_in x n``: the indices in ``x`` of each knot's variables).

    Rows come knot by knot (the map's output read column by column), as a flat build would give them."""

    fn: ca.Function
    idx: np.ndarray
    labels: list
    lb: np.ndarray
    ub: np.ndarray

    @property
    def n(self) -> int:
        return self.idx.shape[1]

    def rows(self, x: ca.MX) -> ca.MX:
        """The rows, evaluated on the NLP's variables ``x`` (a column)."""
        n_in = self.idx.shape[0]
        X = ca.reshape(x[self.idx.ravel(order="F").tolist()], n_in, self.n)
        return ca.vec(self.fn.map(self.n)(X))


def _dependencies(expr: ca.SX, x: ca.SX) -> np.ndarray:
    """Indices of the variables of ``x`` that ``expr`` depends on."""
    return np.flatnonzero(ca.which_depends(expr, x, 1, False))


def _label_template(first: list[str], second: list[str]) -> list | None:
    """Each label split at its numbers, with a 1 at the numbers that grow by one from ``first`` (a knot's labels)
    to ``second`` (the next knot's) and a 0 at those that stay; None when the labels differ otherwise."""
    out = []
    for a, b in zip(first, second):
        pa, pb = _NUMBER.split(a), _NUMBER.split(b)
        if len(pa) != len(pb) or pa[0::2] != pb[0::2]:
            return None
        steps = [int(nb) - int(na) for na, nb in zip(pa[1::2], pb[1::2])]
        if any(s not in (0, 1) for s in steps):
            return None
        out.append((pa, steps))
    return out


def _labels(template, j: int) -> list[str]:
    """The labels of the knot ``j`` knots after the template's."""
    out = []
    for parts, steps in template:
        p = list(parts)
        for i, s in enumerate(steps):
            if s:
                p[2 * i + 1] = str(int(p[2 * i + 1]) + j)
        out.append("".join(p))
    return out


def knot_block(x: ca.SX, knots: range, build, name: str) -> MappedRows | None:
    """The rows of ``knots`` (consecutive, at least three) as one :class:`MappedRows`; ``build(G, k)`` adds
    knot ``k``'s rows to ``G``.  None when the knots are not of one kind (see the module docstring)."""
    if len(knots) < 3:
        return None
    probe = (knots[0], knots[1], knots[-1])
    sets = {}
    for k in probe:
        sets[k] = ConstraintSet()
        build(sets[k], k)
    G0, G1, Gn = (sets[k] for k in probe)
    e0, e1, en = G0.g, G1.g, Gn.g
    if e0.shape[0] == 0 or not (e0.shape == e1.shape == en.shape):
        return None
    if not all(np.array_equal(a, b) for G in (G1, Gn) for a, b in ((G0.lb, G.lb), (G0.ub, G.ub))):
        return None
    d0, d1, dn = (_dependencies(e, x) for e in (e0, e1, en))
    if not (len(d0) == len(d1) == len(dn)):
        return None
    stride = d1 - d0
    span = knots[-1] - knots[0]
    if not np.array_equal(dn, d0 + span * stride):
        return None
    template = _label_template(G0.labels, G1.labels)
    if template is None or _labels(template, span) != Gn.labels:
        return None
    fn = ca.Function(name, [x[d0.tolist()]], [e0])
    rng = np.random.default_rng(len(d0))
    xr = rng.uniform(-1.0, 1.0, x.shape[0])
    for e, d in ((e1, d1), (en, dn)):
        want = np.asarray(ca.Function("probe", [x], [e])(xr)).ravel()
        got = np.asarray(fn(xr[d])).ravel()
        if not np.allclose(got, want, rtol=1e-12, atol=1e-12):
            return None
    idx = d0[:, None] + stride[:, None] * np.arange(len(knots))[None, :]
    labels = [lab for j in range(len(knots)) for lab in _labels(template, j)]
    return MappedRows(fn, idx, labels, np.tile(G0.lb, len(knots)), np.tile(G0.ub, len(knots)))
