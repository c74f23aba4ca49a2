"""The problem a trajectory is verified against: the one the solver attached to it, or, for a
trajectory read from a folder, the schedule recorded in its ``solution.json`` converted with
``to_problem()`` (the one place verify meets a schedule file)."""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..errors import InputError


def schedule_of(traj, path: str | Path | None = None):
    """Rebuild the :class:`~ollie_mb.schedule.Schedule` that produced ``traj``.

    Uses ``solution.json``'s ``schedule.path`` (or ``path``), checks the file's
    sha256 against the recorded one, and loads it with the recorded values of the
    schedule's parameters and of the model's arguments.  Raises
    :class:`~ollie_mb.errors.InputError` naming the file when it is missing, has
    changed since the solve, or the model file has.
    """
    from ..schedule import load_schedule

    info = traj.info or {}
    rec = info.get("schedule") or {}
    p = path if path is not None else rec.get("path")
    if not p:
        raise InputError("solution.json records no schedule path (schedule.path); pass the schedule file explicitly")
    p = Path(p)
    try:
        raw_bytes = p.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{p}: the schedule that produced this trajectory is missing (recorded in solution.json)") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read the schedule: {exc.strerror or exc}") from None
    sha = hashlib.sha256(raw_bytes).hexdigest()
    if rec.get("sha256") and rec["sha256"] != sha:
        raise InputError(
            f"{p}: the schedule has changed since the solve (sha256 {sha[:12]}..., solution.json records {rec['sha256'][:12]}...)"
        )
    from .. import safe_yaml

    try:
        raw = safe_yaml.load(raw_bytes.decode("utf-8"), str(p)) or {}
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - load_schedule would report it the same way
        raise InputError(f"{p}: unreadable schedule: {exc}") from None
    params = info.get("parameters") or {}
    sched_params = raw.get("parameters") or {} if isinstance(raw, dict) else {}
    overrides = {k: params[k] for k in sched_params if k in params}
    margs = (info.get("model") or {}).get("args") or {}
    for k, v in margs.items():
        if k not in overrides:
            overrides[k] = v
    sch = load_schedule(p, overrides)
    msha = (info.get("model") or {}).get("sha256")
    if msha and sch.model.sha256 != msha:
        raise InputError(
            f"{sch.model.path}: the model file has changed since the solve (sha256 {sch.model.sha256[:12]}..., "
            f"solution.json records {msha[:12]}...)"
        )
    return sch


def problem_of(traj, path: str | Path | None = None):
    """The :class:`~ollie_mb.problem.HybridProblem` to verify ``traj`` against.

    ``traj.problem`` (attached by the solver) when there is one and no ``path`` is given, its
    model at the solution's design (``solution.json``'s ``design.values``) when it has design
    variables; otherwise the schedule of :func:`schedule_of` (``path`` or the recorded one),
    converted with ``to_problem()`` (its model already at the recorded design).
    """
    prob = getattr(traj, "problem", None)
    if prob is None or path is not None:
        return schedule_of(traj, path).to_problem()
    return at_solution_design(prob, traj)


def at_solution_design(problem, traj):
    """``problem`` with its model at ``traj``'s optimal design (a fixed model), or ``problem`` itself
    when the solution has no design."""
    values = ((traj.info or {}).get("design") or {}).get("values")
    if not values or getattr(problem.model, "design", None) is None:
        return problem
    from ..design import model_at

    return problem.replace(model=model_at(problem.model, values))
