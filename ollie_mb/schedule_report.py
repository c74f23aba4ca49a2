"""The schedule's words for its results: ``figures`` (labels and units of what is printed) and ``aliases``.

The generic code (the summary of ``ollie-mb solve``, ``trajectory.png``, the sweep's
figures, the viewer's labels) names no figure of any one trick; a schedule declares
them.  Two optional sections of a schedule file:

``figures``, keyed by a ``report`` figure's name or a ``parameters`` name::

    figures:
      jump_height: {unit: m, label: jump height, symbol: h, requested: true, solution_key: true}
      apex: {unit: m, description: "y at the middle knot, which stands in for the peak", solution_key: true}
      kickoff: {unit: s, label: kick-off, mark: true}

- ``unit`` (text; default for a report figure: ``s`` for ``phase_start``, else the
  quantity's unit by joint type, ``m`` for a frame, ``/s`` for a velocity);
- ``label`` (default: the name) — how the summary and the plot titles call it;
- ``description`` — the figure in words, for the sweep's report figures and maps
  (default: what and where it is read, e.g. ``y at knot middle``);
- ``symbol`` — a short name for the viewer's labels (``h = 0.3 m``);
- ``requested: true`` (a parameter): printed as a requested value (the summary's
  ``jump height 0.3000 m requested``, the plot's title);
- ``mark: true`` (a ``phase_start`` report figure): a time drawn as a dotted line
  on the family plots of a sweep;
- ``solution_key: true``: also a top-level key of ``solution.json`` (MODEL.md's
  ``jump_height`` and ``apex`` for the ollie).

``aliases``: options of ``ollie-mb solve`` that set a parameter::

    aliases:
      height: {parameter: jump_height, unit: m, metavar: METRES, help: requested board CoM height at the middle knot}

``--height 0.35`` is then ``--set jump_height=0.35`` (a finite number in ``unit``).

The solve records every report figure's and declared parameter's entry in
``solution.json`` under ``figures`` (:func:`figures_record`), so readers of a
written folder print them without the schedule.
"""

from __future__ import annotations

import re
from typing import Literal

from pydantic import BaseModel, ConfigDict

_OPTION = re.compile(r"^[a-z][a-z0-9]*(-[a-z0-9]+)*$")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Figure(_Strict):
    """How a report figure or a parameter is printed (see the module docstring)."""

    unit: str | None = None
    label: str | None = None
    description: str | None = None
    symbol: str | None = None
    requested: bool = False
    mark: bool = False
    solution_key: bool = False


class Alias(_Strict):
    """``ollie-mb solve --NAME VALUE`` sets ``parameter`` (a finite number, in ``unit``)."""

    parameter: str
    unit: str = ""
    metavar: str | None = None
    help: str = ""
    type: Literal["number"] = "number"


def check_figures(spec) -> list[str]:
    """Problems of ``spec.figures`` and ``spec.aliases`` against the report figures and the parameters
    (one line each, ``field: what is wrong``; empty when they agree)."""
    from .errors import did_you_mean

    problems = []
    report, params = dict(spec.report), dict(spec.parameters)
    known = list(report) + [p for p in params if p not in report]
    for name, f in spec.figures.items():
        where = f"figures.{name}"
        if name not in report and name not in params:
            problems.append(f"{where}: '{name}' is neither a report figure nor a parameter{did_you_mean(name, known)}; "
                            f"expected one of: {', '.join(known) or '(none)'}")
            continue
        if f.requested and name not in params:
            problems.append(f"{where}.requested: '{name}' is a report figure, not a parameter; only a parameter "
                            f"is a requested value")
        elif f.requested and (isinstance(params[name], bool) or not isinstance(params[name], (int, float))):
            problems.append(f"{where}.requested: parameter '{name}' is {params[name]!r}; a requested value is a number")
        if f.mark and (name not in report or report[name].phase_start is None):
            problems.append(f"{where}.mark: '{name}' is not a report figure with phase_start; only a time is marked")
    for name, a in spec.aliases.items():
        where = f"aliases.{name}"
        if not _OPTION.match(name):
            problems.append(f"{where}: '{name}' is not an option name; expected lower-case words joined by '-', "
                            f"e.g. height")
        if a.parameter not in params:
            problems.append(f"{where}.parameter: no parameter '{a.parameter}'{did_you_mean(a.parameter, list(params))}; "
                            f"parameters: {', '.join(params) or '(none)'}")
    return problems


def _report_unit(item, model) -> str:
    if item.phase_start is not None:
        return "s"
    if item.joint is not None:
        from .model import POSITION_UNIT

        unit = POSITION_UNIT[model.joint_kind(item.joint)] if item.joint in model.joint_names else ""
    else:
        unit = "m"
    return unit + "/s" if item.derivative and unit else unit


def _where(item) -> str:
    """What a report figure reads, in words: ``y at knot middle``, ``start of phase flight``."""
    if item.phase_start is not None:
        return f"start of phase {item.phase_start}"
    what = item.joint if item.joint is not None else f"{item.frame} {item.axis}"
    if item.derivative:
        what += " velocity"
    return f"{what} at knot {item.at}"


def figures_record(spec, model) -> dict:
    """``solution.json``'s ``figures``: each report figure, then each declared parameter figure, by name:
    ``{"kind": "report"|"parameter", "unit", "label", "description", "symbol", "requested", "mark"}``."""
    out = {}
    for name, item in spec.report.items():
        f = spec.figures.get(name) or Figure()
        out[name] = {"kind": "report", "unit": f.unit if f.unit is not None else _report_unit(item, model),
                     "label": f.label or name, "description": f.description or _where(item), "symbol": f.symbol,
                     "requested": False, "mark": f.mark}
    for name, f in spec.figures.items():
        if name in spec.report:
            continue
        out[name] = {"kind": "parameter", "unit": f.unit or "", "label": f.label or name,
                     "description": f.description or f"parameter {name}", "symbol": f.symbol,
                     "requested": f.requested, "mark": False}
    return out


def solution_keys(spec, parameters: dict, report: dict) -> dict:
    """The figures declared ``solution_key``: name -> value (a report figure's, else the parameter's)."""
    return {name: (report.get(name) if name in spec.report else parameters.get(name))
            for name, f in spec.figures.items() if f.solution_key}


# --------------------------------------------------------------------------- readers of a result's info
def figures_of(info: dict) -> dict:
    """The ``figures`` recorded in a result's ``solution.json`` (empty for a folder written before them)."""
    f = (info or {}).get("figures")
    return f if isinstance(f, dict) else {}


def requested_values(info: dict) -> list[tuple[str, dict, float]]:
    """``(name, figure, value)`` of each numeric requested parameter of a result."""
    params = (info or {}).get("parameters") or {}
    out = []
    for name, f in figures_of(info).items():
        v = params.get(name)
        if f.get("requested") and isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append((name, f, float(v)))
    return out


def marked_times(info: dict) -> list[tuple[str, dict, float]]:
    """``(name, figure, t)`` of each report figure a result declares ``mark`` (a time, s)."""
    rep = (info or {}).get("report") or {}
    return [(name, f, float(rep[name])) for name, f in figures_of(info).items()
            if f.get("mark") and isinstance(rep.get(name), (int, float))]


__all__ = ["Figure", "Alias", "check_figures", "figures_record", "solution_keys", "figures_of", "requested_values",
           "marked_times"]
