"""Decision variables and constraint rows of an NLP, with bounds and names.

The TOWR idea: the formulation hands out *sets* of variables and constraints;
each set knows its bounds and a human-readable label per row, so a solver
failure can be reported in words ("phase flight, knot 12: dynamics row phi").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


def _column(value, n: int) -> np.ndarray:
    """``value`` (a number, or ``n`` numbers) as a new float array of ``n``."""
    if np.isscalar(value):
        return np.full(n, float(value))
    a = np.asarray(value, float)
    return np.full(n, float(a.ravel()[0])) if a.size == 1 else a.reshape(n).copy()


@dataclass
class _Bounded:
    """Blocks of rows (variables or constraints) with lower and upper bounds, stacked in the order added."""

    _lb: list = field(default_factory=list)
    _ub: list = field(default_factory=list)

    @property
    def lb(self) -> np.ndarray:
        return np.concatenate(self._lb) if self._lb else np.zeros(0)

    @property
    def ub(self) -> np.ndarray:
        return np.concatenate(self._ub) if self._ub else np.zeros(0)


@dataclass
class VariableSet(_Bounded):
    """Blocks of decision variables, stacked in the order they are added."""

    _syms: list = field(default_factory=list)
    _x0: list = field(default_factory=list)
    _labels: list = field(default_factory=list)
    size: int = 0

    def add(self, label: str, n: int, lb=-np.inf, ub=np.inf, x0=0.0) -> tuple[ca.SX, np.ndarray]:
        """A new column of ``n`` variables; returns the symbol and its indices in ``x``."""
        sym = ca.SX.sym(label, n)
        self._syms.append(sym)
        self._lb.append(_column(lb, n))
        self._ub.append(_column(ub, n))
        self._x0.append(_column(x0, n))
        self._labels += [f"{label}[{i}]" for i in range(n)]
        idx = np.arange(self.size, self.size + n)
        self.size += n
        return sym, idx

    def set_bounds(self, idx, lb=None, ub=None) -> None:
        """Tighten the bounds of existing variables (indices into ``x``)."""
        lbv, ubv = self.lb, self.ub
        for i, j in enumerate(np.atleast_1d(idx)):
            if lb is not None:
                lbv[j] = max(lbv[j], np.atleast_1d(lb)[min(i, np.size(lb) - 1)])
            if ub is not None:
                ubv[j] = min(ubv[j], np.atleast_1d(ub)[min(i, np.size(ub) - 1)])
        self._lb, self._ub = [lbv], [ubv]

    @property
    def x(self) -> ca.SX:
        return ca.vertcat(*self._syms)

    @property
    def x0(self) -> np.ndarray:
        return np.concatenate(self._x0) if self._x0 else np.zeros(0)

    @property
    def labels(self) -> list[str]:
        return self._labels


@dataclass
class ConstraintSet(_Bounded):
    """Rows ``lb <= g(x) <= ub``, each with a label in words."""

    _exprs: list = field(default_factory=list)
    labels: list = field(default_factory=list)

    def add(self, expr, label: str | list[str], lb=0.0, ub=0.0) -> None:
        """Add ``lb <= expr <= ub`` (equality when both are equal; default ``expr == 0``)."""
        expr = ca.vec(ca.SX(expr))
        n = expr.shape[0]
        if n == 0:
            return
        self._exprs.append(expr)
        self._lb.append(np.broadcast_to(np.asarray(lb, float), (n,)).copy())
        self._ub.append(np.broadcast_to(np.asarray(ub, float), (n,)).copy())
        if isinstance(label, str):
            self.labels += [label] if n == 1 else [f"{label} [{i}]" for i in range(n)]
        else:
            assert len(label) == n
            self.labels += list(label)

    def add_mapped(self, block) -> None:
        """Add the rows of a :class:`~ollie_mb.transcription.mapping.MappedRows` block (knots of one kind)."""
        self._exprs.append(block)
        self._lb.append(block.lb)
        self._ub.append(block.ub)
        self.labels += block.labels

    @property
    def mapped(self) -> bool:
        """True when some rows are mapped blocks (then :meth:`assemble` gives ``g``, :attr:`g` does not)."""
        return any(not isinstance(e, ca.SX) for e in self._exprs)

    @property
    def g(self) -> ca.SX:
        """The rows as one SX column (no mapped blocks)."""
        if self.mapped:
            raise TypeError("the rows hold mapped blocks: ConstraintSet.assemble gives them")
        return ca.vertcat(*self._exprs) if self._exprs else ca.SX(0, 1)

    def assemble(self, x: ca.SX, f: ca.SX):
        """The NLP over an MX column of the variables (:class:`~ollie_mb.transcription.assembly.Assembly`): the SX
        rows and the objective ``f`` as one SX function, each mapped block as one map call, in the rows' order."""
        from .assembly import Assembly

        return Assembly(x, f, self._exprs)
