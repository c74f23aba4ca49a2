"""Loading a schedule: YAML -> parameters -> substitution -> schema -> references -> :class:`Schedule`."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from ..errors import InputError, ScheduleError, did_you_mean
from ..finite import non_finite
from ..resources import default_schedule
from .expressions import RESERVED_NAMES, substitute_names
from .messages import field_path, shorten, validation_problems
from .references import check_references, check_requirements
from .spec import DesignVar, ScheduleSpec


@dataclass(frozen=True, eq=False)
class Schedule:
    """A validated schedule, its file and the values it was evaluated with (immutable:
    :meth:`replace` gives a changed copy).

    Attributes: ``spec`` (the validated :class:`ScheduleSpec`), ``path``,
    ``sha256`` (of the file), ``parameters`` (schedule parameters after overrides),
    ``model_args`` (xacro values after overrides), ``model`` (the loaded
    :class:`~ollie_mb.model.Model`), ``overrides`` (name -> ``{"value", "default"}`` of each parameter or
    xacro argument the caller set, ``--set`` or a sweep's point, whose value differs from the file's:
    what the summary echoes).
    """

    spec: ScheduleSpec
    path: Path
    sha256: str
    parameters: dict
    model_args: dict
    model: object
    overrides: dict = dataclasses.field(default_factory=dict)

    def replace(self, **changes) -> "Schedule":
        """A copy with ``changes`` (``spec=``, ``model=``, ...); this schedule is left as it is."""
        return dataclasses.replace(self, **changes)

    def with_solver(self, **options) -> "Schedule":
        """A copy whose ``solver:`` section has ``options`` changed (``print_level=5``, ``start="cold"``, ...)."""
        return self.replace(spec=self.spec.model_copy(update={"solver": self.spec.solver.model_copy(update=options)}))

    @property
    def total_knots(self) -> int:
        return sum(p.knots for p in self.spec.phases)

    def to_problem(self):
        """This schedule as a :class:`~ollie_mb.problem.HybridProblem` (converted anew: ``spec`` may have been replaced)."""
        from .to_problem import to_problem

        return to_problem(self)

    def all_parameters(self) -> dict:
        """Every model and schedule value by name (model args, parameters, ``g``)."""
        out = {k: v for k, v in self.model.args.items()}
        out.update(self.parameters)
        out["g"] = self.model.gravity
        return out


def _problems_error(path: Path, problems: list[str]) -> ScheduleError:
    """One error for the file: a single line for one problem, else a list."""
    grouped: dict[str, list[str]] = {}  # the same problem at several places (a point used by every phase): one line
    for p in dict.fromkeys(problems):
        where, sep, text = p.partition(": ")
        grouped.setdefault(text if sep else p, []).append(where if sep else "")
    problems = [(", ".join(w for w in wheres) + ": " + text) if any(wheres) else text for text, wheres in grouped.items()]
    if len(problems) == 1:
        return ScheduleError(f"{path}: {problems[0]}")
    return ScheduleError(f"{path}: {len(problems)} problems in the schedule:", problems)


def load_schedule(path: str | Path | None = None, overrides: dict | None = None) -> Schedule:
    """Read, substitute, validate and cross-check a schedule file.

    ``path`` defaults to the shipped ollie.  ``overrides`` maps a schedule
    parameter or a xacro argument of the model to its new value.  Raises
    :class:`~ollie_mb.errors.ScheduleError` (or ``ModelError``) naming the file,
    the field and the value.
    """
    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"load_schedule: expected a schedule file's path (str or Path) or None (the shipped ollie); "
                        f"found {type(path).__name__}")
    if overrides is not None and not isinstance(overrides, dict):
        raise TypeError(f"load_schedule: overrides: expected a dict of names to values; found {type(overrides).__name__}")
    path = Path(path) if path is not None else default_schedule()
    path = _shipped_if_bare(path)
    try:
        return _load_schedule(path, dict(overrides or {}))
    except RecursionError:
        raise ScheduleError(f"{path}: the schedule nests too deeply (a recursive YAML alias?)") from None


def _shipped_if_bare(path: Path) -> Path:
    """``path`` itself, or, when it is a bare file name (no folder) that does not exist here, the shipped
    schedule of that name (``ollie_rider.yaml``, or ``ollie_rider``): as a model's bare name is looked up among
    the shipped models."""
    if path.exists() or path.parent != Path("."):
        return path
    from ..resources import folder

    for name in (path.name, path.name + ".yaml"):
        shipped = folder("schedules") / name
        if shipped.is_file():
            return shipped
    return path


def _load_schedule(path: Path, overrides: dict) -> Schedule:
    """Read ``path``, substitute its parameters (with ``overrides``) into every field, load its model, validate
    the result against the schema and its names against the model; a problem raises a ScheduleError (or a
    ModelError) naming the file and the field."""
    from ..model import is_xacro

    raw_bytes, raw = _read_yaml(path)
    params = _parameters(path, raw)
    model_raw, model_file, declared = _model_file(path, raw)
    design_raw = raw.get("design")
    design_names = [k for k in design_raw if isinstance(k, str)] if isinstance(design_raw, dict) else []
    _check_overrides(path, overrides, params, declared, design_names)
    changed = {k: {"value": v, "default": params[k]} for k, v in overrides.items() if k in params and v != params[k]}
    params = {**params, **{k: v for k, v in overrides.items() if k in params}}
    names: dict[str, Any] = {"pi": math.pi}
    resolved_params: dict[str, Any] = {}  # parameters may refer to earlier parameters
    for k, v in params.items():
        resolved_params[k] = substitute_names(v, {**names, **resolved_params}, ("parameters", k), path)
    names.update(resolved_params)
    model_args = _model_args(path, model_raw, model_file, declared, names, overrides, params, changed)
    design_vars = _design_variables(design_raw, names, overrides, model_args, declared, is_xacro(model_file), path,
                                    model_file)
    model = _model(path, model_file, model_args, design_vars)
    if design_vars:
        used = _design_references(raw, {v.name for v in design_vars}, ())
        if used:
            raise _problems_error(path, used)
    for k, v in model.args.items():
        if isinstance(v, float):
            names.setdefault(k, v)
    spec = _spec(path, raw, names, resolved_params, model_raw, model_file, model_args, overrides)
    problems = check_references(spec, model)
    if problems:
        raise _problems_error(path, problems)
    check_requirements(spec, path, raw.get("requires"))
    return Schedule(spec, path.resolve(), hashlib.sha256(raw_bytes).hexdigest(), resolved_params, model.args, model,
                    changed)


def _read_yaml(path: Path) -> tuple[bytes, dict]:
    """The file's bytes and its YAML: a mapping of field names (text) at the top level."""
    from ..safe_yaml import YAMLInputError
    from ..safe_yaml import load as load_yaml

    try:
        raw_bytes = path.read_bytes()
    except FileNotFoundError:
        raise ScheduleError(f"{path}: schedule file not found (expected a YAML file, e.g. experiments/schedules/ollie.yaml, "
                            f"or the name of a shipped one: ollie-mb schedule --list)") from None
    except IsADirectoryError:
        raise ScheduleError(f"{path}: expected a schedule file (YAML), found a folder") from None
    except OSError as exc:
        raise ScheduleError(f"{path}: cannot read the schedule: {exc.strerror or exc}") from None
    try:
        raw = load_yaml(raw_bytes.decode("utf-8"), str(path))
    except YAMLInputError as exc:
        raise ScheduleError(str(exc)) from None
    except UnicodeDecodeError:
        raise ScheduleError(f"{path}: expected a YAML text file (UTF-8), found binary data") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        context = getattr(exc, "context", None)
        raise ScheduleError(f"{path}: malformed YAML{where}: {problem}" + (f" ({context})" if context else "")) from None
    if not isinstance(raw, dict):
        raise ScheduleError(
            f"{path}: expected a mapping of schedule fields at the top level (name:, model:, phases:, ...), "
            f"found {'an empty file' if raw is None else shorten(raw)}"
        )
    bad_keys = [k for k in raw if not isinstance(k, str)]
    if bad_keys:
        raise ScheduleError(f"{path}: expected field names (text) at the top level, found {shorten(bad_keys[0])}")
    return raw_bytes, raw


def _parameters(path: Path, raw: dict) -> dict:
    """``parameters:`` as written: names (not reserved) of finite numbers, words or expressions."""
    params = raw.get("parameters", {})
    params = {} if params is None else params
    if not isinstance(params, dict):
        raise ScheduleError(f"{path}: parameters: expected a mapping of NAME: value, found {shorten(params)}")
    for k, v in params.items():
        if not isinstance(k, str) or not k.isidentifier():
            raise ScheduleError(f"{path}: parameters: expected a name (letters, digits, _); found {shorten(k)}")
        if k in RESERVED_NAMES:
            raise ScheduleError(f"{path}: parameters.{k}: '{k}' is {RESERVED_NAMES[k]} in every expression and cannot "
                                f"be redefined; found {shorten(v)}. Expected another name")
        if non_finite(v):
            raise ScheduleError(f"{path}: parameters.{k}: expected a finite number; found {shorten(v)}")
        if not isinstance(v, (int, float, str, bool)):
            raise ScheduleError(f"{path}: parameters.{k}: expected a number, a word or '${{...}}'; found {shorten(v)}")
    return params


def _model_file(path: Path, raw: dict):
    """``(model:, the model file found, its declared xacro arguments)``."""
    from ..errors import ModelError
    from ..model import is_xacro, xacro_arguments
    from ..resources import find_model_file, folder

    model_raw = raw.get("model")
    if not isinstance(model_raw, dict) or not isinstance(model_raw.get("path"), str):
        found = "nothing" if model_raw is None else (
            shorten(model_raw.get("path")) if isinstance(model_raw, dict) else shorten(model_raw))
        raise ScheduleError(
            f"{path}: model.path: expected the model file (a .urdf or .urdf.xacro), e.g. "
            f"model: {{path: skateboard.urdf.xacro}}; found {found}"
        )
    model_file = find_model_file(model_raw["path"], path.parent)
    if model_file is None:
        raise ScheduleError(
            f"{path}: model.path: model file not found: {model_raw['path']!r} (looked beside the schedule in "
            f"{path.parent.resolve()}, in the working directory, and among the shipped models in "
            f"{folder('xacro')} and {folder('urdf')})"
        )
    try:
        declared = xacro_arguments(model_file) if is_xacro(model_file) else {}
    except ModelError as exc:
        raise ModelError(f"{path}: model.path: {exc}") from None
    return model_raw, model_file, declared


def _check_overrides(path: Path, overrides: dict, params: dict, declared: dict, design_names: list) -> None:
    """The library's overrides (a sweep's values) as --set's: integers of a sane size, each a schedule
    parameter, a model argument or a design variable."""
    from ..safe_yaml import check_int

    for k, v in overrides.items():
        try:
            check_int(v, f"override {k}")
        except InputError as exc:
            raise ScheduleError(f"{path}: {exc}") from None
    unknown = [k for k in overrides if k not in params and k not in declared and k not in design_names]
    if unknown:
        known = list(params) + list(declared)
        raise ScheduleError(
            f"{path}: --set: unknown name(s) "
            + ", ".join(f"'{k}'{did_you_mean(k, known)}" for k in unknown)
            + f"; schedule parameters: {', '.join(params) or 'none'}; model arguments: {', '.join(declared) or 'none'}"
        )


def _model_args(path: Path, model_raw: dict, model_file: Path, declared: dict, names: dict, overrides: dict,
                params: dict, changed: dict) -> dict:
    """``model.args`` substituted, with the overrides of model arguments (recorded in ``changed``); each one
    the model declares, a finite number or a word."""
    model_args_raw = model_raw.get("args", {})
    model_args_raw = {} if model_args_raw is None else model_args_raw
    if not isinstance(model_args_raw, dict):
        raise ScheduleError(f"{path}: model.args: expected a mapping of xacro argument values, found {shorten(model_args_raw)}")
    model_args = {k: substitute_names(v, names, ("model", "args", k), path) for k, v in model_args_raw.items()}
    for k, v in overrides.items():
        if k in declared and k not in params:
            default = model_args.get(k, declared[k])
            if str(v) != str(default):
                changed[k] = {"value": v, "default": default}
            model_args[k] = v
    from ..model import argument_problems

    unknown, bad = argument_problems(model_args, declared)
    if unknown:
        raise ScheduleError(f"{path}: model.args: the model {model_file.name} declares no xacro argument {unknown}; "
                            f"it declares: {', '.join(declared) or 'none'}")
    if bad is not None:
        via = " (from --set)" if bad in overrides else ""
        raise ScheduleError(f"{path}: model.args.{bad}: expected a finite number (or a word){via}; found "
                            f"{shorten(model_args[bad])}")
    return model_args


def _model(path: Path, model_file: Path, model_args: dict, design_vars):
    """The model at ``model_args``, with its design variables (a URDF's start values read from the file)."""
    from ..errors import ModelError
    from ..model import is_xacro, load_model

    try:
        model = load_model(model_file, model_args)
        if design_vars is not None:
            from ..design import read_urdf_number, with_design

            if not is_xacro(model_file):
                design_vars = [v if v.start is not None else
                               type(v)(v.name, v.lower, v.upper, read_urdf_number(model.urdf, v.locator, str(model_file)), v.locator)
                               for v in design_vars]
                for v in design_vars:
                    if not v.lower <= v.start <= v.upper:
                        raise ScheduleError(f"{path}: design.{v.name}: the start value {v.start:g} is outside the bounds "
                                            f"[{v.lower:g}, {v.upper:g}]; give design.{v.name}.start")
            model = with_design(model, design_vars)
    except ModelError as exc:
        raise ModelError(f"{path}: model: {exc}") from None
    return model


def _spec(path: Path, raw: dict, names: dict, resolved_params: dict, model_raw: dict, model_file: Path,
          model_args: dict, overrides: dict) -> ScheduleSpec:
    """Every field but the parameters substituted, then validated by the schema (its problems named as
    written)."""
    written = {k: v for k, v in raw.items() if k != "parameters"}
    body = substitute_names(written, names, (), path)
    body["parameters"] = resolved_params
    body["model"] = {**{k: v for k, v in model_raw.items() if k not in ("path", "args")},
                     "path": str(model_file), "args": model_args}
    written["parameters"] = raw.get("parameters")
    try:
        return ScheduleSpec.model_validate(body)
    except ValidationError as exc:
        raise _problems_error(path, validation_problems(exc, body, written, overrides)) from None


def _design_variables(design_raw, names: dict, overrides: dict, model_args: dict, declared: dict, xacro: bool, path: Path,
                      model_file: Path | None = None):
    """The schedule's design variables (``design.NAME: {bounds, start, urdf}``), their start
    values set into ``model_args`` for a xacro model; None when the section is absent or
    malformed (the schema check then reports it).  A xacro argument's bounds must lie in the range the
    model declares for it (``<ollie:range>``: a mass > 0): the optimizer may go to either bound."""
    from ..design import DesignVariable, parse_locator
    from ..errors import ModelError
    from ..model import check_argument_ranges

    if not design_raw or not isinstance(design_raw, dict):
        return None
    body = substitute_names(design_raw, names, ("design",), path)
    try:
        specs = {k: DesignVar.model_validate(v) for k, v in body.items()}
    except ValidationError:
        return None  # reported with the whole schedule's validation
    out = []
    for name, d in specs.items():
        where = f"{path}: design.{name}"
        lo, hi = d.bounds
        start = d.start
        if name in overrides:
            try:
                start = float(overrides[name])
            except (TypeError, ValueError):
                raise ScheduleError(f"{where}: --set {name}: expected a number; found {shorten(overrides[name])}") from None
        loc = None
        if xacro:
            if d.urdf is not None:
                raise ScheduleError(f"{where}.urdf: the model is a xacro: a design variable is one of its arguments "
                                    f"({', '.join(declared)}), named by the key; drop urdf:")
            if name not in declared:
                raise ScheduleError(f"{where}: the model declares no xacro argument '{name}'{did_you_mean(name, declared)}; "
                                    f"it declares: {', '.join(declared) or 'none'}")
            for side, value in (("lower", lo), ("upper", hi)):
                try:
                    check_argument_ranges(model_file, {name: value}) if model_file is not None else None
                except ModelError as exc:
                    why = str(exc).split(" is outside its declared range: ", 1)[-1]
                    raise ScheduleError(f"{where}.bounds: the {side} bound {value:g} is outside the range the model "
                                        f"declares for {name}: {why}") from None
            if start is None:
                given = model_args.get(name, declared[name])
                try:
                    start = float(given)
                except (TypeError, ValueError):
                    raise ScheduleError(f"{where}: the argument's value {shorten(given)} is not a number") from None
            model_args[name] = start
        else:
            if d.urdf is None:
                raise ScheduleError(f"{where}.urdf: a plain URDF's design variable names its number, e.g. "
                                    f"urdf: 'joint elbow origin z' or 'link forearm mass'")
            try:
                loc = parse_locator(d.urdf)
            except ValueError as exc:
                raise ScheduleError(f"{where}.urdf: {exc}") from None
        if start is not None and not lo <= start <= hi:
            raise ScheduleError(f"{where}: the start value {start:g} is outside the bounds [{lo:g}, {hi:g}]")
        out.append(DesignVariable(name, float(lo), float(hi), None if start is None else float(start), loc))
    return out


def _design_references(node, design: set, loc: tuple) -> list[str]:
    """Fields whose ``${...}`` expressions use a design variable (they would be fixed at its start value)."""
    out = []
    if isinstance(node, str) and "${" in node:
        hit = sorted(set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", node)) & design)
        if hit:
            out.append(f"{field_path(loc)}: {node!r} uses the design variable(s) {', '.join(hit)}, which would be "
                       f"fixed at the start value; a field of the schedule cannot follow a design variable")
    elif isinstance(node, dict):
        for k, v in node.items():
            if loc == () and k in ("design", "design_constraints", "model"):
                continue
            out += _design_references(v, design, loc + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _design_references(v, design, loc + (i,))
    return out
