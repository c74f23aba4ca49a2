"""Solve a transcribed schedule with IPOPT (through CasADi, exact second derivatives).

The formulation (:mod:`ollie_mb.transcription`) and its resolution are separate:
:func:`solve` takes a schedule, builds the NLP (or takes one already built),
picks the initial point (the schedule's default guess, or a warm start from an
earlier :class:`~ollie_mb.trajectory.Trajectory`), runs IPOPT, and returns a
Trajectory whose ``info`` says how it went.  A failed solve is a result (status,
iterations, the largest violated constraint named in words), never an exception.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .guess import default_guess
from ..errors import InputError, ScheduleError
from .progress import PROGRESS as _PROGRESS
from ..problem import HybridProblem, as_problem
from ..trajectory import Trajectory
from ..transcription.formulation import HybridNLP, bounds_only_key, build_nlp

FEASIBILITY_TOL = 1e-6  # largest constraint violation accepted as "meets the schedule"


# IPOPT options of a start from a good point with its multipliers (the coarse-to-fine start):
# take the point as given and start the barrier parameter small, near where it ended.  ``mu_min``
# 1e-9 (IPOPT's default 1e-11): from such a start the adaptive barrier rule drops to 1e-10 at once,
# and a variable approaching its bound from a slack of 1e-3 then cuts every step to a fraction of
# it (the fraction-to-the-boundary rule; steps of 1e-4..1e-2 for 10-25 iterations).  With the floor
# at 1e-9 the fine grid of the default ollie (paper's objective) takes 17/18/17/21/19/46 iterations
# at 0.25-0.5 m instead of 18/22/19/22/20/47, the maximum height 20 instead of 24; the same optimum
# within 2e-8 relative (8e-7 for the maximum height), tol and constr_viol_tol unchanged
# (experiments/README.md, "Speed, round 4").
WARM_START_OPTIONS = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "mu_min": 1e-9,
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}

# On top of those, the fine stage of a coarse-to-fine start only (a schedule's own ``solver.options`` of the
# same names are kept): IPOPT's ``fast_step_computation`` (no residual check and iterative refinement of
# each step's linear solve; started from a converged coarse solution the fine stage's systems needed no
# inertia correction) and, with MUMPS, its approximate minimum degree ordering (``mumps_pivot_order`` 0
# instead of MUMPS's automatic choice 7).  Measured on the shipped schedules (experiments/README.md, "Speed,
# round 6"): the same optima with 15-29 % less time per fine iteration and up to 5 fine iterations more.
# Not on the coarse grids: there AMD made a failing grid's iterations 3x dearer (round 4) and the fast step
# led a request near the feasibility boundary to another optimum.
# The resampled start is pushed 1e-4 (relative, as IPOPT's bound_push) inside the bounds of its variables and
# inequality slacks instead of 1e-9: the coarse solution's active bounds and the resampling's primal error
# (the velocity updates, the impulses) otherwise let the fraction-to-the-boundary rule cut the first fine
# steps to a few per cent.  The bound multipliers keep their push (1e-9).  Measured (experiments/README.md,
# "Speed, round 7"): fewer fine iterations in total over the shipped coarse-started schedules and heights,
# the same optima but one (another local optimum of the projected-contact schedule at 0.5 m).
FINE_STAGE_OPTIONS = {"fast_step_computation": "yes",
                      "warm_start_bound_push": 1e-4, "warm_start_bound_frac": 1e-4,
                      "warm_start_slack_bound_push": 1e-4, "warm_start_slack_bound_frac": 1e-4}
FINE_STAGE_MUMPS_OPTIONS = {"mumps_pivot_order": 0}


def ipopt_options(opts) -> dict:
    """IPOPT options from a schedule's ``solver:`` (:class:`ollie_mb.schedule.Solver`)."""
    ipopt = {
        "max_iter": opts.max_iter,
        "tol": opts.tol,
        "constr_viol_tol": min(FEASIBILITY_TOL / 10, 1e-7),
        "linear_solver": opts.linear_solver,
        "print_level": opts.print_level,
        "max_wall_time": opts.max_wall_time,
        "sb": "yes",
        "hessian_approximation": "exact",
        "mu_strategy": "adaptive",
    }
    if opts.linear_solver == "mumps":
        # Measured on the default 500-knot schedule (experiments/benchmark.py): MUMPS's default
        # pivot tolerance (1e-6) delays pivots on these KKT systems until it
        # reallocates its workspace (up to 40x) at every factorization; 1e-8 keeps
        # the factorizations lean (5-20x faster here) without losing convergence.
        ipopt.update({"mumps_pivtol": 1e-8, "mumps_mem_percent": 20})
    ipopt.update(opts.options)
    return ipopt


_HISTORY: list[dict] = []  # the IPOPT runs of the running Solver.run, in order (Solver._call appends)


def _record_history(stage: str, nlp, stats: dict) -> None:
    """One IPOPT run's iterations (CasADi's ``stats()["iterations"]``: IPOPT's own per-iteration figures) as a
    record of the result's ``history``: ``stage``, ``knots``, ``status``, and per iteration (iteration 0 the
    start) ``objective``, ``primal_infeasibility`` (IPOPT's inf_pr: the largest constraint violation, in the
    NLP's scaled rows), ``dual_infeasibility`` (inf_du) and ``barrier`` (mu)."""
    it = stats.get("iterations") or {}

    def floats(key):  # a NaN or inf iterate (IPOPT's Invalid_Number_Detected) as null: solution.json is JSON
        return [float(v) if math.isfinite(v) else None for v in map(float, it.get(key, []))]

    _HISTORY.append({
        "stage": stage or "solve",
        "knots": int(getattr(nlp, "total_knots", 0) or 0),
        "status": str(stats.get("return_status", "unknown")),
        "objective": floats("obj"),
        "primal_infeasibility": floats("inf_pr"),
        "dual_infeasibility": floats("inf_du"),
        "barrier": floats("mu"),
    })


class _Shared:
    """The NLPs built in this process, for problems that differ only in bounds (a few, most recent last).

    A problem whose :func:`~ollie_mb.transcription.formulation.bounds_only_key` equals an earlier one's gets that
    NLP retargeted (:meth:`~ollie_mb.transcription.formulation.HybridNLP.retarget`): the same functions, so
    IPOPT's compiled ``nlpsol`` objects (kept on the NLP's assembly, :attr:`Solver.functions`) serve it too.
    A sweep over a jump height in one process builds its NLP once."""

    def __init__(self, size: int = 4):
        self.size, self.items = size, []
        self.hits = self.misses = 0  # NLPs shared, NLPs built

    def nlp(self, problem: HybridProblem, rule: str) -> HybridNLP:
        key = bounds_only_key(problem, rule)
        for i, (k, nlp) in enumerate(self.items):
            if k == key:
                self.items.append(self.items.pop(i))
                self.hits += 1
                return nlp.retarget(problem)
        self.misses += 1
        nlp = build_nlp(problem, rule=rule)
        self.items = (self.items + [(key, nlp)])[-self.size:]
        return nlp


SHARED = _Shared()


@dataclass
class Solver:
    """IPOPT for one NLP, reusable for several initial points.

    The problem (:class:`~ollie_mb.transcription.formulation.HybridNLP`: functions, bounds, labels) and the
    solver are separate: ``run`` takes the bounds from ``nlp`` at each call.  With ``solver.start: coarse`` a
    cold ``run`` first solves the problem on a coarse grid (:mod:`ollie_mb.solve.coarse`).
    """

    _nlp: "HybridNLP | None"
    build_time_s: float
    ipopt: dict
    progress: object = None  # callable(dict) for a line every few iterations, or None
    coarse: "Solver | None" = None
    problem: "HybridProblem | None" = None
    rule: str = ""  # the integration rule's name (the NLP's, also before it is built)
    callback: bool = False  # the iteration callback also without progress (a checkpoint's: a first coarse grid's)

    @classmethod
    def create(cls, problem, rule: str | None = None, nlp: HybridNLP | None = None,
               progress=None, callback: bool = False) -> "Solver":
        """The solver of ``problem`` (a :class:`~ollie_mb.problem.HybridProblem`, or a Schedule: converted).

        With ``solver.start: coarse`` (and no design variables) the fine grid's NLP is transcribed when
        first needed (:attr:`nlp`): after a coarse solve that leads to it, never for a request the coarse
        grid rules out."""
        t0 = time.perf_counter()
        from ..transcription.rules import get_rule

        problem = as_problem(problem)
        self = cls(nlp, 0.0, ipopt_options(problem.solver), progress, problem=problem,
                   rule=nlp.rule if nlp is not None else get_rule(rule or problem.rule).name, callback=callback)
        coarse_first = problem.solver.start == "coarse" and getattr(problem.model, "design", None) is None
        if nlp is not None or not coarse_first:
            self.nlp  # built (or taken) now
        if problem.solver.start == "coarse":
            self.coarse = _coarse_solver(problem, self.rule, progress, callback=retry_checkpoint(problem) is not None)
            if self.coarse is None:
                self.nlp
        if self.coarse is None:
            self.function(None)  # the solver a cold run uses, made now (so build_time_s holds it)
        self.build_time_s = time.perf_counter() - t0
        return self

    @property
    def nlp(self) -> HybridNLP:
        """The NLP (:class:`~ollie_mb.transcription.formulation.HybridNLP`), transcribed on first use (its
        time added to :attr:`build_time_s` after :meth:`create`)."""
        if self._nlp is None:
            t0 = time.perf_counter()
            self._nlp = SHARED.nlp(self.problem, self.rule)
            if self.build_time_s:
                self.build_time_s += time.perf_counter() - t0
        return self._nlp

    @property
    def solver(self) -> ca.Function:
        """The IPOPT function of a plain (cold or primal warm) start."""
        return self.function(None)

    def function(self, extra: dict | None) -> ca.Function:
        """IPOPT's ``nlpsol`` with ``extra`` options on top of the schedule's; with the iteration callback
        (:mod:`.progress`) when progress is shown or :attr:`callback` (a checkpoint) asks.  Made once per
        NLP and options (kept with the NLP's functions, so a retargeted NLP shares them)."""
        opts = dict(self.ipopt, **(extra or {}))
        # the iteration callback only where progress is shown or a checkpoint needs it: it costs CasADi's
        # copies every iteration
        with_callback = self.progress is not None or self.callback
        nlp = self.nlp
        made = nlp.solvers
        key = (repr(sorted(opts.items())), with_callback)
        fn = made.get(key)
        if fn is None:
            t0 = time.perf_counter()
            cas = {"ipopt": opts, "print_time": False, "error_on_fail": False, **nlp.ipopt_functions()}
            if with_callback:
                cas.update(iteration_callback=_PROGRESS.callback(nlp.n_x, nlp.n_g), iteration_callback_step=1)
            fn = made[key] = ca.nlpsol("hybrid", "ipopt", {"x": nlp.x, "f": nlp.f, "g": nlp.g}, cas)
            if self.build_time_s:  # made after create (a lazy fine solver): part of the build
                self.build_time_s += time.perf_counter() - t0
        return fn

    def run(self, x0: np.ndarray | None = None, warm: Trajectory | None = None) -> Trajectory:
        """Solve from ``x0`` (a vector of the NLP's variables), from ``warm`` (a trajectory: interpolated onto
        this grid, IPOPT warm-started), or cold (the default guess, or the coarse-to-fine start the problem's
        ``solver.start`` asks for).  A failed solve is a result too (``success`` false).  The result's
        ``info["history"]`` lists IPOPT's runs in order, each with its per-iteration figures."""
        _HISTORY.clear()
        try:
            return self._run(x0, warm)
        finally:
            _HISTORY.clear()

    def _run(self, x0: np.ndarray | None = None, warm: Trajectory | None = None) -> Trajectory:
        t0 = time.perf_counter()
        start = None
        built = self.build_time_s  # a lazy build during the run counts as build, not as solve
        codesign = self._nlp is not None and len(self._nlp.design_idx) > 0  # (a design's NLP is built at create)
        if x0 is None and warm is None and self.coarse is not None and not codesign:
            traj, start = self._run_coarse_to_fine()
            if traj is not None:
                traj.info["solve_time_s"] = time.perf_counter() - t0 - (self.build_time_s - built)
                traj.info["build_time_s"] = self.build_time_s
                return traj
        nlp = self.nlp
        codesign = len(nlp.design_idx) > 0
        staged = None
        if x0 is None:
            x0 = warm_start_point(nlp, warm) if warm is not None else default_guess(nlp)
            if warm is None and codesign:
                res, stats, staged = self._codesign_starts(x0)
        if staged is None:
            res, stats = self._call(self.solver, x0=x0, stage="fine grid" if self.coarse and not codesign else "")
        info = {"warm_start": warm is not None, "start": start or ("warm" if warm is not None else "cold")}
        if staged is not None:
            info["codesign_starts"] = staged
        traj = self._result(res, stats, time.perf_counter() - t0 - (self.build_time_s - built), info)
        if staged is not None:  # every start's IPOPT runs, not only the chosen one's (the rest is not guess nor result)
            traj.info["ipopt_time_s"] = (sum(v["ipopt_time_s"] for k, v in staged.items() if k in ("direct", "fixed_first"))
                                         + staged["fixed_design_stage"]["ipopt_time_s"])
        return traj

    def _fixed_design_stage(self, x0: np.ndarray) -> tuple[np.ndarray, dict, dict]:
        """Solve first with the design variables held at their start (the same NLP, their bounds
        closed); the co-design then starts from that motion and its multipliers with IPOPT's warm
        start (small barrier), so it improves on the start design's optimum.  From the default
        guess directly, the free design steers IPOPT into poorer basins of this nonconvex problem
        (experiments/README.md, "Co-design").  Returns (initial point, warm-start arguments, report)."""
        nlp = self.nlp
        di = nlp.design_idx
        lbx, ubx = nlp.lbx.copy(), nlp.ubx.copy()
        lbx[di] = ubx[di] = np.clip(x0[di], nlp.lbx[di], nlp.ubx[di])
        res, stats = self._call(self.solver, x0=x0, lbx=lbx, ubx=ubx, stage="co-design, design fixed")
        ok = bool(stats.get("success", False))
        report = {"status": str(stats.get("return_status", "unknown")), "iterations": int(stats.get("iter_count", -1)),
                  "objective": float(res["f"][0]), "used": ok, "ipopt_time_s": stats.get("t_wall_call", 0.0)}
        if not ok:
            return x0, {}, report
        lam_x = np.array(res["lam_x"])
        lam_x[di] = 0.0  # the design's bounds open: no active-bound multiplier
        return res["x"], {"lam_x0": lam_x, "lam_g0": res["lam_g"]}, report

    def _codesign_starts(self, x0: np.ndarray):
        """A co-design from the default guess, two ways, keeping the better solved one:
        ``direct`` (design free from the start) and ``fixed_first`` (the start design's optimum
        first, then the design freed under IPOPT's warm start).  The problem is nonconvex and
        neither way finds the better local optimum every time (experiments/README.md, "Co-design").
        Returns (IPOPT result, its stats, what each way gave)."""
        runs = {"direct": self._call(self.solver, x0=x0, stage="co-design, direct")}
        x1, extra, stage = self._fixed_design_stage(x0)
        if extra:
            runs["fixed_first"] = self._call(self.function(WARM_START_OPTIONS), x0=x1, stage="co-design, design freed",
                                             **extra)

        def ok(r):
            res, st = r
            return bool(st.get("success", False)) and bool(np.all(np.isfinite(res["x"])))

        report = {k: {"status": str(st.get("return_status")), "iterations": int(st.get("iter_count", -1)),
                      "objective": float(r["f"][0]), "success": ok((r, st)), "ipopt_time_s": st.get("t_wall_call", 0.0)}
                  for k, (r, st) in runs.items()}
        report["fixed_design_stage"] = stage
        good = [k for k in runs if ok(runs[k])] or list(runs)
        best = min(good, key=lambda k: float(runs[k][0]["f"][0]))
        report["chosen"] = best
        return runs[best][0], runs[best][1], report

    # -- internals -------------------------------------------------------------
    def _call(self, fn, stage: str = "", checkpoint: tuple | None = None, **kw):
        nlp = self.nlp
        _PROGRESS.begin(self.progress, nlp, stage, checkpoint)
        t0 = time.perf_counter()
        bounds = {"lbx": nlp.lbx, "ubx": nlp.ubx, "lbg": nlp.lbg, "ubg": nlp.ubg}
        bounds.update({k: kw.pop(k) for k in list(kw) if k in bounds})
        try:
            res = fn(**bounds, **kw)
        finally:
            _PROGRESS.end()
        stats = dict(fn.stats())
        stats["t_wall_call"] = time.perf_counter() - t0  # IPOPT's run, evaluations included
        _record_history(stage, nlp, stats)
        if checkpoint is not None:  # the violation that stopped IPOPT at the checkpoint, or None
            stats["checkpoint_violation"] = _PROGRESS.stopped
        return {k: np.asarray(v).ravel() for k, v in res.items()}, stats

    def _run_coarse_to_fine(self):
        """Solve the coarse grid cold, then the fine one from it; (Trajectory, None) or (None, start info) to go cold.

        When the coarse solve fails, the fine grid gets a try of at most ``solver.coarse_fail_iter``
        iterations; none (the coarse grid's result is the answer, marked failed and saying so) when
        that is 0 or when IPOPT declared the coarse grid infeasible (its restoration phase converged
        to a point of least infeasibility that violates the rows)."""
        from .coarse import map_point

        C, rc, stc, coarse_info, tried = self._solve_coarse(self.coarse)
        coarse_ok = bool(stc.get("success", False))
        start = {"mode": "coarse", "coarse": coarse_info}
        if tried:
            start["coarse_first"] = tried
        extra = self._fine_stage_options()
        if not coarse_ok:
            # the coarse grid could not meet the request: a bounded try on the fine grid, or none, then the verdict
            budget = min(self.ipopt["max_iter"], self.problem.solver.coarse_fail_iter)
            why = fine_skip_reason(coarse_info["status"], budget)
            if why:
                return self._coarse_verdict(C, rc, stc, {**start, "fine": "not tried", "fine_not_tried": why}), None
            extra["max_iter"] = budget
        ctraj = make_trajectory(C.nlp, rc["x"], {"success": coarse_ok, "rule": C.nlp.rule})
        nlp = self.nlp  # the fine grid's NLP: transcribed now when it was not at create
        x0 = warm_start_point(nlp, ctraj)
        lam_x, lam_g = map_point(nlp, C.nlp, rc["x"], rc["lam_x"], rc["lam_g"], x0)
        res, st = self._call(self.function(extra), x0=x0, lam_x0=lam_x, lam_g0=lam_g, stage="fine grid")
        if bool(st.get("success", False)) or not coarse_ok:
            return self._result(res, st, 0.0, {"warm_start": False, "start": start}), None
        start["fine_from_coarse"] = str(st.get("return_status"))
        return None, {**start, "then": "cold"}  # a good coarse solution the fine grid did not follow: go cold

    def _fine_stage_options(self) -> dict:
        """The fine stage's IPOPT options on top of the schedule's: :data:`WARM_START_OPTIONS`,
        :data:`FINE_STAGE_OPTIONS` (and with MUMPS :data:`FINE_STAGE_MUMPS_OPTIONS`), but those the schedule sets."""
        opts = dict(WARM_START_OPTIONS, **FINE_STAGE_OPTIONS)
        if self.ipopt.get("linear_solver") == "mumps":
            opts.update(FINE_STAGE_MUMPS_OPTIONS)
        return {k: v for k, v in opts.items() if k not in self.problem.solver.options}

    def _solve_coarse(self, C: "Solver"):
        """The coarse grid solved cold; when it fails and ``solver.coarse_retry_knots`` names a finer coarse
        grid, that one too, from :func:`retry_start` (built now; its build time counts in ``build_time_s``).
        Returns (the coarse solver used, its result, its stats, its report, the first grid's report when a
        second was solved)."""
        so = self.problem.solver
        check = retry_checkpoint(self.problem)
        t0 = time.perf_counter()
        rc, stc = C._call(C.solver, x0=default_guess(C.nlp), stage="first grid", checkpoint=check)
        info = {"knots": C.nlp.total_knots, "status": str(stc.get("return_status")),
                "iterations": int(stc.get("iter_count", -1)), "solve_time_s": time.perf_counter() - t0,
                "ipopt_time_s": stc["t_wall_call"]}
        stopped = stc.get("checkpoint_violation")
        if stopped is not None:
            info["given_up"] = (f"its largest violation {stopped:.3g} after {info['iterations']} iterations above "
                                f"solver.coarse_retry_violation = {check[1]:g} (solver.coarse_retry_after = {check[0]})")
        if bool(stc.get("success", False)) or so.coarse_retry_knots <= so.coarse_knots:
            return C, rc, stc, info, None
        t1 = time.perf_counter()
        C2 = _coarse_solver(self.problem, self.rule, self.progress, knots=so.coarse_retry_knots)
        self.build_time_s += time.perf_counter() - t1
        if C2 is None or C2.nlp.total_knots <= C.nlp.total_knots:
            return C, rc, stc, info, None
        t0 = time.perf_counter()
        x0, start_from = retry_start(C2.nlp, C.nlp, rc["x"], so.coarse_retry_from)
        rc2, stc2 = C2._call(C2.solver, x0=x0, stage="retry grid")
        info2 = {"knots": C2.nlp.total_knots, "status": str(stc2.get("return_status")), "start": start_from,
                 "iterations": int(stc2.get("iter_count", -1)), "solve_time_s": time.perf_counter() - t0,
                 "ipopt_time_s": stc2["t_wall_call"] + info["ipopt_time_s"]}  # both coarse grids' IPOPT time
        return C2, rc2, stc2, info2, info

    def _coarse_verdict(self, C: "Solver", rc: dict, stc: dict, start: dict) -> Trajectory:
        """The coarse grid's failed result as the answer (its knots, its worst constraint), the fine grid not tried."""
        traj = C._result(rc, stc, 0.0, {"warm_start": False, "start": start, "grid": "coarse"})
        traj.info.update(build_time_s=self.build_time_s, requested_knots=self.problem.total_knots)
        traj.info["ipopt_time_s"] = start["coarse"]["ipopt_time_s"]
        return traj

    def _result(self, res: dict, stats: dict, wall: float, extra: dict) -> Trajectory:
        nlp = self.nlp
        x, g = res["x"], res["g"]
        viol_g = np.maximum(nlp.lbg - g, g - nlp.ubg)
        viol_x = np.maximum(nlp.lbx - x, x - nlp.ubx)
        worst_g = int(np.argmax(viol_g)) if viol_g.size else -1
        worst_x = int(np.argmax(viol_x)) if viol_x.size else -1
        max_g = float(viol_g[worst_g]) if worst_g >= 0 else 0.0
        max_x = float(viol_x[worst_x]) if worst_x >= 0 else 0.0
        if max_g >= max_x:
            max_viol, worst = max(max_g, 0.0), (nlp.g_labels[worst_g] if worst_g >= 0 else "")
        else:
            max_viol, worst = max(max_x, 0.0), f"bound of {nlp.x_labels[worst_x]}"
        status = str(stats.get("return_status", "unknown"))
        ok = bool(stats.get("success", False)) and max_viol <= FEASIBILITY_TOL and bool(np.all(np.isfinite(x)))
        info = {
            "success": ok,
            "status": status,
            "iterations": int(stats.get("iter_count", -1)),
            "solve_time_s": wall,
            "ipopt_time_s": stats.get("t_wall_call", 0.0),
            "build_time_s": self.build_time_s,
            "objective": float(res["f"][0]),
            "max_violation": max_viol,
            "worst_constraint": worst,
            "rule": nlp.rule,
        }
        info.update(extra)
        info["history"] = [dict(h) for h in _HISTORY]  # every IPOPT run of this solve so far, in order
        start = info.get("start")
        if isinstance(start, dict) and "coarse" in start and "fine" not in start:
            info["ipopt_time_s"] += start["coarse"]["ipopt_time_s"]  # coarse and fine together
        return make_trajectory(nlp, x, info)


# IPOPT's verdict that the problem has no feasible point (near where it ended): after a coarse solve
# with this status, the fine grid is not tried
INFEASIBLE_STATUSES = ("Infeasible_Problem_Detected",)


def fine_skip_reason(coarse_status: str, budget: int) -> str:
    """Why the fine grid is not tried after a failed coarse solve ('' when it is: a bounded try)."""
    if coarse_status in INFEASIBLE_STATUSES:
        return f"IPOPT found the coarse grid infeasible ({coarse_status})"
    if budget <= 0:
        return "solver.coarse_fail_iter = 0: no fine try after a failed coarse solve"
    return ""


def retry_start(nlp: HybridNLP, first: HybridNLP, x_first: np.ndarray, mode: str) -> tuple[np.ndarray, str]:
    """The start of the retry grid ``nlp`` after the first coarse grid ``first`` failed at ``x_first``.

    ``mode`` ``"first_grid"`` (``solver.coarse_retry_from``): the first grid's last iterate resampled
    onto the retry grid (primal point only; IPOPT's cold barrier), or the default guess where that
    iterate is not finite; ``"guess"``: the default guess.  Returns (point, which of the two)."""
    x = np.asarray(x_first, float).ravel()
    if mode == "first_grid" and np.all(np.isfinite(x)):
        failed = make_trajectory(first, x, {"success": False, "rule": first.rule})
        return warm_start_point(nlp, failed), "the first grid's last iterate"
    return default_guess(nlp), "the default guess"


def retry_checkpoint(problem: HybridProblem) -> "tuple[int, float] | None":
    """``(solver.coarse_retry_after, solver.coarse_retry_violation)`` when the first coarse grid is to give way
    to a retry grid at that iteration if its largest violation (the NLP's units) is still above that value: a
    request the first grid cannot reach stalls with a violation of order one.  None when ``coarse_retry_after``
    is 0 or there is no retry grid (``coarse_retry_knots`` not above ``coarse_knots``, or the problem not finer
    than it)."""
    so = problem.solver
    finer = max(ph.knots for ph in problem.phases) > so.coarse_retry_knots > so.coarse_knots
    return (so.coarse_retry_after, so.coarse_retry_violation) if finer and so.coarse_retry_after > 0 else None


def _coarse_solver(problem: HybridProblem, rule: str, progress, knots: int | None = None,
                   callback: bool = False) -> "Solver | None":
    """The solver of ``problem`` on its coarse grid (``knots`` in the longest phase; default
    ``solver.coarse_knots``), or None when it has none (already coarse, or it does not coarsen);
    ``callback``: with the iteration callback also without progress (for a checkpoint)."""
    from dataclasses import replace

    cs = problem.coarsened(knots or problem.solver.coarse_knots)
    if cs is None:
        return None
    so = cs.solver
    cs = replace(cs, solver=replace(so, start="cold", max_iter=min(so.max_iter, so.coarse_max_iter)))
    try:
        return Solver.create(cs, rule=rule, progress=progress, callback=callback)
    except (ScheduleError, ValueError):
        return None


def check_ipopt_options(opts, source: str = "solver") -> None:
    """Raise :class:`~ollie_mb.errors.InputError` when IPOPT here rejects the schedule's solver options.

    IPOPT checks option names, types and values, and loads its linear solver,
    only when a problem is solved; so this solves a one-variable problem with
    the same options (milliseconds) and reports what IPOPT said, naming the
    schedule field (``solver.linear_solver``, ``solver.options.NAME``, ...).
    """
    import contextlib
    import io
    import os
    import re
    import sys
    import tempfile

    from ..errors import InputError

    ipopt = ipopt_options(opts)
    py_out = io.StringIO()
    ipopt["print_level"] = 0
    x = ca.SX.sym("x")
    problem = {"x": x, "f": (x - 1) ** 2}
    error = None
    status = ""
    with tempfile.TemporaryFile(mode="w+b") as log:  # IPOPT writes its complaints to the C-level stdout
        sys.stdout.flush()
        try:
            saved = os.dup(1)
        except OSError:  # no standard output at all: nothing to capture
            saved = None
        try:
            if saved is not None:
                os.dup2(log.fileno(), 1)
            try:
                with contextlib.redirect_stdout(io.StringIO()) as py_out:  # CasADi prints through Python's stdout
                    probe = ca.nlpsol("options_probe", "ipopt", problem,
                                      {"ipopt": ipopt, "print_time": False, "error_on_fail": False})
                    probe(x0=0.0)
                status = str(probe.stats().get("return_status", ""))
            except RuntimeError as exc:
                error = str(exc)
        finally:
            if saved is not None:
                os.dup2(saved, 1)
                os.close(saved)
        log.seek(0)
        said = log.read().decode("utf-8", "replace") + py_out.getvalue()
    if error is None and status != "Invalid_Option":
        return

    def field(name: str) -> str:
        if name in opts.options:
            return f"solver.options.{name}"
        return f"solver.{name}" if name in type(opts).model_fields else f"solver (IPOPT option {name})"

    text = error or ""
    m = re.search(r"No such IPOPT option: (\S+)", text)
    if m:
        name = m.group(1)
        raise InputError(f"{source}: {field(name)}: IPOPT has no option '{name}'; expected one of IPOPT's options "
                         f"(https://coin-or.github.io/Ipopt/OPTIONS.html)")
    m = re.search(r'Setting: "([^"]*)" is not a valid setting for Option: (\S+?)\. ', said)
    if m:
        value, name = m.groups()
        rest = [line.strip() for line in said[m.end():].splitlines() if line.strip()]
        rest = rest[: next((i for i, line in enumerate(rest[1:], 1) if line.startswith("Setting:")), len(rest))]
        if "Valid Settings:" in rest:
            i = rest.index("Valid Settings:")
            hint = "expected one of: " + ", ".join(line.split(" ")[0] for line in rest[i + 1:] if not line.startswith("Default"))
        else:
            ranges = [line for line in rest if "<=" in line or "<" in line]
            hint = f"expected {ranges[0]} (the default in parentheses)" if ranges else ""
        raise InputError(f"{source}: {field(name)}: IPOPT does not accept {value!r}" + (f"; {hint}" if hint else ""))
    if "type mismatch" in text:
        given = ", ".join(f"{k}={v!r}" for k, v in opts.options.items())
        raise InputError(f"{source}: solver.options: an option has the wrong type for IPOPT ({given}); expected a "
                         f"number for IPOPT's numeric options and a word for its string options")
    if status == "Invalid_Option":
        why = " ".join(said.split())[:300]
        raise InputError(f"{source}: solver.linear_solver: IPOPT cannot use '{ipopt.get('linear_solver')}' here"
                         + (f" ({why})" if why else "") + "; expected a linear solver this IPOPT has, e.g. mumps")
    raise InputError(f"{source}: solver: IPOPT rejects the options: {' '.join(text.split())[-300:]}")


def solve(schedule, rule: str | None = None, warm: Trajectory | None = None, *, verbose: bool | int = False,
          progress=None, ipopt: dict | None = None, max_iter: int | None = None) -> Trajectory:
    """Build and solve ``schedule`` (a Schedule or a :class:`~ollie_mb.problem.HybridProblem`); warm-start from
    ``warm`` when given.  A failed solve is a result (``traj.success`` false; :func:`ollie_mb.summary` says why).

    ``verbose``: IPOPT's own iteration log on standard output (True: its print level 5, or an int 0-12);
    ``progress``: a callable given ``{"stage", "iteration", "objective", "violation"}`` every few iterations
    (what ``ollie-mb solve`` prints); ``ipopt``: IPOPT options by IPOPT's names (``{"tol": 1e-10,
    "mu_strategy": "monotone"}``), over the problem's ``solver:`` options; ``max_iter``: IPOPT's iteration
    limit.  The result's ``info["history"]`` holds every IPOPT run's per-iteration objective and
    infeasibilities.  ``schedule`` may also be a schedule file's path (str or Path), loaded."""
    if isinstance(schedule, (str, os.PathLike)):
        from ..schedule import load_schedule

        schedule = load_schedule(schedule)
    problem = as_problem(schedule)
    opts = problem.solver
    changes = {}
    if verbose is not False and verbose is not None:
        level = 5 if verbose is True else verbose
        if not isinstance(level, int) or isinstance(level, bool) or not 0 <= level <= 12:
            raise InputError(f"solve(verbose={verbose!r}): expected True, False or IPOPT's print level 0-12")
        changes["print_level"] = level
    if max_iter is not None:
        if not isinstance(max_iter, int) or isinstance(max_iter, bool) or max_iter < 0:
            raise InputError(f"solve(max_iter={max_iter!r}): expected a non-negative integer")
        changes["max_iter"] = max_iter
    if ipopt:
        if not isinstance(ipopt, dict) or not all(isinstance(k, str) for k in ipopt):
            raise InputError(f"solve(ipopt={ipopt!r}): expected a dict of IPOPT option names to values")
        changes["options"] = {**opts.options, **ipopt}
    if progress is not None and not callable(progress):
        raise InputError(f"solve(progress={progress!r}): expected a callable taking one dict, or None")
    if changes:
        from dataclasses import replace

        problem = problem.replace(solver=replace(opts, **changes))
        if ipopt:
            check_ipopt_options(problem.solver, "solve(ipopt=...)")  # IPOPT's verdict, before the build
    return Solver.create(problem, rule=rule, progress=progress).run(warm=warm)


def make_trajectory(nlp: HybridNLP, x: np.ndarray, info: dict) -> Trajectory:
    """A :class:`Trajectory` from a solution vector, with efforts, impulses and the report figures; it carries
    the problem solved (``Trajectory.problem``, not written to the files)."""
    from ..physics_report import impact_record, kinetic_energy, phase_timing, report_peaks
    from ..symbolic import mapped
    from ..transcription.constraints import quantity

    problem = nlp.problem
    model = problem.model
    d = nlp.unpack(x)
    names = list(model.joint_names)
    phase_names = [problem.phases[i].name for i in d["phase"]]
    sym = nlp.numeric_sym(x)  # bound to the solution's design, if any
    controlled = [names[j] for j in nlp.controlled]
    efforts = {n: np.zeros(len(d["t"])) for n in controlled}
    # M a + b - sum J_z^T f at each knot, the knots of a phase in one mapped call each (none to recover without a
    # motion-controlled joint: a force-controlled one's effort is its variable)
    for L in nlp.phases if controlled else ():
        sl = slice(L.start, L.start + L.knots)
        K, nv = L.knots, len(names)
        Q, V, A = d["q"][sl], d["v"][sl], d["a"][sl]
        M = np.asarray(mapped(sym.M, K)(Q.T)).reshape(nv, K, nv).transpose(1, 0, 2)
        tau = np.einsum("kij,kj->ki", M, A) + np.asarray(mapped(sym.b, K)(Q.T, V.T)).T
        for c in L.contacts:
            s = nlp.surfaces[c]
            if s.body:  # a contact between bodies: the relative Jacobian and the body's axes, knot by knot
                from ..transcription.surfaces import numeric_touching

                for i in range(K):
                    Jr, R = numeric_touching(s, sym, nlp.points[c], Q[i])
                    fw = R @ s.normal * d["forces"][c][sl][i]
                    if c in d["tangential"]:
                        fw = fw + R @ s.tangents @ d["tangential"][c][sl][i]
                    tau[i] -= Jr.T @ fw
                continue
            J6 = np.asarray(mapped(sym.jacobian(nlp.points[c]), K)(Q.T)).reshape(6, K, nv)
            Jl = J6[:3]
            if s.radius:  # a rolling disc: the touching point's Jacobian, J_lin - [rho]x J_ang
                from ..transcription.surfaces import skew

                Jl = Jl - np.einsum("ij,jkn->ikn", skew(s.offset), J6[3:])
            fw = s.normal[:, None] * np.asarray(d["forces"][c][sl])[None, :]  # 3 x K: the world force
            if c in d["tangential"]:
                fw = fw + s.tangents @ d["tangential"][c][sl].T
            tau -= np.einsum("ikj,ik->kj", Jl, fw)
        for j, n in zip(nlp.controlled, controlled):
            efforts[n][sl] = tau[:, j]
    for i, j in enumerate(nlp.forced):  # a force-controlled joint's effort is its control
        efforts[names[j]] = np.asarray(d["applied"][:, i], float).copy()
    transitions = []
    for tr, imp in zip(nlp.transitions, d["impulses"]):
        k = tr.knot
        item = {"phase": problem.phases[tr.phase].name, "knot": k, "t": float(d["t"][k])}
        if tr.touchdown is not None:
            item.update(touchdown=tr.touchdown.touchdown, law=tr.touchdown.law, restitution=tr.touchdown.restitution)
            if tr.touchdown.together:
                item["together"] = list(tr.touchdown.together)  # landing at the same instant
            kin = kinetic_energy(sym, d["q"][k], d["v"][k - 1]), kinetic_energy(sym, d["q"][k], d["v"][k])
            item.update(kinetic_energy_before=kin[0], kinetic_energy_after=kin[1], energy_lost=kin[0] - kin[1])
            if imp is not None:
                item["impulses"] = {p: float(val) for p, val in zip([tr.touchdown.touchdown] + tr.stay, imp)}
            touch = _body_touching(nlp, sym, d["q"][k], [tr.touchdown.touchdown] + tr.stay)
            rec = impact_record(sym, model, d["q"][k], d["v"][k - 1], d["v"][k], nlp.points, tr.touchdown.touchdown,
                                tr.stay, imp, tr.actuators, problem,
                                normals={p: s.normal for p, s in nlp.surfaces.items()},
                                offsets={p: s.offset for p, s in nlp.surfaces.items() if s.radius},
                                touching={p: (J, R @ nlp.surfaces[p].normal) for p, (J, R) in touch.items()},
                                tangential=_impact_tangential(nlp, tr, x, imp, {p: R for p, (_, R) in touch.items()}))
            item.update(actuators=rec["actuators"], contacts=rec["contacts"], unexplained_work_J=rec["unexplained_work_J"])
        if tr.liftoffs:
            item["liftoff"] = tr.liftoffs
        transitions.append(item)
    report = {}
    for name, item in problem.report.items():
        if item.phase_start is not None:
            report[name] = float(d["t"][[i for i, p in enumerate(phase_names) if p == item.phase_start][0]])
        else:
            k = problem.knot(item.at)
            report[name] = float(quantity(sym, model, item.quantity, d["q"][k], d["v"][k]))  # as the knot constraints read it
    params = {**problem.all_parameters(), **nlp.design_values(x)}  # a design argument: its optimal value (start: info["design"])
    info = dict(info)
    from ..schedule_report import figures_record, solution_keys

    spec = problem.origin.spec if problem.origin is not None else None  # figures are declared in a schedule file
    info.update(
        schedule_name=problem.name,
        parameters=params,
        **(solution_keys(spec, params, report) if spec is not None else {}),  # the figures the schedule declares top-level keys (MODEL.md's jump_height, apex)
        impact_law=problem.impact_law(),
        model={"path": str(model.path), "sha256": model.sha256, "args": {**model.args, **nlp.design_values(x)}},
        schedule={"path": problem.source[0], "sha256": problem.source[1]} if problem.source else None,
        report=report,
        figures=figures_record(spec, model) if spec is not None else {},
        knots=len(d["t"]),
        duration_s=float(d["t"][-1] - d["t"][0]),
        phases=[{"name": L.name, "knots": L.knots, "start_time_s": float(d["t"][L.start]), "step_s": h,
                 "contacts": L.contacts, **{k: v for k, v in tm.items() if k != "name"}}
                for L, h, tm in zip(nlp.phases, d["h"], phase_timing(nlp, d["h"]))],
        peaks=report_peaks(problem, model, sym, d["t"], phase_names, d["q"], d["v"]),
        transitions=transitions,
        peak_forces={p: float(np.max(f)) if len(f) else 0.0 for p, f in d["forces"].items()},
        **_surface_record(nlp, d),
        **({"bilateral": {p: {"min_force_N": float(np.min(d["forces"][p])) if len(d["forces"][p]) else 0.0}
                          for p, c in problem.contacts.items() if c.bilateral}}
           if any(c.bilateral for c in problem.contacts.values()) else {}),
        peak_effort={n: float(np.max(np.abs(e))) for n, e in efforts.items()},
    )
    if nlp.design_names:
        info["design"] = design_report(nlp, x)
    changed = getattr(problem.origin, "overrides", None)
    if changed:  # what the caller set (--set, a sweep's point) that differs from the schedule file's defaults
        info["overrides"] = {k: dict(v) for k, v in changed.items()}
    solved = problem if problem.rule == nlp.rule else problem.replace(rule=nlp.rule)  # the problem as solved (its rule)
    return Trajectory(joints=names, controlled=controlled, t=d["t"], phase=phase_names, q=d["q"], v=d["v"], a=d["a"],
                      forces=d["forces"], efforts=efforts, info=info, rule=nlp.rule, problem=solved,
                      tangential=d["tangential"])


def _body_touching(nlp: HybridNLP, sym, q, pts) -> dict:
    """``{point: (J_rel, R)}`` of the points among ``pts`` whose surface is fixed to a body: the relative
    Jacobian and the rotation of the surface's body at ``q``."""
    from ..transcription.surfaces import numeric_touching

    return {p: numeric_touching(nlp.surfaces[p], sym, nlp.points[p], q) for p in pts if nlp.surfaces[p].body}


def _impact_tangential(nlp: HybridNLP, tr, x, imp, rotations: dict) -> dict:
    """The world tangential impulse (N s) friction gives each point at the impact ``tr``: a point sticking after
    its impulse variables along the surface's tangents, a sliding one ``-mu P_n d`` (``rotations``: point ->
    the rotation of its surface's body, for a surface fixed to one)."""
    from ..transcription.impacts import IMPULSE_TIME

    if imp is None:
        return {}
    from ..problem import impact_friction_of

    out = {}
    phase = nlp.problem.phases[tr.phase]
    for i, p in enumerate([tr.touchdown.touchdown] + list(tr.stay)):
        s, fr = nlp.surfaces[p], impact_friction_of(phase, tr.touchdown, p)
        R = rotations.get(p, np.eye(3))
        if fr.law == "stick" and p in tr.tangential_idx:
            out[p] = R @ s.tangents @ (np.asarray(x)[tr.tangential_idx[p]] * nlp.force_scale * IMPULSE_TIME)
        elif fr.law == "slide":
            out[p] = -s.mu * float(imp[i]) * (R @ s.slide_direction(fr.direction))
    return out


def _surface_record(nlp: HybridNLP, d: dict) -> dict:
    """``surfaces`` (each contact whose surface is tilted or that has friction: ``normal``, ``height`` m,
    ``tangents`` (the columns of friction.csv), ``mu``) and ``friction`` (each contact with friction: the
    largest share of the cone its force uses, ``max |f_t| / (mu f_n)``, 1 on the cone's edge, and where):
    what the result says about its contacts beside the flat frictionless ground."""
    out = {}
    keep = [p for p in nlp.points if not nlp.surfaces[p].vertical or p in d["tangential"]]
    if keep:
        out["surfaces"] = {p: {"frame": nlp.points[p], "normal": nlp.surfaces[p].normal.tolist(),
                               "height": nlp.surfaces[p].height,
                               "tangents": nlp.surfaces[p].tangents.T.tolist(), "mu": nlp.surfaces[p].mu,
                               "radius": nlp.surfaces[p].radius,
                               **({"surface_frame": nlp.surfaces[p].body} if nlp.surfaces[p].body else {})}
                           for p in keep}
    if d["tangential"]:
        rec = {}
        for p, ft in d["tangential"].items():
            fn = np.asarray(d["forces"][p])
            mu = nlp.surfaces[p].mu
            # (a force below the solver's tolerance, 1e-6 of the weight, has no meaningful share of its cone)
            use = (np.where(fn > 1e-6 * nlp.force_scale, np.linalg.norm(ft, axis=1) / np.maximum(mu * fn, 1e-300), 0.0)
                   if mu else 0 * fn)
            k = int(np.argmax(use)) if len(use) else 0
            rec[p] = {"max_cone_use": float(use[k]) if len(use) else 0.0, "knot": k, "t": float(d["t"][k])}
        out["friction"] = rec
    return out


def design_report(nlp: HybridNLP, x: np.ndarray) -> dict:
    """The optimal design: ``values`` (name -> value), ``start``, ``bounds`` and the variables
    ``at_bound`` (within 1e-6 of the bound's width), in the arguments' units."""
    dm = nlp.sym.design
    values = nlp.design_values(x)
    at_bound = {}
    for n, lo, hi in zip(dm.names, dm.lower, dm.upper):
        tol = 1e-6 * max(hi - lo, 1e-12)
        if values[n] <= lo + tol:
            at_bound[n] = "lower"
        elif values[n] >= hi - tol:
            at_bound[n] = "upper"
    return {
        "values": values,
        "start": dict(zip(dm.names, map(float, dm.start))),
        "bounds": {n: [float(lo), float(hi)] for n, lo, hi in zip(dm.names, dm.lower, dm.upper)},
        "at_bound": at_bound,
        "fit_max_relative_error": float(dm.max_error),
    }


def warm_start_point(nlp: HybridNLP, warm: Trajectory) -> np.ndarray:
    """Resample ``warm`` onto ``nlp``'s knots, phase by phase (by fraction of the phase's duration)."""
    T = nlp.total_knots
    nv = len(warm.joints)
    Q, V, A = np.zeros((T, nv)), np.zeros((T, nv)), np.zeros((T, nv))
    forces = {p: np.zeros(T) for p in nlp.contact_points}
    h = []
    for L in nlp.phases:
        if L.name not in warm.phase:
            return default_guess(nlp)
        sl = warm.phase_slice(L.name)
        tw = warm.t[sl]
        dur = tw[-1] - tw[0]
        s_old = (tw - tw[0]) / dur if dur > 0 else np.linspace(0, 1, len(tw))
        s_new = np.linspace(0, 1, L.knots)
        for j in range(nv):
            Q[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.q[sl, j])
            V[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.v[sl, j])
            A[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.a[sl, j])
        for p in forces:
            if p in warm.forces:
                forces[p][L.start : L.start + L.knots] = np.interp(s_new, s_old, warm.forces[p][sl])
        h.append(dur / (L.knots - 1) if dur > 0 else nlp.lbx[L.h_idx])
    # free joints' accelerations are not in the CSV: recover them by differencing the velocities
    for L, hv in zip(nlp.phases, h):
        sl = slice(L.start, L.start + L.knots)
        if hv > 0:
            acc = np.gradient(V[sl], hv, axis=0)
            A[sl][:, nlp.free] = acc[:, nlp.free]
    design = None
    if nlp.design_names:
        wd = ((warm.info or {}).get("design") or {}).get("values") or {}
        design = {n: float(wd.get(n, s)) for n, s in zip(nlp.design_names, nlp.sym.design.start)}
    efforts = None
    if nlp.forced:  # the force-controlled joints' efforts, interpolated as the states
        names = list(nlp.problem.model.joint_names)
        efforts = np.zeros((T, len(nlp.forced)))
        for L in nlp.phases:
            sl = warm.phase_slice(L.name)
            tw = warm.t[sl]
            s_old = (tw - tw[0]) / (tw[-1] - tw[0]) if tw[-1] > tw[0] else np.linspace(0, 1, len(tw))
            for i, j in enumerate(nlp.forced):
                if names[j] in warm.efforts:
                    efforts[L.start:L.start + L.knots, i] = np.interp(np.linspace(0, 1, L.knots), s_old,
                                                                     warm.efforts[names[j]][sl])
    return nlp.pack(Q, V, A, forces, h, design=design, efforts=efforts)
