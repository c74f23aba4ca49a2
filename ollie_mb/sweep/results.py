"""What a sweep writes and reads back: reuse of solved folders, the rows of ``summary.csv``.

``summary.csv`` has one row per point: a column per swept parameter, then
``value`` (the value of a one-parameter sweep, the point's folder name
otherwise), status, iterations, times, the schedule's report figures, peak
forces and efforts, how it was started and why it failed.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

# --------------------------------------------------------------------------- reuse
def _same(a, b) -> bool:
    """Equal after a JSON round trip (what solution.json holds)."""
    from ..trajectory import jsonable

    return json.loads(json.dumps(jsonable(a))) == json.loads(json.dumps(jsonable(b)))


def reusable(folder: Path, sch, solver: dict | None = None) -> dict | None:
    """``solution.json`` of ``folder`` when it is complete and was solved from the same schedule, model, values
    and solver settings (``solver``: the options that replaced the schedule's, if any)."""
    from ..trajectory import CSV_NAME, JSON_NAME

    try:
        info = json.loads((folder / JSON_NAME).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(info, dict) or not (folder / CSV_NAME).is_file():
        return None
    if (info.get("schedule") or {}).get("sha256") != sch.sha256:
        return None
    if (info.get("model") or {}).get("sha256") != sch.model.sha256:
        return None
    if not _same(info.get("parameters"), sch.all_parameters()):
        return None
    if "success" not in info or "status" not in info:
        return None
    stored = (info.get("sweep") or {}).get("solver")
    if stored is None and solver:
        return None
    # folders written by earlier releases store solver.cache: where IPOPT's functions came from, not what they compute
    if stored is not None and not _same({k: v for k, v in stored.items() if k != "cache"},
                                        sch.spec.solver.model_dump(exclude={"cache"})):
        return None
    return info


# --------------------------------------------------------------------------- summary
BASE_COLUMNS = ["value", "status", "success", "reused", "start", "warm_from", "iterations", "solve_time_s",
                "total_time_s", "objective", "max_violation", "duration_s"]
LAST_COLUMNS = ["worst_constraint", "why", "folder"]


def _why(info: dict) -> str:
    if info.get("success"):
        return ""
    if info.get("error"):
        return str(info["error"])
    from types import SimpleNamespace

    from ..solve.summary import failure_text

    opts = SimpleNamespace(**((info.get("sweep") or {}).get("solver") or {}))
    return failure_text(info, opts).replace(" The files are written, marked success: false.", "")


def summary_row(info: dict, folder: Path, reused: bool, point: dict | None = None) -> dict:
    """One row of ``summary.csv`` from a ``solution.json`` dict; ``point``: the swept parameters' values."""
    sw = info.get("sweep") or {}
    point = dict(point if point is not None else (sw.get("point") or {}))
    row = {f"param:{k}": v for k, v in point.items()}
    if len(point) == 1:
        value = next(iter(point.values()))
    elif point:
        from .values import point_name

        value = point_name(point)
    else:
        value = sw.get("value")
    warm_from = sw.get("warm_from")
    if isinstance(warm_from, dict):
        from .values import point_name

        warm_from = next(iter(warm_from.values())) if len(warm_from) == 1 else point_name(warm_from)
    row.update({
        "value": value,
        "status": info.get("status"),
        "success": bool(info.get("success")),
        "reused": reused,
        "start": sw.get("start", ""),
        "warm_from": warm_from,
        "iterations": info.get("iterations"),
        "solve_time_s": info.get("solve_time_s"),
        "total_time_s": sw.get("total_time_s"),
        "objective": info.get("objective"),
        "max_violation": info.get("max_violation"),
        "duration_s": info.get("duration_s"),
    })
    for k, v in (info.get("report") or {}).items():
        row[f"report:{k}"] = v
    for p, v in (info.get("peak_forces") or {}).items():
        row[f"peak_force_{p}_N"] = v
    for j, v in (info.get("peak_effort") or {}).items():
        row[f"peak_effort_{j}"] = v
    row["worker"] = sw.get("worker", "")
    row["worst_constraint"] = "" if info.get("success") else info.get("worst_constraint", "")
    row["why"] = _why(info)
    row["folder"] = str(folder)
    return row


def error_row(point: dict, value, folder: Path, message: str) -> dict:
    """The row of a point whose solve raised or whose worker died: status ``error``, ``why`` the message."""
    return {**{f"param:{k}": v for k, v in point.items()}, "value": value, "status": "error", "success": False,
            "reused": False, "start": "", "worst_constraint": "", "why": message, "folder": str(folder)}


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return str(v)


def summary_csv(rows: list[dict]) -> str:
    """The text of ``summary.csv``: the swept parameters, the base columns, the report figures, peaks, then why a
    point failed."""
    params, extra = [], []
    for r in rows:
        for k in r:
            if k.startswith("param:"):
                if k not in params:
                    params.append(k)
            elif k not in BASE_COLUMNS and k not in LAST_COLUMNS and k not in extra:
                extra.append(k)
    cols = params + BASE_COLUMNS + extra + LAST_COLUMNS
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([c.split(":", 1)[1] if c.startswith(("report:", "param:")) else c for c in cols])
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def read_summary(path: str | Path) -> list[dict]:
    """The rows of a ``summary.csv`` (all values as text)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


