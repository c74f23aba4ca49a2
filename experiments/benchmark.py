"""Benchmark: build and solve the default 500-knot ollie, cold, on one core.

    python experiments/benchmark.py [--runs 3] [--heights 0.3 0.5] [--rule euler]

Prints, per jump height, the median over ``--runs`` of the NLP build time, the
IPOPT wall time, the iterations, and where the solve time goes (CasADi function
evaluations against IPOPT's own work, mostly the sparse linear solver).  Each
run builds the NLP afresh and starts from the default initial guess.  BLAS and
OpenMP are held to one thread, so the figures are one core's.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402


def run_once(height: float, rule: str | None, knots: int | None):
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve import Solver

    over = {"jump_height": height}
    if knots:
        over["knots"] = knots
    if rule:
        over["rule"] = rule
    sch = load_schedule(None, over)
    t0 = time.perf_counter()
    solver = Solver.create(sch)
    build = time.perf_counter() - t0
    traj = solver.run()
    st = solver.solver.stats()
    fun = sum(st.get(f"t_wall_{k}", 0.0) or 0.0 for k in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l"))
    return dict(build=build, solve=traj.info["solve_time_s"], iters=traj.info["iterations"], fun=fun,
                status=traj.info["status"], ok=traj.success, nvar=int(solver.nlp.x.shape[0]), ncon=int(solver.nlp.g.shape[0]),
                knots=traj.info["knots"], rule=traj.info["rule"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3, help="runs per height (median reported; default 3)")
    ap.add_argument("--heights", type=float, nargs="+", default=[0.3, 0.5], help="jump heights, m (default 0.3 0.5)")
    ap.add_argument("--rule", choices=["euler", "trapezoidal", "hermite_simpson"], help="integration rule (default: the schedule's)")
    ap.add_argument("--knots", type=int, help="knots per phase (default: the schedule's, 100 -> 500 in all)")
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}; "
          f"one thread for BLAS/OpenMP; {args.runs} cold runs per height")
    rows = []
    for h in args.heights:
        runs = [run_once(h, args.rule, args.knots) for _ in range(args.runs)]
        med = {k: statistics.median(r[k] for r in runs) for k in ("build", "solve", "iters", "fun")}
        rows.append((h, runs, med))
        print(f"  height {h:.2f} m: " + ", ".join(f"{r['status']} {r['iters']} it {r['solve']:.2f} s" for r in runs), flush=True)
    r0 = rows[0][1][0]
    print(f"\nNLP: {r0['nvar']} variables, {r0['ncon']} constraints, {r0['knots']} knots, rule {r0['rule']}")
    print(f"{'height (m)':>10} {'build (s)':>10} {'solve (s)':>10} {'iterations':>10} {'s/iter':>8} {'f-evals (s)':>11} {'IPOPT+linsol (s)':>16}  status")
    for h, runs, med in rows:
        ok = sum(r["ok"] for r in runs)
        print(f"{h:>10.2f} {med['build']:>10.3f} {med['solve']:>10.3f} {med['iters']:>10.0f} {med['solve'] / max(med['iters'], 1):>8.4f} "
              f"{med['fun']:>11.3f} {med['solve'] - med['fun']:>16.3f}  {ok}/{len(runs)} solved")
    print("\n(medians; f-evals = CasADi evaluation of objective, constraints, Jacobian and Hessian;"
          " the rest is IPOPT's own work, mostly the MUMPS factorizations)")


if __name__ == "__main__":
    main()
