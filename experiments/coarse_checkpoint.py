"""The first coarse grid's largest violation at fixed iterations, per height: what ``solver.coarse_retry_after``
and ``solver.coarse_retry_violation`` separate.

    OMP_NUM_THREADS=1 taskset -c 0 python experiments/coarse_checkpoint.py [--heights 0.23:0.51:0.01] [--tw 10 0]
        [--schedule FILE] [--at 30 40 50]

For each height (and ``time_weight``), the schedule's first coarse grid (``solver.coarse_knots``) is solved
cold from the default guess, as the coarse-to-fine start does, with no checkpoint; one line per case
(``TR``): its iterations and verdict, and the largest violation of its iterate (the NLP's units, as the
progress lines and the checkpoint measure it) at each iteration of ``--at`` ("-" where it had already
converged), and the smallest violation from iteration 20 to the last of ``--at``.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

import ollie_mb.solve.solver as S
from ollie_mb.problem import as_problem
from ollie_mb.schedule import load_schedule


def heights(text: str) -> list[float]:
    if ":" in text:
        a, b, step = (float(t) for t in text.split(":"))
        return [round(a + i * step, 6) for i in range(int(round((b - a) / step)) + 1)]
    return [float(t) for t in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--heights", default="0.23:0.51:0.01", help="a:b:step or comma-separated (m)")
    ap.add_argument("--tw", type=float, nargs="*", default=[10.0, 0.0], help="time_weight values")
    ap.add_argument("--schedule", default=None, help="default: the default schedule")
    ap.add_argument("--at", type=int, nargs="*", default=[30, 40, 50], help="iterations to report")
    args = ap.parse_args()
    trace: list[float] = []

    def sink(item: dict) -> None:
        trace.append(item["violation"])

    sink.every = 1
    for tw in args.tw:
        for h in heights(args.heights):
            p = as_problem(load_schedule(args.schedule, {"jump_height": h, "time_weight": tw}))
            p = dataclasses.replace(p, solver=dataclasses.replace(p.solver, coarse_retry_after=0))  # no checkpoint
            C = S._coarse_solver(p, p.rule, sink)
            trace.clear()
            _, st = C._call(C.solver, x0=S.default_guess(C.nlp), stage="coarse")
            t = np.array(trace)
            at = " ".join(f"@{n} {t[n]:8.2e}" if n < len(t) else f"@{n} {'-':>8s}" for n in args.at)
            tail = t[20:max(args.at) + 1]
            low = f"{tail.min():8.2e}" if tail.size else "-"
            print(f"TR tw {tw:g} {h:.3f} knots {C.nlp.total_knots} iterations {st['iter_count']:3d} "
                  f"{st['return_status']:28s} {at} min20-{max(args.at)} {low}", flush=True)


if __name__ == "__main__":
    main()
