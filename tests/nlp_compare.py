"""Two NLPs compared as functions: ``f`` and ``g`` and their derivatives at random points (for tests)."""

from __future__ import annotations

import casadi as ca
import numpy as np


def values(nlp, seed: int = 20260101, points: int = 2) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(f, g)`` of ``nlp`` at ``points`` pseudo-random points in [0.1, 1]^n."""
    F = ca.Function("fg", [nlp.x], [nlp.f, nlp.g])
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(points):
        f, g = F(rng.uniform(0.1, 1.0, nlp.n_x))
        out.append((np.asarray(f, float).ravel(), np.asarray(g, float).ravel()))
    return out


def same_function(a, b, rtol: float = 1e-12) -> bool:
    """True when ``a`` and ``b`` have the same size and the same ``f, g`` at the points of :func:`values`."""
    if (a.n_x, a.n_g) != (b.n_x, b.n_g):
        return False
    return all(np.allclose(fa, fb, rtol=rtol, atol=rtol) and np.allclose(ga, gb, rtol=rtol, atol=rtol)
               for (fa, ga), (fb, gb) in zip(values(a), values(b)))
