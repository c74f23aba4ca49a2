"""Progress while IPOPT runs: an iteration callback that hands the iterate's figures to a sink.

IPOPT calls CasADi's ``iteration_callback`` after every iteration with the
current ``x, f, g`` (and multipliers); :data:`PROGRESS` turns that into
``{"stage", "iteration", "objective", "violation"}`` (the violation is the
largest distance of ``g`` and ``x`` from their bounds, in the NLP's units) and
passes it to the sink of the running solve (``Solver.progress``), or does
nothing when there is none.  :func:`line_printer` makes the sink the CLI uses:
one line every ``every`` iterations on a stream.  Measured overhead: see
experiments/studies/speed_history.md, "Benchmark" (the figures are computed only for the
iterations that print).

A solve may also carry a checkpoint (``begin(..., checkpoint=(N, limit))``): at iteration ``N`` the
violation is computed and, when it is above ``limit``, the callback asks IPOPT to stop (its status
``User_Requested_Stop``; the iterate of that iteration is the result) and :attr:`Progress.stopped`
holds the violation.  :class:`~ollie_mb.solve.solver.Solver` uses it to give up a coarse grid that
cannot reach a request early (``solver.coarse_retry_after``).
"""

from __future__ import annotations

import sys
import time

import casadi as ca
import numpy as np


class _Callback(ca.Callback):
    """A CasADi callback for NLPs of ``nx`` variables and ``ng`` rows."""

    def __init__(self, owner: "Progress", nx: int, ng: int):
        ca.Callback.__init__(self)
        self.owner, self.nx, self.ng = owner, nx, ng
        self.construct(f"progress_{nx}_{ng}", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = {"x": self.nx, "f": 1, "g": self.ng, "lam_x": self.nx, "lam_g": self.ng, "lam_p": 0}[ca.nlpsol_out(i)]
        return ca.Sparsity.dense(n, 1)

    def eval(self, arg):
        return [1 if self.owner.step(arg) else 0]


class Progress:
    """One callback per NLP size, shared by every solver; ``begin``/``end`` frame a solve."""

    def __init__(self):
        self._callbacks: dict = {}
        self.sink = None
        self.nlp = None
        self.stage = ""
        self.iteration = -1
        self.checkpoint = None  # (iteration, violation limit) of the running solve, or None
        self.stopped = None  # the violation at the checkpoint when it stopped the solve, else None

    def callback(self, nx: int, ng: int) -> ca.Callback:
        cb = self._callbacks.get((nx, ng))
        if cb is None:
            cb = self._callbacks[(nx, ng)] = _Callback(self, nx, ng)
        return cb

    def begin(self, sink, nlp, stage: str = "", checkpoint: tuple | None = None) -> None:
        self.sink, self.nlp, self.stage, self.iteration = sink, nlp, stage, -1
        self.checkpoint, self.stopped = checkpoint, None

    def end(self) -> None:
        self.sink, self.nlp, self.checkpoint = None, None, None

    def step(self, arg) -> bool:
        """Called by IPOPT after each iteration; True asks it to stop (the checkpoint's verdict)."""
        self.iteration += 1
        check = self.checkpoint is not None and self.iteration == self.checkpoint[0]
        show = self.sink is not None and not self.iteration % getattr(self.sink, "every", 1)
        if self.nlp is None or not (check or show):
            return False
        viol = self.violation(arg)
        if show:
            self.sink({"stage": self.stage, "iteration": self.iteration, "objective": float(arg[1].full()[0, 0]),
                       "violation": viol})
        if check and viol > self.checkpoint[1]:
            self.stopped = viol
            return True
        return False

    def violation(self, arg) -> float:
        """The iterate's largest distance of ``g`` and ``x`` from their bounds (the NLP's units), >= 0."""
        nlp = self.nlp
        x = arg[0].full().ravel()
        g = arg[2].full().ravel()
        viol = 0.0
        if g.size:
            viol = max(viol, float(np.max(np.maximum(nlp.lbg - g, g - nlp.ubg))))
        if x.size:
            viol = max(viol, float(np.max(np.maximum(nlp.lbx - x, x - nlp.ubx))))
        return max(viol, 0.0)


PROGRESS = Progress()


def line_printer(stream=None, every: int = 10):
    """A sink that writes one line every ``every`` iterations (and the first) to ``stream`` (stderr)."""
    stream = stream or sys.stderr
    t0 = time.perf_counter()

    def sink(item: dict) -> None:
        stage = f"{item['stage']:<10} " if item["stage"] else ""
        stream.write(f"    {stage}iteration {item['iteration']:4d}  objective {item['objective']:12.6g}  "
                     f"violation {item['violation']:9.2e}  ({time.perf_counter() - t0:5.1f} s)\n")
        stream.flush()

    sink.every = every  # Progress computes the figures only for these iterations
    return sink
