"""Reuse of compiled IPOPT solvers between solves of NLPs of one structure, within a process.

Creating CasADi's ``nlpsol`` (the symbolic Jacobian and Hessian of the
Lagrangian, their sparsity, the evaluation code) costs 1.5-3 s for the default
500-knot schedule, and is the same for every schedule whose NLP is the same
function of ``x`` (values that only enter bounds, such as the jump height, do not
change it).  :func:`fingerprint` identifies that function: its size, and its
values (objective and every row) at two fixed pseudo-random points, hashed.
Two NLPs that agree there are, with probability one, the same function of ``x``
(the rows are analytic); any structural change (knots, phases, a different
constant inside a row such as a restitution or a nominal step) changes the
values.  The bounds are passed at each call and are not part of it.

Across processes, :mod:`ollie_mb.solve.compiled` keeps the NLP's functions on disk as a
compiled library under the key built from :func:`fingerprint` (with the compiler and its
flags): a run that finds it loads IPOPT in milliseconds instead of creating the ``nlpsol``
from SX (1.5-2 s); a run that does not starts a detached build for the next.  (Serializing
the built ``nlpsol`` was measured not to pay: 80-121 MB, 2.2-2.9 s to load against 1.6 s
to create; experiments/README.md, "Speed".)  Generated C pays once split per function and
compiled at -O0 in the background: see experiments/README.md, "Speed, round 4".
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import casadi as ca
import numpy as np


def probe_values(nlp) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The NLP's ``(x, f, g)`` at two fixed pseudo-random points (computed once per NLP object): what
    :func:`fingerprint` hashes, and what a compiled library must reproduce (:mod:`ollie_mb.solve.compiled`)."""
    vals = getattr(nlp, "_probe_values", None)
    if vals is None:
        n = nlp.n_x
        F = ca.Function("fingerprint", [nlp.x], [nlp.f, nlp.g])
        rng = np.random.default_rng(20260101)
        vals = []
        for _ in range(2):
            x = rng.uniform(0.1, 1.0, n)
            f, g = F(x)
            vals.append((x, np.asarray(f, float).ravel(), np.asarray(g, float).ravel()))
        nlp._probe_values = vals
    return vals


def fingerprint(nlp) -> str:
    """A hash of the NLP's function ``x -> (f, g)`` (not of its bounds) and of the CasADi version."""
    h = hashlib.sha256(f"casadi {ca.__version__}; nx {nlp.n_x}; ng {nlp.n_g}; rule {nlp.rule}".encode())
    for _, f, g in probe_values(nlp):
        h.update(f.tobytes())
        h.update(np.round(g, 12).tobytes())
    return h.hexdigest()


class SolverCache:
    """A small LRU map from (fingerprint, options) to compiled ``nlpsol`` functions (each holds ~100 MB)."""

    def __init__(self, size: int = 3):
        self.size = size
        self._items: OrderedDict = OrderedDict()
        self.hits = 0
        self.misses = 0

    def get(self, key):
        fn = self._items.get(key)
        if fn is None:
            self.misses += 1
            return None
        self.hits += 1
        self._items.move_to_end(key)
        return fn

    def put(self, key, fn) -> None:
        self._items[key] = fn
        self._items.move_to_end(key)
        while len(self._items) > self.size:
            self._items.popitem(last=False)

    def clear(self) -> None:
        self._items.clear()
        self.hits = self.misses = 0


NLPSOL_CACHE = SolverCache(4)  # a schedule's fine grid (warm-start and plain options) and two coarse grids
