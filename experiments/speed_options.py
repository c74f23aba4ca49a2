"""IPOPT options of the coarse-to-fine start, measured: candidates x heights, in one process.

    python experiments/speed_options.py VARIANTS [--heights 0.25 0.3 ...] [--max] [--tw 0] [--repeat 3]

``VARIANTS`` is a JSON list (inline or a file) of candidates, each
``{"name": ..., "solver": {SolverOptions fields}, "opts": {IPOPT options, both stages},
"coarse": {IPOPT options, coarse grids only}, "fine": {IPOPT options of the fine stage, on top of
WARM_START_OPTIONS and FINE_STAGE_OPTIONS}, "fine_replace": true (the fine options replace WARM_START_OPTIONS)}``.
Each case is the default schedule (or ``--schedule FILE``) at a jump height with ``time_weight`` ``--tw``
(0: the paper's objective, as experiments/benchmark.py solves it; negative: the schedule's own), and with ``--max`` the max-height schedule
``ollie_max.yaml``.  For each case the NLP is built once; each candidate runs the default cold
``Solver.run`` (coarse grid(s), then the fine grid) ``--repeat`` times.  One line per run
(``RES ...``): the iterations of the coarse grid(s) (``first+retry``) and of the fine grid, IPOPT's
wall time, and the process CPU time of each stage (robust on a shared machine; the iteration counts
are deterministic), the objective and the verdict.  Summarise with ``--summary FILE``.

Run pinned to one core with one BLAS thread, e.g.
``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 taskset -c 1 python experiments/speed_options.py ...``.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import time
from dataclasses import replace
from pathlib import Path

import ollie_mb.solve.solver as S
from ollie_mb.problem import as_problem
from ollie_mb.schedule import load_schedule
from ollie_mb.transcription.formulation import build_nlp

MAX_SCHEDULE = Path(__file__).resolve().parent / "schedules" / "ollie_max.yaml"


def run(args) -> None:
    base_warm, base_fine = dict(S.WARM_START_OPTIONS), dict(S.FINE_STAGE_OPTIONS)
    text = args.variants
    variants = json.loads(Path(text).read_text() if Path(text).is_file() else text)
    over = {} if args.tw is None else {"time_weight": args.tw}
    cases = [(f"{h:.2f}", args.schedule, {"jump_height": h, **over}) for h in args.heights]
    if args.max:
        cases.append(("max", str(MAX_SCHEDULE), {}))
    cpu: dict = {}
    call, coarse_solver = S.Solver._call, S._coarse_solver

    def timed_call(self, fn, stage="", **kw):
        t = time.process_time()
        out = call(self, fn, stage=stage, **kw)
        cpu[stage] = cpu.get(stage, 0.0) + time.process_time() - t
        return out

    S.Solver._call = timed_call
    for label, path, over in cases:
        p0 = as_problem(load_schedule(path, over))
        nlp0 = build_nlp(p0)
        for v in variants:
            so = replace(p0.solver, **v.get("solver", {}))
            so = replace(so, options={**dict(so.options), **v.get("opts", {})})
            p = replace(p0, solver=so)
            nlp = replace(nlp0, problem=p)
            S.WARM_START_OPTIONS.clear()
            if not v.get("fine_replace"):
                S.WARM_START_OPTIONS.update(base_warm)
            S.WARM_START_OPTIONS.update(v.get("fine", {}))
            S.FINE_STAGE_OPTIONS.clear()
            S.FINE_STAGE_OPTIONS.update(base_fine, **v.get("fine", {}))
            co = v.get("coarse", {})

            def with_coarse_options(*a, **kw):
                c = coarse_solver(*a, **kw)
                if c is not None:
                    c.ipopt.update(co)
                return c

            S._coarse_solver = with_coarse_options
            for _ in range(args.repeat):
                solver = S.Solver.create(p, nlp=nlp)
                cpu.clear()
                i = solver.run().info
                st = i.get("start") if isinstance(i.get("start"), dict) else {}
                c = st.get("coarse", {}) or {}
                first = st.get("coarse_first")
                cit = (f"{first['iterations']}+" if first else "") + str(c.get("iterations", 0))
                fit = i["iterations"] if st.get("fine") != "not tried" else 0
                cc, cf = cpu.get("coarse", 0.0), cpu.get("fine", 0.0) or cpu.get("", 0.0)
                print(f"RES {v.get('name', '?'):16s} {label:5s} coarse {cit:>7s} fine {fit:4d} "
                      f"IPOPT {i['ipopt_time_s']:6.3f}s CPU coarse {cc:.3f} fine {cf:.3f} total {cc + cf:.3f} "
                      f"f={i['objective']:.8f} ok={i['success']} viol={i['max_violation']:.1e} {i['status']}"
                      + (" then-cold" if st.get("then") else ""), flush=True)
            S._coarse_solver = coarse_solver
    S.WARM_START_OPTIONS.clear()
    S.WARM_START_OPTIONS.update(base_warm)
    S.FINE_STAGE_OPTIONS.clear()
    S.FINE_STAGE_OPTIONS.update(base_fine)
    S.Solver._call = call


LINE = re.compile(r"RES (\S+)\s+(\S+)\s+coarse\s+(\S+) fine\s+(\d+) IPOPT\s+([\d.]+)s CPU coarse ([\d.]+) "
                  r"fine ([\d.]+) total ([\d.]+) f=(\S+) ok=(\S+)")


def summary(path: str) -> None:
    """Medians per (case, candidate) of a file of RES lines."""
    rows: dict = {}
    for line in Path(path).read_text().splitlines():
        m = LINE.match(line)
        if m:
            name, case, cit, fit, ip, cc, cf, tot, f, ok = m.groups()
            rows.setdefault((case, name), []).append((cit, int(fit), float(ip), float(cc), float(cf), float(tot), f, ok))
    print(f"{'case':6s} {'candidate':16s} {'coarse':>7s} {'fine':>4s} {'CPU coarse':>10s} {'CPU fine':>8s} "
          f"{'ms/it fine':>10s} {'CPU total':>9s} {'IPOPT wall':>10s}  objective")
    for (case, name), rs in rows.items():
        med = lambda j: statistics.median(r[j] for r in rs)  # noqa: E731
        r0 = rs[0]
        print(f"{case:6s} {name:16s} {r0[0]:>7s} {r0[1]:4d} {med(3):10.3f} {med(4):8.3f} "
              f"{1000 * med(4) / max(r0[1], 1):10.1f} {med(5):9.3f} {med(2):10.3f}  {r0[6]}"
              + ("" if r0[7] == "True" else " NOT SOLVED"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variants", nargs="?", help="JSON list of candidates, inline or a file")
    ap.add_argument("--heights", type=float, nargs="*", default=[0.25, 0.3, 0.35, 0.4, 0.45, 0.5])
    ap.add_argument("--max", action="store_true", help="also the max-height schedule ollie_max.yaml")
    ap.add_argument("--tw", type=float, default=0.0,
                    help="time_weight of the schedule (default 0); a negative value: the schedule's own")
    ap.add_argument("--schedule", default=None, help="the schedule solved at the heights (default: the default one)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--summary", metavar="FILE", help="print the medians of a file of RES lines instead")
    args = ap.parse_args()
    if args.tw < 0:
        args.tw = None
    if args.summary:
        summary(args.summary)
    elif args.variants:
        run(args)
    else:
        ap.error("give VARIANTS or --summary FILE")


if __name__ == "__main__":
    main()
