"""The whole ``ollie-mb solve`` process with the on-disk cache of compiled NLP functions off, cold and warm.

    python experiments/benchmark_cache.py --runs 5 [--args "--set knots=40" --build-args "--set knots=40"]
        [--code a093081=/work/oldvenv/bin/python#off --code 19d538b=/work/devvenv/bin/python@/work/wt/prev]

Each run is a fresh process (``OMP_NUM_THREADS=1``), working directory a temporary folder:

- ``off``: ``OLLIE_MB_CACHE=off`` (the SX graphs, nothing started: the behaviour before the cache);
- ``cold``: an empty cache folder per run: the SX graphs, and the detached builders the run starts
  (ended by their process ids after the run, so they do not load the next one; their start is in the time);
- ``warm``: a cache built once beforehand (``ollie-mb cache build``): both grids' libraries loaded.

Prints each run's wall time, the medians, the iterations and objective of each mode (they must agree),
``info.nlp_source`` and, for one more warm run under cProfile, where the time goes.
"""

from __future__ import annotations

import argparse
import json
import os
import pstats
import shlex
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _kill_builders(folder: Path) -> int:
    """End the background builders a run started in ``folder`` (their pids are in the build logs)."""
    n = 0
    for log in folder.glob("nlp/*.log"):
        for line in log.read_text(errors="replace").splitlines():
            if (": building " in line or ": queued by " in line) and " pid " in line:
                pid = int(line.split(" pid ")[1].split(":")[0])
                try:
                    os.killpg(os.getpgid(pid), signal.SIGTERM)
                    n += 1
                    break
                except (ProcessLookupError, PermissionError):
                    pass
    return n


def run(cmd: list[str], env: dict, cwd: Path) -> tuple[float, dict]:
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 1, 3):
        raise SystemExit(f"{' '.join(cmd)}: exit {p.returncode}\n{p.stderr}")
    info = json.loads((cwd / "out" / "solution.json").read_text())
    return wall, info


def _codes(specs: list[str], modes: list[str], args: str) -> list[tuple[str, str, str | None, list[str], str]]:
    """(label, python, PYTHONPATH or None, modes, solve's options) of this checkout and of each
    ``--code LABEL=PYTHON[@PATH][#MODES][|OPTIONS]`` (OPTIONS: that code's own, instead of ``--args``)."""
    here = str(Path(__file__).resolve().parents[1])
    out = [("now", sys.executable, os.environ.get("PYTHONPATH") or here, modes, args)]
    for spec in specs:
        label, rest = spec.split("=", 1)
        rest, bar, own = rest.partition("|")
        rest, _, m = rest.partition("#")
        py, _, path = rest.partition("@")
        out.append((label, py, path or None, m.split(",") if m else modes, own if bar else args))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--args", default="", help="more options of ollie-mb solve")
    ap.add_argument("--build-args", default="", help="options of ollie-mb cache build (--set, --schedule) "
                                                    "naming the same NLP as --args")
    ap.add_argument("--modes", default="off,cold,warm")
    ap.add_argument("--warm-cache", default=None, help="a cache folder already holding the libraries (default: "
                                                       "built here first, in the foreground)")
    ap.add_argument("--code", action="append", default=[], metavar="LABEL=PYTHON[@PYTHONPATH][#MODES]",
                    help="another code measured in the same run, interleaved with this checkout: its Python (a "
                         "venv with it installed, or with PYTHONPATH its tree), the modes to run it in (default "
                         "--modes; a release without the cache: #off), its own solve options after '|' (a release "
                         "without time_weight solves the paper's objective as it is); repeatable")
    a = ap.parse_args()
    base = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    tmp = Path(tempfile.mkdtemp(prefix="bench-cache-"))
    warm_cache = Path(a.warm_cache) if a.warm_cache else tmp / "warm-cache"
    modes = a.modes.split(",")
    codes = _codes(a.code, modes, a.args)
    if "warm" in modes and not a.warm_cache:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "ollie_mb.cli", "cache", "build", *shlex.split(a.build_args)],
                       env={**base, "OLLIE_MB_CACHE": str(warm_cache)}, cwd=tmp, check=True, stdout=subprocess.DEVNULL)
        print(f"warm cache built in the foreground: {time.perf_counter() - t0:.1f} s", flush=True)
    for label, py, path, cmodes, cargs in codes[1:]:  # a code's own records beside the shared libraries: one run first
        if "warm" in cmodes:
            cwd = tmp / f"{label}-prime"
            cwd.mkdir()
            run([py, "-m", "ollie_mb.cli", "solve", "--out", "out", *shlex.split(cargs)],
                {**base, "OLLIE_MB_CACHE": str(warm_cache), **({"PYTHONPATH": path} if path else {})}, cwd)
    results = {(label, m): ([], []) for label, _, _, cm, _ in codes for m in cm}
    for i in range(a.runs):  # the codes and modes interleaved: a shared machine's load falls on each alike
        for label, py, path, cmodes, cargs in codes:
            solve = [py, "-m", "ollie_mb.cli", "solve", "--out", "out", *shlex.split(cargs)]
            env = {**base, **({"PYTHONPATH": path} if path else {})}
            if not path:
                env.pop("PYTHONPATH", None)
            for mode in cmodes:
                cwd = tmp / f"{label}-{mode}-{i}"
                cwd.mkdir()
                cache = {"off": "off", "cold": str(cwd / "cache"), "warm": str(warm_cache)}[mode]
                wall, info = run(solve, {**env, "OLLIE_MB_CACHE": cache}, cwd)
                if mode == "cold":
                    time.sleep(0.5)  # the builder (forked as the run ended) writes its pid
                killed = _kill_builders(cwd / "cache") if mode == "cold" else 0
                results[(label, mode)][0].append(wall)
                results[(label, mode)][1].append(info)
                start = info.get("start") if isinstance(info.get("start"), dict) else {}
                print(f"{label} {mode} run {i + 1}: {wall:.2f} s, nlp_source {info.get('nlp_source')} (coarse "
                      f"{(start.get('coarse') or {}).get('nlp_source')}), build {info.get('build_time_s', float('nan')):.2f} s, "
                      f"IPOPT {info.get('ipopt_time_s', float('nan')):.2f} s, iterations {info['iterations']}, "
                      f"objective {info['objective']!r}" + (f", builders ended {killed}" if mode == "cold" else ""),
                      flush=True)
    for (label, mode), (walls, infos) in results.items():
        print(f"{label} {mode}: median {statistics.median(walls):.2f} s (min {min(walls):.2f}, max {max(walls):.2f}); "
              f"median build {statistics.median(i.get('build_time_s', float('nan')) for i in infos):.2f} s, "
              f"IPOPT {statistics.median(i.get('ipopt_time_s', float('nan')) for i in infos):.2f} s", flush=True)
    now = {m: v for (label, m), v in results.items() if label == "now"}
    for (label, mode), (walls, _) in results.items():
        for m, (w, _) in now.items():
            if label != "now":
                print(f"ratio {label} {mode} / now {m}: {statistics.median(walls) / statistics.median(w):.2f}")
    results = now
    solve = [sys.executable, "-m", "ollie_mb.cli", "solve", "--out", "out", *shlex.split(a.args)]
    if "warm" in results:
        cwd = tmp / "warm-profile"
        cwd.mkdir()
        prof = cwd / "warm.prof"
        subprocess.run([sys.executable, "-m", "cProfile", "-o", str(prof), *solve[1:]],
                       env={**base, "OLLIE_MB_CACHE": str(warm_cache)}, cwd=cwd, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        st = pstats.Stats(str(prof)).stats
        want = {"cli/__init__.py:<module>": "imports (the CLI and what it loads)",
                "schedule/loader.py:load_schedule": "schedule and model load",
                "formulation.py:build_nlp": "build_nlp (SX graphs, fine + coarse)",
                "nlpcache.py:fingerprint": "fingerprints",
                "compiled.py:load": "library loads (checks included)",
                "solver.py:run": "solve (IPOPT, coarse + fine, and the trajectory)",
                "verify/checks.py:verify_trajectory": "verify",
                "trajectory.py:write": "files"}
        print("\nwarm run, where the time goes (cProfile, cumulative s):")
        for (f, _, n), (_, _, _, ct, _) in st.items():
            for k, label in want.items():
                fk, nk = k.rsplit(":", 1)
                if f.endswith(fk) and n == nk:
                    print(f"  {ct:6.2f}  {label}")
        total = max(v[3] for v in st.values())
        print(f"  {total:6.2f}  the whole profile")
    if len(results) > 1:
        ref = next(iter(results.values()))[1][0]
        same = all(i["iterations"] == ref["iterations"] and abs(i["objective"] - ref["objective"]) <= 1e-9 * abs(ref["objective"])
                   for _, infos in results.values() for i in infos)
        print(f"\nsame iterations and objective in every mode: {same}")


if __name__ == "__main__":
    main()
