"""``ollie-mb sweep`` (the command: :mod:`ollie_mb.cli.sweep`): one schedule solved over a range or a grid of parameters, locally or on Dask.

Modules, one job each:

| module | job |
|---|---|
| ``values`` | ``--values`` specs; how values are written in folder names |
| ``grid`` | the points (cartesian product or ``--zip``), scaled distances, seeds and warm-start order |
| ``worker`` | one solve as a worker runs it; the per-worker store of NLPs and their IPOPT solvers |
| ``executors`` | where solves run: the local process pool, or a Dask cluster |
| ``results`` | reuse of solved folders; the rows of ``summary.csv`` |
| ``figures`` | families, report curves, 2-D heat maps |
| ``core`` | the sweep: plan, run, write as results arrive |
"""

from .core import HTML_NAME, SUMMARY_NAME, SweepResult, plan, run_sweep, with_solver_options
from .grid import Item, distance, make_points, pick, scaled_coords, seeds
from .results import read_summary, reusable, summary_csv, summary_row
from .values import folder_name, format_value, parse_values, point_name
from .worker import solve_point

__all__ = ["run_sweep", "parse_values", "format_value", "folder_name", "point_name",
           "reusable", "read_summary", "SweepResult", "solve_point", "summary_row", "summary_csv",
           "make_points", "scaled_coords", "distance", "seeds", "pick", "Item", "plan", "with_solver_options",
           "SUMMARY_NAME", "HTML_NAME"]
