"""How long ``ollie-mb verify`` takes on a solved folder, against an older checkout.

For each checkout (this one, and ``--baseline DIR`` if given: a source tree with
its compiled bridge, put first on ``PYTHONPATH``), ``--runs`` times, interleaved:

- ``ollie-mb verify FOLDER`` as a new process (wall, user and system CPU seconds:
  start-up, loading the schedule and model, the re-simulation, the report);
- ``verify_trajectory`` alone in a fresh process (wall and CPU seconds of the check).

Prints the medians, the verdicts, and the ratios baseline / this checkout.

    ollie-mb solve --out /tmp/vh_out --no-verify
    git archive a093081 | tar -x -C /tmp/base && cp ollie_mb/_pinocchio_casadi.abi3.so /tmp/base/ollie_mb/
    python experiments/verify_speed.py /tmp/vh_out --baseline /tmp/base
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
INPROC = """
import json, sys, time
from ollie_mb.trajectory import Trajectory
try:
    from ollie_mb.verify import verify_trajectory
    schedule_of = Trajectory.load_schedule  # since the house round: the one way back from a folder
except (ImportError, AttributeError):
    try:
        from ollie_mb.verify import schedule_of, verify_trajectory  # the package, or the older module ollie_mb/verify.py
    except ImportError:  # the checkouts in between: ollie_mb/verification.py
        from ollie_mb.verification import schedule_of, verify_trajectory
t = Trajectory.read(sys.argv[1]); s = schedule_of(t)
w, c = time.perf_counter(), time.process_time()
r = verify_trajectory(t, s)
print(json.dumps([time.perf_counter() - w, time.process_time() - c, r["ok"]]))
"""


def _env(tree: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return env


def _cli(tree: Path, folder: str) -> tuple[float, float, int]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", "import sys; from ollie_mb.cli import main; sys.exit(main())", "verify", folder],
                       env=_env(tree), cwd="/", capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, p.returncode


def _inproc(tree: Path, folder: str) -> tuple[float, float, bool]:
    import json

    p = subprocess.run([sys.executable, "-c", INPROC, folder], env=_env(tree), cwd="/", capture_output=True, text=True,
                       check=True)
    return tuple(json.loads(p.stdout.strip().splitlines()[-1]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", help="a solved trajectory folder")
    ap.add_argument("--baseline", help="an older source tree (with its compiled bridge) to compare with")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args(argv)
    trees = {"this": HERE}
    if args.baseline:
        trees["baseline"] = Path(args.baseline).resolve()
    res = {k: {"cli_wall": [], "cli_cpu": [], "cli_rc": [], "wall": [], "cpu": [], "ok": []} for k in trees}
    for _ in range(args.runs):
        for name, tree in trees.items():
            w, c, rc = _cli(tree, args.folder)
            r = res[name]
            r["cli_wall"].append(w), r["cli_cpu"].append(c), r["cli_rc"].append(rc)
            w, c, ok = _inproc(tree, args.folder)
            r["wall"].append(w), r["cpu"].append(c), r["ok"].append(ok)
    med = {k: {m: statistics.median(v) for m, v in r.items() if m not in ("cli_rc", "ok")} for k, r in res.items()}
    print(f"ollie-mb verify {args.folder}: medians of {args.runs} (load average now {os.getloadavg()[0]:.1f})")
    for name, m in med.items():
        print(f"  {name:<9} {str(trees[name]):<28} command: wall {m['cli_wall']:6.2f} s, CPU {m['cli_cpu']:5.2f} s "
              f"(exit {sorted(set(res[name]['cli_rc']))}); verify_trajectory alone: wall {m['wall']:6.2f} s, "
              f"CPU {m['cpu']:5.2f} s (ok {sorted(set(res[name]['ok']))})")
    if "baseline" in med:
        b, t = med["baseline"], med["this"]
        print(f"  ratio baseline / this: command wall {b['cli_wall'] / t['cli_wall']:.2f}x, CPU "
              f"{b['cli_cpu'] / t['cli_cpu']:.2f}x; verify_trajectory wall {b['wall'] / t['wall']:.2f}x, "
              f"CPU {b['cpu'] / t['cpu']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
