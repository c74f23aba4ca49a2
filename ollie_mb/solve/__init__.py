"""Solving a schedule: IPOPT's options, the default guess, warm start, coarse-to-fine, progress.

| module | one job |
|---|---|
| ``solver.py`` | :class:`Solver` (build the NLP once, run IPOPT from many starts), :func:`solve`; a failed solve is a result; NLPs shared in a process between problems that differ in bounds |
| ``options.py`` | IPOPT's options (every solve's, a warm start's, the fine stage's) and the check that IPOPT accepts a schedule's |
| ``guess.py`` | the default initial guess from the schedule alone; a warm start resampled from another trajectory |
| ``record.py`` | a solution vector as a Trajectory: efforts, impulses, energies, report figures (``solution.json``'s fields) |
| ``coarse.py`` | the coarse grid of a schedule; its solution and multipliers mapped onto the fine grid |
| ``progress.py`` | IPOPT's iteration callback: a progress line every few iterations |
| ``summary.py`` | a result in words: the summary lines of ``ollie-mb solve``, why a solve failed, the optimal design's schedule |

``ollie_mb.solve(schedule)`` is :func:`solver.solve` (this package's module calls it,
see :mod:`ollie_mb._callable`).
"""

from __future__ import annotations

from .._callable import make_callable
from .options import check_ipopt_options
from .solver import Solver, solve

__all__ = ["Solver", "solve", "check_ipopt_options"]

make_callable(__name__, "solve")
