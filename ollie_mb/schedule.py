"""The declarative contact-schedule file: its schema and its loader.

A schedule (YAML) names a model, the motion-controlled joints, the contact
points, the phases in order with what happens between them, the initial and
final conditions, knot constraints, the objective and the solver options.  See
the README for a full example and ``experiments/schedules/ollie.yaml``.

Values may be expressions ``"${...}"`` of the file's ``parameters`` and of the
model's xacro arguments (``pi`` is known too); ``overrides`` (the command line's
``--set NAME=VALUE``) replace either kind before anything is evaluated.

The schema is enforced by pydantic; every problem is reported with the file, the
path of the field (``phases[2].contacts[0]``), what was expected and what was
found.  References (frames, joints, points) are checked against the model.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .errors import ScheduleError, did_you_mean
from .resources import default_schedule

Number = Annotated[float, Field(allow_inf_nan=False)]
Range = tuple[Number, Number]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _check_range(v: Range | None) -> Range | None:
    if v is not None and v[0] > v[1]:
        raise ValueError(f"lower bound {v[0]:g} is greater than upper bound {v[1]:g}")
    return v


class ModelRef(_Strict):
    """The model file (``.urdf`` or ``.urdf.xacro``) and its xacro argument values."""

    path: str
    args: dict[str, Union[Number, str]] = {}


class JointSpec(_Strict):
    """Bounds of one joint; ``control: acceleration`` makes it motion-controlled.

    A motion-controlled joint's acceleration (rad/s^2 or m/s^2) is a control with
    the given bounds; its effort is whatever the motion needs (reported).  Other
    joints are free: their rows of the dynamics hold with zero effort.
    """

    control: Literal["acceleration"] | None = None
    position: Range | None = None
    velocity: Range | None = None
    acceleration: Range | None = None
    effort: Range | None = None
    torque_speed: "TorqueSpeed | None" = None

    _ranges = field_validator("position", "velocity", "acceleration", "effort")(_check_range)

    @model_validator(mode="after")
    def _control_bounds(self):
        if self.control is None and (self.acceleration is not None or self.effort is not None or self.torque_speed is not None):
            raise ValueError("acceleration, effort and torque_speed bounds need control: acceleration")
        return self


class TorqueSpeed(_Strict):
    """Motor line ``|effort| <= stall * (1 - |velocity| / free_speed)`` (N m, rad/s)."""

    stall: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    free_speed: Annotated[float, Field(gt=0, allow_inf_nan=False)]


JointSpec.model_rebuild()


class Point(_Strict):
    """A named model frame and the height z (m, world frame) at which it touches the ground."""

    frame: str
    height: Number = 0.0


class Touchdown(_Strict):
    """A point reaches the ground at the start of a phase, with an impact.

    ``law: newton`` — Newton's restitution at the point: its normal velocity after
    is ``-restitution`` times the one before, by a non-negative normal impulse;
    motion-controlled joints keep their velocity (the motor takes an impulse).
    ``law: guard`` — the paper's guard: the velocity of ``joint`` is multiplied by
    ``-restitution``, every other velocity is unchanged.
    A point that is a contact of the new phase must land plastically
    (``restitution: 0``); otherwise it strikes and leaves.
    """

    touchdown: str
    law: Literal["newton", "guard"] = "newton"
    restitution: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 0.0
    joint: str | None = None

    @model_validator(mode="after")
    def _guard_joint(self):
        if self.law == "guard" and self.joint is None:
            raise ValueError("law: guard needs the joint whose velocity it reverses (joint: NAME)")
        return self


class Liftoff(_Strict):
    """A contact of the previous phase leaves the ground: its force is 0 at the phase's last knot."""

    liftoff: str


class Phase(_Strict):
    """One contact mode: the active contacts, the knots, the time-step bounds (s)."""

    name: str
    contacts: list[str] = []
    knots: Annotated[int, Field(ge=2)]
    step: Range | None = None
    duration: Range | None = None
    clearance: list[str] | None = None
    enter: list[Union[Touchdown, Liftoff]] = []
    guess: dict[str, Number] = {}

    _ranges = field_validator("step", "duration")(_check_range)

    @field_validator("step", "duration")
    @classmethod
    def _positive(cls, v):
        if v is not None and v[0] < 0:
            raise ValueError("time bounds must be >= 0")
        return v


class Boundary(_Strict):
    """Joint positions and velocities imposed at the first or last knot."""

    position: dict[str, Number] = {}
    velocity: dict[str, Number] = {}


KnotRef = Union[int, Literal["start", "middle", "end"], "PhaseKnot"]


class PhaseKnot(_Strict):
    """A knot of one phase: an index from 0 (negative from the end) or start/middle/end."""

    phase: str
    knot: Union[int, Literal["start", "middle", "end"]] = "start"


class Quantity(_Strict):
    """What a knot constraint or objective term reads: a joint coordinate (or its
    velocity with ``derivative: 1``) or one world coordinate of a frame (m)."""

    joint: str | None = None
    derivative: Literal[0, 1] = 0
    frame: str | None = None
    axis: Literal["x", "y", "z"] = "z"

    @model_validator(mode="after")
    def _one(self):
        if (self.joint is None) == (self.frame is None):
            raise ValueError("give exactly one of joint or frame")
        return self


class KnotConstraint(Quantity):
    """``quantity`` at knot ``at`` equals a value or lies within ``[min, max]``."""

    at: KnotRef
    equals: Number | None = None
    min: Number | None = None
    max: Number | None = None

    @model_validator(mode="after")
    def _bound(self):
        if self.equals is None and self.min is None and self.max is None:
            raise ValueError("give equals, or min and/or max")
        if self.equals is not None and (self.min is not None or self.max is not None):
            raise ValueError("give equals or min/max, not both")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min {self.min:g} is greater than max {self.max:g}")
        return self


class Term(_Strict):
    """One weighted objective term.

    - ``effort``: integral of the sum of squared controls (accelerations) dt;
    - ``torque``: integral of the sum of squared motion-controlled efforts dt, over (total weight x 1 m)^2;
    - ``force``: integral of the sum of squared contact forces dt, over (total weight)^2;
    - ``time``: total duration (s);
    - ``maximize`` / ``minimize``: a quantity at a knot.
    """

    term: Literal["effort", "torque", "force", "time", "maximize", "minimize"]
    weight: Number = 1.0
    joint: str | None = None
    derivative: Literal[0, 1] = 0
    frame: str | None = None
    axis: Literal["x", "y", "z"] = "z"
    at: KnotRef | None = None

    @model_validator(mode="after")
    def _quantity(self):
        if self.term in ("maximize", "minimize"):
            if (self.joint is None) == (self.frame is None) or self.at is None:
                raise ValueError(f"term {self.term} needs one of joint or frame, and at")
        return self


class ReportItem(_Strict):
    """A figure to report in ``solution.json`` and the summary: a quantity at a
    knot (``joint``/``frame`` with ``at``), or the time a phase starts (``phase_start``)."""

    joint: str | None = None
    derivative: Literal[0, 1] = 0
    frame: str | None = None
    axis: Literal["x", "y", "z"] = "z"
    at: KnotRef | None = None
    phase_start: str | None = None

    @model_validator(mode="after")
    def _one(self):
        if self.phase_start is None and ((self.joint is None) == (self.frame is None) or self.at is None):
            raise ValueError("give phase_start, or one of joint or frame with at")
        return self


class Transcription(_Strict):
    """The integration rule between knots: ``euler`` (semi-implicit, first order) or ``trapezoidal`` (second order)."""

    rule: Literal["euler", "trapezoidal"] = "trapezoidal"


class Solver(_Strict):
    """IPOPT options; ``options`` passes any other IPOPT option through."""

    max_iter: Annotated[int, Field(gt=0)] = 1000
    tol: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 1e-8
    linear_solver: str = "mumps"
    print_level: Annotated[int, Field(ge=0, le=12)] = 0
    max_wall_time: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 300.0
    options: dict[str, Union[Number, str, int]] = {}


class ScheduleSpec(_Strict):
    """The whole schedule file, after parameters are substituted."""

    name: str = "schedule"
    model: ModelRef
    parameters: dict[str, Union[Number, str, bool]] = {}
    joints: dict[str, JointSpec] = {}
    points: dict[str, Point] = {}
    phases: Annotated[list[Phase], Field(min_length=1)]
    initial: Boundary = Boundary()
    final: Boundary = Boundary()
    constraints: list[KnotConstraint] = []
    objective: list[Term] = [Term(term="effort")]
    report: dict[str, ReportItem] = {}
    transcription: Transcription = Transcription()
    solver: Solver = Solver()


PhaseKnot.model_rebuild()
KnotConstraint.model_rebuild()
Term.model_rebuild()
ReportItem.model_rebuild()
ScheduleSpec.model_rebuild()


# --------------------------------------------------------------------------
# Loading: YAML -> parameters -> substitution -> schema -> references
# --------------------------------------------------------------------------


def field_path(loc) -> str:
    """``("phases", 2, "contacts", 0)`` -> ``"phases[2].contacts[0]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _evaluate(expr: str, names: dict, where: str, path: Path):
    from simpleeval import EvalWithCompoundTypes, NameNotDefined

    funcs = {f: getattr(math, f) for f in ("sin", "cos", "tan", "sqrt", "atan2", "asin", "acos", "exp", "log")}
    funcs.update(abs=abs, min=min, max=max)
    try:
        value = EvalWithCompoundTypes(names=names, functions=funcs).eval(expr)
    except NameNotDefined as exc:
        raise ScheduleError(
            f"{path}: {where}: unknown name '{exc.name}' in '${{{expr}}}'{did_you_mean(exc.name, names)}"
        ) from None
    except Exception as exc:
        raise ScheduleError(f"{path}: {where}: cannot evaluate '${{{expr}}}': {exc}") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise ScheduleError(f"{path}: {where}: '${{{expr}}}' is {value}, expected a finite number")
    return value


def _substitute(node, names: dict, loc: tuple, path: Path):
    if isinstance(node, dict):
        return {k: _substitute(v, names, loc + (k,), path) for k, v in node.items()}
    if isinstance(node, list):
        return [_substitute(v, names, loc + (i,), path) for i, v in enumerate(node)]
    if isinstance(node, str):
        s = node.strip()
        if s.startswith("${") and s.endswith("}"):
            return _evaluate(s[2:-1], names, field_path(loc), path)
    return node


def parse_override(text: str) -> tuple[str, Any]:
    """``"NAME=VALUE"`` -> ``(NAME, VALUE)``; VALUE is read as YAML (a number, a word, a list)."""
    if "=" not in text:
        raise ScheduleError(f"--set {text!r}: expected NAME=VALUE")
    name, _, raw = text.partition("=")
    name = name.strip()
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        value = raw
    if isinstance(value, float) and not math.isfinite(value):
        raise ScheduleError(f"--set {name}: expected a finite number, got {raw!r}")
    return name, value


class Schedule:
    """A validated schedule, its file and the values it was evaluated with.

    Attributes: ``spec`` (the validated :class:`ScheduleSpec`), ``path``,
    ``sha256`` (of the file), ``parameters`` (schedule parameters after overrides),
    ``model_args`` (xacro values after overrides), ``model`` (the loaded
    :class:`~ollie_mb.model.Model`).
    """

    def __init__(self, spec: ScheduleSpec, path: Path, sha256: str, parameters: dict, model_args: dict, model):
        self.spec = spec
        self.path = path
        self.sha256 = sha256
        self.parameters = parameters
        self.model_args = model_args
        self.model = model

    @property
    def total_knots(self) -> int:
        return sum(p.knots for p in self.spec.phases)

    def all_parameters(self) -> dict:
        """Every model and schedule value by name (model args, parameters, ``g``)."""
        out = {k: v for k, v in self.model.args.items()}
        out.update(self.parameters)
        out["g"] = self.model.gravity
        return out


def load_schedule(path: str | Path | None = None, overrides: dict | None = None) -> Schedule:
    """Read, substitute, validate and cross-check a schedule file.

    ``path`` defaults to the shipped ollie.  ``overrides`` maps a schedule
    parameter or a xacro argument of the model to its new value.  Raises
    :class:`~ollie_mb.errors.ScheduleError` (or ``ModelError``) naming the file,
    the field and the value.
    """
    from .model import is_xacro, load_model, xacro_arguments
    from .resources import find_model_file

    path = Path(path) if path is not None else default_schedule()
    overrides = dict(overrides or {})
    try:
        raw_bytes = path.read_bytes()
    except OSError as exc:
        raise ScheduleError(f"{path}: cannot read the schedule: {exc.strerror or exc}") from None
    try:
        raw = yaml.safe_load(raw_bytes.decode("utf-8"))
    except UnicodeDecodeError:
        raise ScheduleError(f"{path}: not a text file (UTF-8 expected)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScheduleError(f"{path}: malformed YAML{where}: {getattr(exc, 'problem', None) or exc}") from None
    if not isinstance(raw, dict):
        raise ScheduleError(f"{path}: expected a mapping of schedule fields at the top level, found {type(raw).__name__}")

    params = raw.get("parameters", {}) or {}
    if not isinstance(params, dict):
        raise ScheduleError(f"{path}: parameters: expected a mapping of NAME: value, found {params!r}")
    model_raw = raw.get("model")
    if not isinstance(model_raw, dict) or not isinstance(model_raw.get("path"), str):
        raise ScheduleError(f"{path}: model.path: expected the model file (a .urdf or .urdf.xacro), found {model_raw!r}")
    model_file = find_model_file(model_raw["path"], path.parent)
    if model_file is None:
        raise ScheduleError(f"{path}: model.path: model file not found: {model_raw['path']!r}")
    declared = xacro_arguments(model_file) if is_xacro(model_file) else {}

    unknown = [k for k in overrides if k not in params and k not in declared]
    if unknown:
        known = list(params) + list(declared)
        raise ScheduleError(
            f"{path}: --set: unknown name(s) "
            + ", ".join(f"'{k}'{did_you_mean(k, known)}" for k in unknown)
            + f"; schedule parameters: {', '.join(params) or 'none'}; model arguments: {', '.join(declared) or 'none'}"
        )
    for k, v in params.items():
        if isinstance(v, float) and not math.isfinite(v):
            raise ScheduleError(f"{path}: parameters.{k}: expected a finite number, found {v}")
    params = {**params, **{k: v for k, v in overrides.items() if k in params}}
    names: dict[str, Any] = {"pi": math.pi}
    # parameters may refer to earlier parameters
    resolved_params: dict[str, Any] = {}
    for k, v in params.items():
        resolved_params[k] = _substitute(v, {**names, **resolved_params}, ("parameters", k), path)
    names.update(resolved_params)

    model_args_raw = model_raw.get("args", {}) or {}
    if not isinstance(model_args_raw, dict):
        raise ScheduleError(f"{path}: model.args: expected a mapping of xacro argument values, found {model_args_raw!r}")
    model_args = {k: _substitute(v, names, ("model", "args", k), path) for k, v in model_args_raw.items()}
    model_args.update({k: v for k, v in overrides.items() if k in declared and k not in params})
    bad_args = [k for k in model_args if k not in declared]
    if bad_args:
        raise ScheduleError(
            f"{path}: model.args: the model {model_file.name} declares no xacro argument "
            + ", ".join(f"'{k}'{did_you_mean(k, declared)}" for k in bad_args)
            + f"; it declares: {', '.join(declared) or 'none'}"
        )
    model = load_model(model_file, model_args)
    for k, v in model.args.items():
        if isinstance(v, float):
            names.setdefault(k, v)

    body = {k: v for k, v in raw.items() if k != "parameters"}
    body = _substitute(body, names, (), path)
    body["parameters"] = resolved_params
    body["model"] = {"path": str(model_file), "args": model_args}
    try:
        spec = ScheduleSpec.model_validate(body)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            found = err.get("input")
            found_s = repr(found) if not isinstance(found, dict) else "a mapping"
            if len(found_s) > 80:
                found_s = found_s[:77] + "..."
            msg = err["msg"]
            if err["type"] == "extra_forbidden":
                msg = "unknown field (misspelt?)"
            problems.append(f"{field_path(_clean_loc(err['loc']))}: {msg}; found {found_s}")
        problems = list(dict.fromkeys(problems))
        raise ScheduleError(f"{path}: {len(problems)} problem(s) in the schedule:", problems) from None

    problems = check_references(spec, model)
    if problems:
        raise ScheduleError(f"{path}: {len(problems)} problem(s) in the schedule:", problems)
    return Schedule(spec, path.resolve(), hashlib.sha256(raw_bytes).hexdigest(), resolved_params, model.args, model)


def _clean_loc(loc) -> tuple:
    """Drop pydantic's union-branch tags from an error location."""
    out = []
    for part in loc:
        if isinstance(part, str) and ("[" in part or part in ("Touchdown", "Liftoff", "PhaseKnot", "int", "str", "float", "bool")
                                      or part.startswith("literal") or part.startswith("function")):
            continue
        out.append(part)
    return tuple(out)


def resolve_knot(spec: ScheduleSpec, ref) -> int:
    """Global knot index (0-based, phases laid end to end) of a knot reference.

    ``middle`` is knot ``T // 2`` of the whole trajectory (the paper's
    ``y_{T/2}``); a phase reference counts inside the phase.
    """
    total = sum(p.knots for p in spec.phases)
    pos = {"start": 0, "middle": total // 2, "end": total - 1}
    if isinstance(ref, str):
        return pos[ref]
    if isinstance(ref, int):
        k = ref if ref >= 0 else total + ref
        if not 0 <= k < total:
            raise ValueError(f"knot {ref} is outside 0..{total - 1}")
        return k
    start = 0
    for ph in spec.phases:
        if ph.name == ref.phase:
            n = ph.knots
            k = {"start": 0, "middle": n // 2, "end": n - 1}.get(ref.knot, ref.knot)
            k = k if k >= 0 else n + k
            if not 0 <= k < n:
                raise ValueError(f"knot {ref.knot} is outside phase '{ph.name}' (0..{n - 1})")
            return start + k
        start += ph.knots
    raise ValueError(f"no phase '{ref.phase}'")


def check_references(spec: ScheduleSpec, model) -> list[str]:
    """Every name the schedule uses must exist: frames and joints in the model,
    points, phases; transitions must agree with the change of contacts."""
    problems: list[str] = []
    frames = set(model.frame_names)
    joints = list(model.joint_names)
    m = model.pinocchio
    if m.nq != m.nv:
        problems.append(f"model: {model.path.name} has nq={m.nq} != nv={m.nv}; only models with one coordinate per velocity are supported")

    def joint_ok(name, where):
        if name not in joints:
            problems.append(f"{where}: the model has no joint '{name}'{did_you_mean(name, joints)}; joints: {', '.join(joints)}")
            return False
        return True

    def point_ok(name, where):
        if name not in spec.points:
            problems.append(f"{where}: no point '{name}'{did_you_mean(name, spec.points)}; points: {', '.join(spec.points) or 'none'}")
            return False
        return True

    for jn in spec.joints:
        joint_ok(jn, f"joints.{jn}")
    for pn, p in spec.points.items():
        if p.frame not in frames:
            problems.append(
                f"points.{pn}.frame: the model has no frame '{p.frame}'{did_you_mean(p.frame, frames)}"
            )
    names = [p.name for p in spec.phases]
    for i, n in enumerate(names):
        if names.index(n) != i:
            problems.append(f"phases[{i}].name: '{n}' is used by phases[{names.index(n)}] too; phase names must be unique")
    prev: set[str] = set()
    for i, ph in enumerate(spec.phases):
        where = f"phases[{i}]"
        for j, c in enumerate(ph.contacts):
            point_ok(c, f"{where}.contacts[{j}]")
        for j, c in enumerate(ph.clearance or []):
            point_ok(c, f"{where}.clearance[{j}]")
        for gn in ph.guess:
            joint_ok(gn, f"{where}.guess.{gn}")
        cur = set(ph.contacts)
        if i == 0 and ph.enter:
            problems.append(f"{where}.enter: the first phase has no transition into it; found {len(ph.enter)} event(s)")
        if i > 0:
            touched, lifted = set(), set()
            for j, ev in enumerate(ph.enter):
                w = f"{where}.enter[{j}]"
                if isinstance(ev, Touchdown):
                    if not point_ok(ev.touchdown, f"{w}.touchdown"):
                        continue
                    if ev.touchdown in prev:
                        problems.append(f"{w}.touchdown: '{ev.touchdown}' is already in contact in phases[{i - 1}]")
                    if ev.touchdown in cur and ev.restitution != 0:
                        problems.append(
                            f"{w}.restitution: '{ev.touchdown}' stays in contact in this phase, so it must land plastically (0); found {ev.restitution:g}"
                        )
                    if ev.law == "guard" and ev.joint is not None:
                        joint_ok(ev.joint, f"{w}.joint")
                    if ev.law == "newton" and ev.joint is not None and ev.joint not in joints:
                        joint_ok(ev.joint, f"{w}.joint")
                    touched.add(ev.touchdown)
                else:
                    if not point_ok(ev.liftoff, f"{w}.liftoff"):
                        continue
                    if ev.liftoff not in prev or ev.liftoff in cur:
                        problems.append(f"{w}.liftoff: '{ev.liftoff}' must be a contact of phases[{i - 1}] and not of this phase")
                    lifted.add(ev.liftoff)
            if sum(isinstance(ev, Touchdown) for ev in ph.enter) > 1:
                problems.append(f"{where}.enter: at most one touchdown per transition")
            for c in sorted(cur - prev - touched):
                problems.append(f"{where}.contacts: '{c}' is not in contact in phases[{i - 1}]; declare how it lands: enter: [{{touchdown: {c}}}]")
            for c in sorted(prev - cur - lifted):
                problems.append(f"{where}.contacts: '{c}' leaves the ground; declare enter: [{{liftoff: {c}}}]")
        prev = cur
    for section in ("initial", "final"):
        b = getattr(spec, section)
        for kind in ("position", "velocity"):
            for jn in getattr(b, kind):
                joint_ok(jn, f"{section}.{kind}.{jn}")

    def quantity_ok(q, where):
        if q.joint is not None:
            joint_ok(q.joint, f"{where}.joint")
        if q.frame is not None and q.frame not in frames:
            problems.append(f"{where}.frame: the model has no frame '{q.frame}'{did_you_mean(q.frame, frames)}")
        if q.at is not None:
            try:
                resolve_knot(spec, q.at)
            except ValueError as exc:
                problems.append(f"{where}.at: {exc}")

    for i, c in enumerate(spec.constraints):
        quantity_ok(c, f"constraints[{i}]")
    for i, t in enumerate(spec.objective):
        if t.term in ("maximize", "minimize"):
            quantity_ok(t, f"objective[{i}]")
    for name, r in spec.report.items():
        if r.phase_start is not None:
            if r.phase_start not in names:
                problems.append(f"report.{name}.phase_start: no phase '{r.phase_start}'{did_you_mean(r.phase_start, names)}")
        else:
            quantity_ok(r, f"report.{name}")
    return problems
