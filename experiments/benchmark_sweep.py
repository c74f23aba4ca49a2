"""Throughput of ``ollie-mb sweep`` on this machine: the local process pool against a Dask LocalCluster.

    python experiments/benchmark_sweep.py            # 20-point grid, 2 processes / 2 workers, 3 runs each
    python experiments/benchmark_sweep.py --quick    # one run each

The grid: the shipped ollie (``ollie.yaml``) over wheelbase ``L`` (5 values) x
requested height ``jump_height`` (4 values) = 20 points, ``knots`` per phase
(default 10), warm starts as usual, each run into an empty folder (nothing
reused).  A run's wall time includes starting the pool or the cluster (what a
user waits for); throughput = solves / wall time.  Runs alternate between the
two executors so that the machine's other load falls on both alike; the
figures are medians.  Also printed: the IPOPT iterations of each run (the work
done differs a little with the warm-start order) and how many solves reused an
NLP a worker had built for an earlier point (``jump_height`` enters only the
bounds, so points of one ``L`` share one NLP).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("OMP_NUM_THREADS", "1")

from ollie_mb.sweep import run_sweep  # noqa: E402

L_VALUES = [0.45, 0.475, 0.5, 0.525, 0.55]
HEIGHTS = [0.28, 0.3, 0.32, 0.34]


def one_run(scheduler, jobs: int, knots: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="ollie-mb-bench-") as tmp:
        t0 = time.perf_counter()
        res = run_sweep(None, ["L", "jump_height"], [L_VALUES, HEIGHTS], {"knots": knots}, jobs=jobs,
                        out=Path(tmp) / "grid", progress=False, scheduler=scheduler, maps=[])
        wall = time.perf_counter() - t0
        infos = [json.loads((Path(r["folder"]) / "solution.json").read_text()) for r in res.rows
                 if (Path(r["folder"]) / "solution.json").is_file()]
    return {"wall_s": wall, "solves": len(res.rows), "ok": sum(bool(r.get("success")) for r in res.rows),
            "iterations": sum(int(i.get("iterations") or 0) for i in infos),
            "reused_solver": sum(bool((i.get("sweep") or {}).get("reused_solver")) for i in infos)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2, help="processes / LocalCluster workers (default 2)")
    ap.add_argument("--knots", type=int, default=10, help="knots per phase (default 10)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per executor (default 3)")
    ap.add_argument("--quick", action="store_true", help="one run per executor")
    args = ap.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    runs = {"process pool": [], "LocalCluster": []}
    for i in range(repeats):
        for name, sched in (("process pool", None), ("LocalCluster", "local")):
            r = one_run(sched, args.jobs, args.knots)
            runs[name].append(r)
            print(f"run {i + 1}, {name:>12}: {r['solves']} solves ({r['ok']} solved) in {r['wall_s']:.1f} s, "
                  f"{60 * r['solves'] / r['wall_s']:.1f} solves/min, {r['iterations']} iterations, "
                  f"{r['reused_solver']} reused a shared NLP", flush=True)
    print()
    print(f"20-point grid (L x jump_height, {args.knots} knots per phase), {args.jobs} processes / workers, "
          f"median of {repeats} run(s), load average at the end {os.getloadavg()[0]:.1f}:")
    print(f"{'executor':>14} {'wall s':>8} {'solves/min':>11} {'iterations':>11} {'shared NLP':>14}")
    med = {}
    for name, rs in runs.items():
        wall = statistics.median(r["wall_s"] for r in rs)
        med[name] = wall
        print(f"{name:>14} {wall:>8.1f} {60 * rs[0]['solves'] / wall:>11.1f} "
              f"{statistics.median(r['iterations'] for r in rs):>11.0f} "
              f"{statistics.median(r['reused_solver'] for r in rs):>14.0f}")
    print(f"LocalCluster / process pool wall time: {med['LocalCluster'] / med['process pool']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
