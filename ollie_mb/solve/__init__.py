"""Solving a schedule: IPOPT's options, the default guess, warm start, coarse-to-fine, progress.

| module | one job |
|---|---|
| ``solver.py`` | :class:`Solver` (build the NLP once, run IPOPT from many starts), :func:`solve`; a failed solve is a result; NLPs shared in a process between problems that differ in bounds |
| ``guess.py`` | the default initial guess from the schedule alone |
| ``coarse.py`` | the coarse grid of a schedule; its solution and multipliers mapped onto the fine grid |
| ``progress.py`` | IPOPT's iteration callback: a progress line every few iterations |
| ``summary.py`` | a result in words: the summary lines of ``ollie-mb solve``, why a solve failed, the optimal design's schedule |

``ollie_mb.solve(schedule)`` is :func:`solver.solve` (this package's module calls it,
see :mod:`ollie_mb._callable`).
"""

from __future__ import annotations

from .._callable import make_callable
from .solver import Solver, check_ipopt_options, solve

__all__ = ["Solver", "solve", "check_ipopt_options"]

make_callable(__name__, "solve")
