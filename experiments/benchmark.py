"""Benchmark: this checkout against a previous release, on one core, as medians.

    python experiments/benchmark.py [--runs 5] [--heights 0.25 0.3 0.4 0.5] [--old-venv /work/oldvenv]
                                    [--old-commit a093081] [--no-process] [--no-old]
                                    [--infeasible 0.55 2] [--sweep-runs 3]

For each case (the default 500-knot ollie at each height, and the max-height
schedule ``ollie_max.yaml``) and for each code (this checkout, and the release
installed in ``--old-venv``), ``--runs`` fresh processes each measure:

- ``build``: loading the schedule and model and creating the solver
  (``Solver.create``: the NLP's SX graph, CasADi's ``nlpsol``, and here also the
  coarse grid's);
- ``first``: the first solve in the process (``Solver.run`` from the default
  start), and ``IPOPT``: the time inside IPOPT's calls (coarse and fine grids
  together for a coarse-to-fine start);
- ``second``: a second ``Solver.create`` + ``run`` in the same process at
  another height (``jump_height`` + 0.02 m; this checkout shares the NLP and its
  IPOPT function between problems that differ only in bounds, the old release
  builds again);
- iterations (fine grid; ``+N`` the coarse grid's) and ms per IPOPT iteration.

This checkout's runs set ``time_weight=0`` (:data:`SAME_PROBLEM`): the previous
release had no time term, so that is the same problem (the same optimum).

Then the whole ``ollie-mb solve --no-verify --no-plot`` process (start-up,
load, build, solve, files) for both, cold (nothing of the NLP kept anywhere
between processes: this checkout has no cache of any kind), alternating
between the codes, with each run's objective read from its ``solution.json``
(the same problem: the paper's objective); ``--with-verify`` adds the
default command with verification and figure.

Then (this checkout only) the requests the default schedule cannot meet
(``--infeasible``, default 0.55 and 2 m: whole ``ollie-mb solve --height H``
processes, their exit code and verdict), and the Fig. 5 sweep
(``--sweep-runs``: ``ollie-mb sweep --param jump_height --values
0.25:0.55:0.05 --set time_weight=0`` on every CPU), with the load average.

Every process runs with one BLAS/OpenMP thread and, where ``taskset`` exists,
pinned to CPU 0.  The machine may be shared: the figures are medians, and the
iteration counts (deterministic) are the robust comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# The previous release solved the paper's objective: this checkout's default schedule adds a time
# term (time_weight 10, issue 11), so its runs here set it to 0 to solve the same problem.
SAME_PROBLEM = {"time_weight": 0.0}
WORKER = r"""
import json, sys, time
t0 = time.perf_counter()
from ollie_mb.schedule import load_schedule
try:
    from ollie_mb.solve.solver import Solver
except ImportError:  # the previous release: ollie_mb/solve.py
    from ollie_mb.solve import Solver
path, over = sys.argv[1] or None, json.loads(sys.argv[2])
out = {}
for name in ("first", "second"):
    t = time.perf_counter()
    if name == "second" and "jump_height" in over:
        over = dict(over, jump_height=over["jump_height"] + 0.02)
    sch = load_schedule(path, over)
    solver = Solver.create(sch)
    build = time.perf_counter() - t
    built = solver.build_time_s
    t = time.perf_counter()
    traj = solver.run()
    solve = time.perf_counter() - t
    late = max(solver.build_time_s - built, 0.0)  # a fine solver compiled lazily, after the coarse solve
    build, solve = build + late, solve - late
    i = traj.info
    start = i.get("start") if isinstance(i.get("start"), dict) else {}
    coarse = (start or {}).get("coarse") or {}
    out[name] = dict(build=build, solve=solve, ipopt=i.get("ipopt_time_s", i["solve_time_s"]),
                     iters=i["iterations"], coarse_iters=coarse.get("iterations", 0), ok=bool(i["success"]),
                     objective=i["objective"], status=i["status"])
    if sys.argv[3] == "once":
        break
print("RESULT " + json.dumps(out))
"""


def _env(old: bool) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", MPLBACKEND="Agg")
    env.setdefault("OLLIE_MB_CACHE", "off")  # the old release's on-disk cache, if it has one (this checkout has none)
    if old:
        env.pop("PYTHONPATH", None)
    else:
        env["PYTHONPATH"] = str(REPO)
    return env


CPU = "0"


def _pin() -> list[str]:
    return ["taskset", "-c", CPU] if shutil.which("taskset") else []


def run_worker(python: str, schedule: str, over: dict, old: bool) -> dict:
    cmd = _pin() + [python, "-c", WORKER, schedule, json.dumps(over), "once" if old else "twice"]
    res = subprocess.run(cmd, capture_output=True, text=True, env=_env(old), cwd=tempfile.gettempdir())
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("RESULT ")]
    if not line:
        raise RuntimeError(f"worker failed ({' '.join(cmd[:3])}): {res.stderr[-2000:]}")
    return json.loads(line[0][7:])


def run_process(exe: str, old: bool, out: Path, quick: bool = True) -> tuple[float, float | None]:
    """One whole ``ollie-mb solve`` process (``--no-verify --no-plot`` when ``quick``): (wall s, objective)."""
    same = [] if old else [a for k, v in SAME_PROBLEM.items() for a in ("--set", f"{k}={v}")]
    flags = ["--no-verify", "--no-plot"] if quick else []
    t = time.perf_counter()
    subprocess.run(_pin() + [exe, "solve", "--out", str(out), *same, *flags], capture_output=True, text=True,
                   env=_env(old), cwd=tempfile.gettempdir())
    wall = time.perf_counter() - t
    try:
        objective = float(json.loads((out / "solution.json").read_text())["objective"])
    except (OSError, ValueError, KeyError, TypeError):
        objective = None
    return wall, objective


def run_request(exe: str, height: float, out: Path) -> tuple[float, int, str]:
    """One whole ``ollie-mb solve --height H`` process on the default schedule (its own objective): (wall s, exit code, verdict)."""
    t = time.perf_counter()
    res = subprocess.run(_pin() + [exe, "solve", "--height", str(height), "--out", str(out), "--no-progress"],
                         capture_output=True, text=True, env=_env(False), cwd=tempfile.gettempdir())
    wall = time.perf_counter() - t
    said = [ln for ln in res.stderr.splitlines() if ln.startswith("ollie-mb:")]
    return wall, res.returncode, (said[-1] if said else "solved")


def run_sweep(exe: str, out: Path) -> tuple[float, str]:
    """The Fig. 5 sweep (7 heights 0.25-0.55 m, paper's objective) on every CPU, not pinned: (wall s, last line)."""
    shutil.rmtree(out, ignore_errors=True)
    t = time.perf_counter()
    res = subprocess.run([exe, "sweep", "--param", "jump_height", "--values", "0.25:0.55:0.05", "--set",
                          "time_weight=0", "--out", str(out), "--no-progress"],
                         capture_output=True, text=True, env=_env(False), cwd=tempfile.gettempdir())
    wall = time.perf_counter() - t
    lines = [ln for ln in res.stdout.splitlines() if "point(s) solved" in ln]
    return wall, (lines[-1][:90] if lines else res.stderr[-300:])


def load_average() -> str:
    try:
        return ", ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "?"


def med(values) -> float:
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="fresh processes per case and code (default 5)")
    ap.add_argument("--heights", type=float, nargs="+", default=[0.25, 0.3, 0.4, 0.5], help="jump heights, m")
    ap.add_argument("--old-venv", default="/work/oldvenv", help="venv with the previous release installed")
    ap.add_argument("--old-commit", default="a093081", help="that release's commit (for its max-height schedule)")
    ap.add_argument("--no-old", action="store_true", help="measure this checkout only")
    ap.add_argument("--no-process", action="store_true", help="skip the whole-process `ollie-mb solve` timing")
    ap.add_argument("--with-verify", action="store_true",
                    help="also time the whole default `ollie-mb solve` (verification and figure included)")
    ap.add_argument("--codes", nargs="+", choices=["new", "old"], default=["new", "old"], help="which codes to measure")
    ap.add_argument("--no-max", action="store_true", help="skip the max-height schedule")
    ap.add_argument("--cpu", default="0", help="the CPU every process is pinned to (default 0)")
    ap.add_argument("--infeasible", type=float, nargs="*", default=[0.55, 2.0],
                    help="heights (m) the default schedule cannot meet, answered by a whole `ollie-mb solve` "
                         "process each (default 0.55 2; none: skip)")
    ap.add_argument("--no-own-objective", dest="own_objective", action="store_false",
                    help="skip this checkout's solves of the default schedule at its own objective")
    ap.add_argument("--sweep-runs", type=int, default=3,
                    help="runs of the Fig. 5 sweep on every CPU (default 3; 0: skip)")
    args = ap.parse_args()
    global CPU
    CPU = args.cpu

    old_python = str(Path(args.old_venv) / "bin" / "python")
    have_old = not args.no_old and "old" in args.codes and Path(old_python).exists()
    codes = [c for c in args.codes if c == "new" or have_old]
    tmp = Path(tempfile.mkdtemp(prefix="ollie-bench-"))
    old_max = tmp / "ollie_max_old.yaml"
    if have_old:
        text = subprocess.run(["git", "-C", str(REPO), "show", f"{args.old_commit}:experiments/schedules/ollie_max.yaml"],
                              capture_output=True, text=True).stdout
        old_max.write_text(text)
    new_max = str(REPO / "experiments" / "schedules" / "ollie_max.yaml")
    cases = [(f"{h:.2f} m", "", "", {"jump_height": h}) for h in args.heights]
    if not args.no_max:
        cases.append(("max height", new_max, str(old_max), {}))

    print(f"{os.cpu_count()} cores, one BLAS/OpenMP thread, {('pinned to CPU ' + CPU) if _pin() else 'not pinned'}; "
          f"{args.runs} fresh processes per case; medians. This checkout ({REPO.name}) against "
          f"{args.old_commit if have_old else '(no old release)'}.", flush=True)
    rows = []
    for label, new_path, old_path, over in cases:
        for code in codes:
            runs = []
            for _ in range(args.runs):
                if code == "new":
                    runs.append(run_worker(sys.executable, new_path, {**SAME_PROBLEM, **over}, old=False))
                else:
                    runs.append(run_worker(old_python, old_path, over, old=True))
            f = [r["first"] for r in runs]
            c = [r["second"] for r in runs if "second" in r]
            row = dict(case=label, code=code, build=med(x["build"] for x in f), first=med(x["solve"] for x in f),
                       ipopt=med(x["ipopt"] for x in f), iters=med(x["iters"] for x in f),
                       coarse=med(x["coarse_iters"] for x in f),
                       second=med(x["build"] + x["solve"] for x in c) if c else med(x["build"] + x["solve"] for x in f),
                       ok=sum(x["ok"] for x in f), n=len(f), objective=med(x["objective"] for x in f))
            row["ms_it"] = 1000 * row["ipopt"] / max(row["iters"] + row["coarse"], 1)
            rows.append(row)
            print(f"  {label:>10} {code}: " + ", ".join(f"{x['status'][:14]} {x['iters']}+{x['coarse_iters']} it "
                                                      f"{x['ipopt']:.2f} s f={x['objective']:.4f}" for x in f), flush=True)

    print("\nper case (medians): build = schedule + model + Solver.create (s); first = first solve (s); IPOPT = inside "
          "IPOPT (s);\niterations = fine (+ coarse); second = create + solve at jump_height + 0.02 m in the same process (s)")
    hdr = f"{'case':>10} {'code':>4} {'build':>7} {'first':>7} {'IPOPT':>7} {'iterations':>11} {'ms/it':>7} {'second':>7} {'objective':>10}  solved"
    print(hdr)
    for r in rows:
        its = f"{r['iters']:.0f}" + (f"+{r['coarse']:.0f}" if r["coarse"] else "")
        print(f"{r['case']:>10} {r['code']:>4} {r['build']:>7.2f} {r['first']:>7.2f} {r['ipopt']:>7.2f} {its:>11} "
              f"{r['ms_it']:>7.1f} {r['second']:>7.2f} {r['objective']:>10.4f}  {r['ok']}/{r['n']}")
    if have_old and "new" in codes:
        print("\nratios old / new (medians):")
        print(f"{'case':>10} {'build':>7} {'first':>7} {'IPOPT':>7} {'build+first':>12} {'second':>7} {'iterations':>11}")
        for rn in rows:
            if rn["code"] != "new":
                continue
            ro = next(r for r in rows if r["case"] == rn["case"] and r["code"] == "old")
            print(f"{rn['case']:>10} {ro['build'] / rn['build']:>7.2f} {ro['first'] / rn['first']:>7.2f} "
                  f"{ro['ipopt'] / rn['ipopt']:>7.2f} {(ro['build'] + ro['first']) / (rn['build'] + rn['first']):>12.2f} "
                  f"{ro['second'] / rn['second']:>7.2f} {ro['iters'] / max(rn['iters'] + rn['coarse'], 1):>11.2f}")

    if args.own_objective and "new" in codes:
        print("\nthis checkout on the default schedule as shipped (its own objective, time_weight 10; a093081 has no "
              "such term), medians:")
        for h in args.heights:
            f = [run_worker(sys.executable, "", {"jump_height": h}, old=False)["first"] for _ in range(args.runs)]
            each = ", ".join(f"{x['ipopt']:.3f}" for x in f)
            print(f"  {h:.2f} m: IPOPT {med(x['ipopt'] for x in f):.3f} s (all: {each}), "
                  f"{med(x['iters'] for x in f):.0f} + {med(x['coarse_iters'] for x in f):.0f} iterations (fine + coarse), "
                  f"objective {med(x['objective'] for x in f):.4f}, solved {sum(x['ok'] for x in f)}/{len(f)}", flush=True)

    if not args.no_process:
        exes = [("new", str(Path(sys.executable).parent / "ollie-mb"), False)] if "new" in codes else []
        if have_old:
            exes.append(("old", str(Path(args.old_venv) / "bin" / "ollie-mb"), True))
        for quick in ([True, False] if args.with_verify else [True]):
            what = "--no-verify --no-plot" if quick else "verify and plot included"
            print(f"\nwhole `ollie-mb solve` process (default schedule, 0.3 m, paper's objective, {what}; cold, "
                  f"alternating; load average {load_average()}), s:")
            got: dict = {code: [] for code, _, _ in exes}
            for i in range(args.runs):
                for code, exe, old in exes:
                    got[code].append(run_process(exe, old, tmp / f"proc_{code}_{int(quick)}_{i}", quick))
            for code, _, _ in exes:
                times = [t for t, _ in got[code]]
                objs = sorted({f"{o:.10g}" for _, o in got[code] if o is not None})
                print(f"  {code}: median {med(times):.2f} (all: {', '.join(f'{t:.2f}' for t in times)}); "
                      f"objective {', '.join(objs) or 'none'}", flush=True)
            if len(exes) == 2:
                tn, to = med(t for t, _ in got["new"]), med(t for t, _ in got["old"])
                on = [o for _, o in got["new"] if o is not None]
                oo = [o for _, o in got["old"] if o is not None]
                rel = abs(med(on) - med(oo)) / abs(med(oo)) if on and oo else float("nan")
                print(f"  old / new: {to / tn:.2f}x; objectives differ by {rel:.1e} (relative)", flush=True)
    new_exe = str(Path(sys.executable).parent / "ollie-mb")
    if args.infeasible and "new" in codes:
        print(f"\nrequests the default schedule cannot meet: whole `ollie-mb solve --height H` processes "
              f"(pinned; load average {load_average()}), s:")
        for h in args.infeasible:
            runs = [run_request(new_exe, h, tmp / f"req_{h}_{i}") for i in range(args.runs)]
            print(f"  {h:g} m: median {med(r[0] for r in runs):.2f} (all: {', '.join(f'{r[0]:.1f}' for r in runs)}), "
                  f"exit {sorted({r[1] for r in runs})}; {runs[-1][2][:400]}", flush=True)
    if args.sweep_runs > 0 and "new" in codes:
        print(f"\nFig. 5 sweep (7 heights 0.25-0.55 m, time_weight 0, {os.cpu_count()} CPUs, not pinned; "
              f"load average {load_average()}), s:")
        runs = [run_sweep(new_exe, tmp / f"sweep_{i}") for i in range(args.sweep_runs)]
        print(f"  median {med(r[0] for r in runs):.2f} (all: {', '.join(f'{r[0]:.1f}' for r in runs)}); {runs[-1][1]}",
              flush=True)
    print(f"\nload average at the end: {load_average()}")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
