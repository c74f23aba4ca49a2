"""IPOPT's options: those every solve uses (from a schedule's ``solver:``), those of a warm start and of a
coarse-to-fine start's fine stage, and the check that this IPOPT accepts a schedule's options before any
build."""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
import tempfile

import casadi as ca

from ..errors import InputError

FEASIBILITY_TOL = 1e-6  # largest constraint violation accepted as "meets the schedule"


# IPOPT options of a start from a good point with its multipliers (the coarse-to-fine start):
# take the point as given and start the barrier parameter small, near where it ended.  ``mu_min``
# 1e-9 (IPOPT's default 1e-11): from such a start the adaptive barrier rule drops to 1e-10 at once,
# and a variable approaching its bound from a slack of 1e-3 then cuts every step to a fraction of
# it (the fraction-to-the-boundary rule; steps of 1e-4..1e-2 for 10-25 iterations).  With the floor
# at 1e-9 the fine grid of the default ollie (paper's objective) takes 17/18/17/21/19/46 iterations
# at 0.25-0.5 m instead of 18/22/19/22/20/47, the maximum height 20 instead of 24; the same optimum
# within 2e-8 relative (8e-7 for the maximum height), tol and constr_viol_tol unchanged
# (experiments/studies/speed_history.md, "Speed, round 4").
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
# instead of MUMPS's automatic choice 7).  Measured on the shipped schedules (experiments/studies/speed_history.md, "Speed,
# round 6"): the same optima with 15-29 % less time per fine iteration and up to 5 fine iterations more.
# Not on the coarse grids: there AMD made a failing grid's iterations 3x dearer (round 4) and the fast step
# led a request near the feasibility boundary to another optimum.
# The resampled start is pushed 1e-4 (relative, as IPOPT's bound_push) inside the bounds of its variables and
# inequality slacks instead of 1e-9: the coarse solution's active bounds and the resampling's primal error
# (the velocity updates, the impulses) otherwise let the fraction-to-the-boundary rule cut the first fine
# steps to a few per cent.  The bound multipliers keep their push (1e-9).  Measured (experiments/studies/speed_history.md,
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


def check_ipopt_options(opts, source: str = "solver") -> None:
    """Raise :class:`~ollie_mb.errors.InputError` when IPOPT here rejects the schedule's solver options.

    IPOPT checks option names, types and values, and loads its linear solver,
    only when a problem is solved; so this solves a one-variable problem with
    the same options (milliseconds) and reports what IPOPT said, naming the
    schedule field (``solver.linear_solver``, ``solver.options.NAME``, ...).
    """
    ipopt = ipopt_options(opts)
    ipopt["print_level"] = 0
    error, status, said = _probe(ipopt)
    if error is None and status != "Invalid_Option":
        return
    raise InputError(f"{source}: {_rejection(opts, ipopt, error or '', status, said)}")


def _probe(ipopt: dict) -> tuple[str | None, str, str]:
    """Solve ``min (x - 1)^2`` with the options ``ipopt``: ``(CasADi's error or None, IPOPT's return status,
    what IPOPT and CasADi printed)``; IPOPT writes its complaints to the C-level standard output, captured."""
    x = ca.SX.sym("x")
    problem = {"x": x, "f": (x - 1) ** 2}
    error, status, py_out = None, "", io.StringIO()
    with tempfile.TemporaryFile(mode="w+b") as log:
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
    return error, status, said


def _rejection(opts, ipopt: dict, text: str, status: str, said: str) -> str:
    """What IPOPT rejected, named by the schedule's field, and what it expects."""
    def field(name: str) -> str:
        if name in opts.options:
            return f"solver.options.{name}"
        return f"solver.{name}" if name in type(opts).model_fields else f"solver (IPOPT option {name})"

    m = re.search(r"No such IPOPT option: (\S+)", text)
    if m:
        name = m.group(1)
        return (f"{field(name)}: IPOPT has no option '{name}'; expected one of IPOPT's options "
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
        return f"{field(name)}: IPOPT does not accept {value!r}" + (f"; {hint}" if hint else "")
    if "type mismatch" in text:
        given = ", ".join(f"{k}={v!r}" for k, v in opts.options.items())
        return (f"solver.options: an option has the wrong type for IPOPT ({given}); expected a "
                f"number for IPOPT's numeric options and a word for its string options")
    if status == "Invalid_Option":
        why = " ".join(said.split())[:300]
        return (f"solver.linear_solver: IPOPT cannot use '{ipopt.get('linear_solver')}' here"
                + (f" ({why})" if why else "") + "; expected a linear solver this IPOPT has, e.g. mumps")
    return f"solver: IPOPT rejects the options: {' '.join(text.split())[-300:]}"
