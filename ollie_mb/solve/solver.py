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

from ..errors import InputError, ScheduleError
from ..problem import HybridProblem, as_problem
from ..trajectory import Trajectory
from ..transcription.formulation import HybridNLP, bounds_only_key, build_nlp
from .guess import default_guess, warm_start_point
from .options import (
    FEASIBILITY_TOL,
    FINE_STAGE_MUMPS_OPTIONS,
    FINE_STAGE_OPTIONS,
    WARM_START_OPTIONS,
    check_ipopt_options,
    ipopt_options,
)
from .progress import PROGRESS as _PROGRESS
from .record import make_trajectory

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
        (experiments/studies/08_codesign.md).  Returns (initial point, warm-start arguments, report)."""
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
        neither way finds the better local optimum every time (experiments/studies/08_codesign.md).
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
