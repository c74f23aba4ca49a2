"""The schedule a written result records: ``solution.json``'s ``schedule.path`` and ``sha256``, loaded with
the recorded parameter values and model arguments (the one way from a result folder back to what solved it:
:meth:`ollie_mb.trajectory.Trajectory.load_schedule` and :meth:`~ollie_mb.trajectory.Trajectory.load_problem`)."""

from __future__ import annotations

import hashlib
from pathlib import Path

from .. import safe_yaml
from ..errors import InputError
from .loader import load_schedule


def recorded_schedule(traj, path: str | Path | None = None):
    """Rebuild the :class:`~ollie_mb.schedule.Schedule` that produced ``traj``.

    Uses ``solution.json``'s ``schedule.path`` (or ``path``), checks the file's
    sha256 against the recorded one, and loads it with the recorded values of the
    schedule's parameters and of the model's arguments.  Raises
    :class:`~ollie_mb.errors.InputError` naming the file when it is missing, has
    changed since the solve, or the model file has.
    """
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
