"""Loaded by each worker of a LocalCluster that ``ollie-mb sweep --scheduler local`` starts (Dask's
``distributed.worker.preload``): the solve's modules are imported as the worker starts, while the client
plans the sweep, instead of on the worker's first task (~1 s: CasADi, Pinocchio, the bridge, matplotlib)."""

from __future__ import annotations


def dask_setup(worker) -> None:  # Dask's preload hook
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401

    import ollie_mb.plots  # noqa: F401
    import ollie_mb.solve.solver  # noqa: F401
    import ollie_mb.sweep.worker  # noqa: F401
    import ollie_mb.symbolic  # noqa: F401
