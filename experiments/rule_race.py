"""Which integration rule reaches 1 mm apex error at the lowest total time (cold solves, medians).

For each ``rule:knots`` pair and jump height: build the NLP and solve it from the
default guess ``--runs`` times (one core), and print the medians of the build time,
the solve time and their sum, the iterations, and the apex error of the
independent re-simulation (:func:`experiments.accuracy.measure`).  The pairs to
race are the coarsest grids at which each rule meets 1 mm in
``experiments/accuracy.py --cold`` (see experiments/README.md).

    python experiments/rule_race.py --height 0.3 --pairs trapezoidal:25 hermite_simpson:25
    python experiments/rule_race.py --height 0.5 --pairs trapezoidal:200 hermite_simpson:50
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from accuracy import measure  # noqa: E402

from ollie_mb.schedule import load_schedule  # noqa: E402
from ollie_mb.solve.solver import Solver  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--height", type=float, default=0.3, help="jump height (m)")
    ap.add_argument("--pairs", nargs="+", required=True, metavar="RULE:TOTAL_KNOTS")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args(argv)
    # runs outer, pairs inner: on a shared machine the load drifts, and interleaving shares it out
    res = {pair: {"build": [], "solve": [], "its": [], "ok": [], "last": None} for pair in args.pairs}
    for _ in range(args.runs):
        for pair in args.pairs:
            rule, total = pair.split(":")
            sch = load_schedule(None, {"knots": int(total) // 5, "jump_height": args.height, "rule": rule})
            t0 = time.perf_counter()
            solver = Solver.create(sch)
            r = res[pair]
            r["build"].append(time.perf_counter() - t0)
            traj = solver.run()
            r["solve"].append(traj.info["solve_time_s"])
            r["its"].append(traj.info["iterations"])
            r["ok"].append(traj.success)
            r["last"] = (traj, sch)
    for pair in args.pairs:
        rule, total = pair.split(":")
        r = res[pair]
        traj, sch = r["last"]
        err = measure(traj, sch)["apex_err_mm"] if traj.success else float("nan")
        tot = [b + s for b, s in zip(r["build"], r["solve"])]
        print(f"h={args.height:.2f} {rule:<16} {int(total):>4} knots: total {statistics.median(tot):6.2f} s (build "
              f"{statistics.median(r['build']):.2f} + solve {statistics.median(r['solve']):.2f}; medians of {args.runs}), "
              f"iterations {sorted(set(r['its']))}, solved {sum(r['ok'])}/{len(r['ok'])}, apex error {err:.3g} mm", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
