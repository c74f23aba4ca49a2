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
import inspect
import math
import re
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .errors import InputError, ScheduleError, did_you_mean
from .resources import default_schedule

Number = Annotated[float, Field(allow_inf_nan=False)]
MAX_KNOTS = 100_000  # knots per phase: a bound against a typo's endless build (5 phases x 100 knots is the ollie)
Range = tuple[Number, Number]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _check_range(v: Range | None) -> Range | None:
    if v is not None and v[0] > v[1]:
        raise ValueError(f"expected [lower, upper] with lower <= upper (here lower {v[0]:g} > upper {v[1]:g})")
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


class ImpactActuator(_Strict):
    """What a motion-controlled joint's actuator does during an impact (which takes no time).

    ``law: hold`` — the joint is locked: its velocity is continuous through the
    impact and the actuator delivers whatever impulse (N m s for a revolute
    joint, N s for a prismatic one) that needs.  With ``duration`` (s, the
    impact's real duration, an idealisation declared in the schedule) that
    impulse is bounded by the joint's effort limit times the duration:
    ``effort`` gives ``[lo, hi] x duration``; ``torque_speed`` gives
    ``|impulse| <= duration x stall (1 - |velocity| / free_speed)`` at the held
    velocity.  A joint with an effort limit cannot hold without ``duration``.
    ``law: free`` — no impulsive effort: the joint's row of the momentum balance
    holds with zero impulse (its velocity jumps as the impact makes it);
    ``duration`` is then only recorded.
    """

    law: Literal["hold", "free"]
    duration: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None


DEFAULT_ACTUATOR = ImpactActuator(law="hold")  # a joint without an effort limit that a touchdown does not name


class Touchdown(_Strict):
    """A point reaches the ground at the start of a phase, with an impact.

    ``law: newton`` — Newton's restitution at the point: its normal velocity after
    is ``-restitution`` times the one before, by a non-negative normal impulse;
    each motion-controlled joint does what ``actuators`` declares for it
    (:class:`ImpactActuator`: ``hold``, ``free``, or ``hold`` with an impulse
    bound ``duration``); a joint it does not name holds (the paper's
    assumption), unless the joint has an effort limit: then it must be named.
    ``law: guard`` — the paper's guard: the velocity of ``joint`` is multiplied by
    ``-restitution``, every other velocity is unchanged (motion-controlled joints
    hold).  It cannot keep contacts that stay down at rest, so it is refused
    where a contact stays down through the impact.
    A point that is a contact of the new phase must land plastically
    (``restitution: 0``); otherwise it strikes and leaves.
    """

    touchdown: str
    law: Literal["newton", "guard"] = "newton"
    restitution: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 0.0
    joint: str | None = None
    actuators: dict[str, Union[Literal["hold", "free"], ImpactActuator]] = {}

    def actuator(self, joint: str) -> tuple[ImpactActuator, bool]:
        """``(law, declared)`` of a motion-controlled joint at this impact."""
        a = self.actuators.get(joint)
        if a is None:
            return DEFAULT_ACTUATOR, False
        return (ImpactActuator(law=a) if isinstance(a, str) else a), True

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
    knots: Annotated[int, Field(ge=2, le=MAX_KNOTS)]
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
            raise ValueError("expected time bounds >= 0 s")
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


class _Bounded(_Strict):
    """A value that ``equals`` a number or lies within ``[min, max]`` (either side may be open)."""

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

    def bounds(self) -> tuple[float, float]:
        """``(lower, upper)`` of the row: ``(equals, equals)``, or ``min``/``max`` with open sides infinite."""
        if self.equals is not None:
            return self.equals, self.equals
        return (-math.inf if self.min is None else self.min, math.inf if self.max is None else self.max)


class KnotConstraint(Quantity, _Bounded):
    """``quantity`` at knot ``at`` equals a value or lies within ``[min, max]``."""

    at: KnotRef


class Term(_Strict):
    """One weighted objective term.

    - ``effort``: integral of the sum of squared controls (accelerations) dt;
    - ``torque``: integral of the sum of squared motion-controlled efforts dt, over (total weight x 1 m)^2;
    - ``force``: integral of the sum of squared contact forces dt, over (total weight)^2;
    - ``time``: total duration (s);
    - ``peak_torque``: the largest |effort| of the motion-controlled joints over every knot,
      over (total weight x 1 m) (an epigraph variable bounds each knot's effort);
    - ``maximize`` / ``minimize``: a quantity at a knot, or ``design:`` an expression
      of the design variables (e.g. ``"L + 2*w"``, in their units).
    """

    term: Literal["effort", "torque", "force", "time", "maximize", "minimize", "peak_torque"]
    weight: Number = 1.0
    joint: str | None = None
    derivative: Literal[0, 1] = 0
    frame: str | None = None
    axis: Literal["x", "y", "z"] = "z"
    at: KnotRef | None = None
    design: str | None = None

    @model_validator(mode="after")
    def _quantity(self):
        if self.term in ("maximize", "minimize") and self.design is not None:
            if self.joint is not None or self.frame is not None or self.at is not None:
                raise ValueError(f"term {self.term} with design takes no joint, frame or at")
        elif self.term in ("maximize", "minimize"):
            if (self.joint is None) == (self.frame is None) or self.at is None:
                raise ValueError(f"term {self.term} needs one of joint or frame, and at")
        return self


class DesignVar(_Strict):
    """A design variable (a decision variable of the NLP that changes the model).

    For a xacro model its name is a declared xacro argument; for a plain URDF,
    ``urdf`` names the number it sets: ``"joint NAME origin x|y|z"``,
    ``"link NAME mass"``, ``"link NAME com x|y|z"`` or ``"link NAME inertia ixx|..."``.
    ``bounds`` and ``start`` are in the argument's units (default start: the
    model's value, or ``--set NAME=VALUE``).
    """

    bounds: Range
    start: Number | None = None
    urdf: str | None = None

    @field_validator("bounds")
    @classmethod
    def _bounds_ok(cls, v):
        return _check_range(v)


class DesignConstraint(_Bounded):
    """``expr`` (an expression of design variables, e.g. ``"L + 2*w"``) equals a value or lies in ``[min, max]``."""

    expr: str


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
    """The integration rule between knots: ``euler`` (semi-implicit, first order), ``trapezoidal`` (second order)
    or ``hermite_simpson`` (separated form with a midpoint per interval, fourth order)."""

    rule: Literal["euler", "trapezoidal", "hermite_simpson"] = "trapezoidal"


class Solver(_Strict):
    """IPOPT options; ``options`` passes any other IPOPT option through."""

    max_iter: Annotated[int, Field(gt=0, lt=2**31)] = 1000  # IPOPT's int
    tol: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 1e-8
    linear_solver: str = "mumps"
    print_level: Annotated[int, Field(ge=0, le=12)] = 0
    max_wall_time: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 300.0
    options: dict[str, Union[Number, str, int]] = {}
    # how a cold solve starts: "cold" from the default guess on the schedule's grid;
    # "coarse" from the solution (primal and multipliers) of the same schedule on a
    # grid of ``coarse_knots`` knots in its longest phase (ollie_mb.coarse)
    start: Literal["cold", "coarse"] = "cold"
    coarse_knots: Annotated[int, Field(ge=3)] = 20
    coarse_max_iter: Annotated[int, Field(gt=0)] = 200  # the coarse grid's iteration limit
    # iteration budget of the fine solve when the coarse one did not succeed: a request
    # the coarse grid cannot meet ends after this many fine iterations instead of max_iter;
    # 0: no fine try (the coarse grid's verdict is the answer)
    coarse_fail_iter: Annotated[int, Field(ge=0)] = 150
    # a second, finer coarse grid (knots in the longest phase) solved cold when the first fails,
    # before the verdict or the fine try; 0: none
    coarse_retry_knots: Annotated[int, Field(ge=0)] = 0


class Requirement(_Strict):
    """A precondition of the request, checked before anything is built: ``value`` within
    ``[min, max]``; ``message`` says why in the field's words."""

    value: Number
    min: Number | None = None
    max: Number | None = None
    message: str


class Tracking(_Strict):
    """Weights of the tracking controller (``ollie-mb track``), as Bryson scales: the error of each kind that
    costs as much as the control ``control`` (default: the magnitude of each controlled joint's acceleration
    bound); ``terminal`` multiplies the state weight at the plan's end."""

    position: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.01  # m
    angle: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.02  # rad
    velocity: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.1  # m/s
    angular_velocity: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.2  # rad/s
    control: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None  # rad/s^2 or m/s^2
    terminal: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 10.0


class ScheduleSpec(_Strict):
    """The whole schedule file, after parameters are substituted."""

    name: str = "schedule"
    model: ModelRef
    parameters: dict[str, Union[Number, str, bool]] = {}
    joints: dict[str, JointSpec] = {}
    points: dict[str, Point] = {}
    phases: Annotated[list[Phase], Field(min_length=1)]
    requires: list[Requirement] = []
    initial: Boundary = Boundary()
    final: Boundary = Boundary()
    constraints: list[KnotConstraint] = []
    objective: list[Term] = [Term(term="effort")]
    report: dict[str, ReportItem] = {}
    design: dict[str, DesignVar] = {}
    design_constraints: list[DesignConstraint] = []
    transcription: Transcription = Transcription()
    solver: Solver = Solver()
    tracking: Tracking | None = None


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


def _short(value, limit: int = 80) -> str:
    """A value as the user wrote it (YAML-ish), cut to ``limit`` characters."""
    if isinstance(value, dict):
        text = "{" + ", ".join(f"{k}: {_short(v, limit)}" for k, v in value.items()) + "}"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_short(v, limit) for v in value) + "]"
    elif isinstance(value, float):
        text = {math.inf: ".inf", -math.inf: "-.inf"}.get(value, ".nan" if value != value else f"{value:g}")
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif value is None:
        text = "null"
    elif isinstance(value, str):
        text = repr(value)
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class _TooLarge(ArithmeticError):
    """An expression's intermediate number would be too large to compute quickly."""


def _bounded(op):
    """``op`` (``**``, ``*``, ``<<``) refusing results beyond about 1e308 before computing them.

    An exponent tower (``9**9**9``) or a long product of big integers would
    otherwise take minutes of CPU and gigabytes; no schedule value needs more
    than a double holds.
    """
    import operator

    def log10(x) -> float:
        if isinstance(x, int):
            return (x.bit_length() - 1) * 0.30103 if x else -math.inf
        return math.log10(abs(x)) if x else -math.inf

    def check(a, b):
        if not all(isinstance(x, int) for x in (a, b)):  # floats overflow to inf (reported) or raise at once
            return
        if op is operator.pow:
            if abs(b) > 1e6 or (abs(a) > 1 and abs(b) * log10(a) > 308):
                raise _TooLarge(f"{a:.6g} ** {b:.6g} is too large (expected results below 1e308)")
        elif op is operator.mul:
            if log10(a) + log10(b) > 308:
                raise _TooLarge(f"{a:.6g} * {b:.6g} is too large (expected results below 1e308)")
        elif op is operator.lshift:
            if isinstance(b, int) and b > 1000:
                raise _TooLarge(f"{a} << {b} is too large")

    def run(a, b):
        check(a, b)
        return op(a, b)

    return run


def _evaluator(names: dict, funcs: dict):
    import ast
    import operator

    import simpleeval

    ops = dict(simpleeval.DEFAULT_OPERATORS)
    ops[ast.Pow] = _bounded(operator.pow)
    mult = ops[ast.Mult]  # simpleeval's own bounds strings and lists

    def safe_mult(a, b, _checked=_bounded(operator.mul)):
        if isinstance(a, (int, float)) and isinstance(b, (int, float)):
            return _checked(a, b)
        return mult(a, b)

    ops[ast.Mult] = safe_mult
    ops[ast.LShift] = _bounded(operator.lshift)
    return simpleeval.EvalWithCompoundTypes(operators=ops, names=names, functions=funcs)


MAX_EXPRESSION = 2000  # characters inside one ${...}


RESERVED_NAMES = {"pi": "the constant 3.14159...", "g": "the model's gravity (m/s^2, in solution.json)"}


def _evaluate(expr: str, names: dict, where: str, path: Path):
    from simpleeval import NameNotDefined

    from .safe_yaml import check_int

    funcs = {f: getattr(math, f) for f in ("sin", "cos", "tan", "sqrt", "atan2", "asin", "acos", "exp", "log")}
    funcs.update(abs=abs, min=min, max=max)
    if len(expr) > MAX_EXPRESSION:
        raise ScheduleError(f"{path}: {where}: the expression '${{{expr[:40]}...}}' is {len(expr)} characters long; "
                            f"expected at most {MAX_EXPRESSION}")
    try:
        value = _evaluator(names, funcs).eval(expr)
    except NameNotDefined as exc:
        raise ScheduleError(
            f"{path}: {where}: unknown name '{exc.name}' in '${{{expr}}}'{did_you_mean(exc.name, names)}; "
            f"known: {', '.join(str(n) for n in names)}"
        ) from None
    except Exception as exc:
        raise ScheduleError(f"{path}: {where}: cannot evaluate '${{{expr}}}': {exc}") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise ScheduleError(f"{path}: {where}: expected a finite number; found {_short(value)} (written '${{{expr}}}')")
    try:
        check_int(value, f"{path}: {where}")
    except InputError as exc:
        raise ScheduleError(f"{exc} (written '${{{expr[:60]}}}')") from None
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


def _non_finite(value) -> bool:
    """True for a float (or a text spelling one: ``nan``, ``inf``, ``.inf``) that is not finite."""
    if isinstance(value, bool):
        return False
    if isinstance(value, float):
        return not math.isfinite(value)
    if isinstance(value, str):
        text = value.strip().lower().lstrip("+-")
        if text in (".nan", ".inf"):
            return True
        try:
            return not math.isfinite(float(value))
        except ValueError:
            return False
    return False


def parse_override(text: str) -> tuple[str, Any]:
    """``"NAME=VALUE"`` -> ``(NAME, VALUE)``; VALUE is read as YAML (a number, a word, a list)."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ScheduleError(f"--set {text!r}: expected NAME=VALUE, e.g. --set jump_height=0.4")
    if not raw.strip():
        raise ScheduleError(f"--set {text!r}: expected a value after '{name}=', found nothing")
    from .safe_yaml import YAMLInputError, check_int, load

    try:
        value = load(raw, f"--set {name}")
    except YAMLInputError as exc:
        raise ScheduleError(str(exc).replace(": line 1:", ":")) from None
    except yaml.YAMLError:
        value = raw
    check_int(value, f"--set {name}")
    if _non_finite(value):
        raise ScheduleError(f"--set {name}: expected a finite number; found {raw.strip()!r}")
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
    path = Path(path) if path is not None else default_schedule()
    try:
        return _load_schedule(path, dict(overrides or {}))
    except RecursionError:
        raise ScheduleError(f"{path}: the schedule nests too deeply (a recursive YAML alias?)") from None


def _load_schedule(path: Path, overrides: dict) -> Schedule:
    from .errors import ModelError
    from .model import is_xacro, load_model, xacro_arguments
    from .resources import find_model_file, folder

    try:
        raw_bytes = path.read_bytes()
    except FileNotFoundError:
        raise ScheduleError(f"{path}: schedule file not found (expected a YAML file, e.g. experiments/schedules/ollie.yaml)") from None
    except IsADirectoryError:
        raise ScheduleError(f"{path}: expected a schedule file (YAML), found a folder") from None
    except OSError as exc:
        raise ScheduleError(f"{path}: cannot read the schedule: {exc.strerror or exc}") from None
    from .safe_yaml import YAMLInputError, load as load_yaml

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
            f"found {'an empty file' if raw is None else _short(raw)}"
        )
    bad_keys = [k for k in raw if not isinstance(k, str)]
    if bad_keys:
        raise ScheduleError(f"{path}: expected field names (text) at the top level, found {_short(bad_keys[0])}")

    params = raw.get("parameters", {})
    params = {} if params is None else params
    if not isinstance(params, dict):
        raise ScheduleError(f"{path}: parameters: expected a mapping of NAME: value, found {_short(params)}")
    for k, v in params.items():
        if not isinstance(k, str) or not k.isidentifier():
            raise ScheduleError(f"{path}: parameters: expected a name (letters, digits, _); found {_short(k)}")
        if k in RESERVED_NAMES:
            raise ScheduleError(f"{path}: parameters.{k}: '{k}' is {RESERVED_NAMES[k]} in every expression and cannot "
                                f"be redefined; found {_short(v)}. Expected another name")
        if _non_finite(v):
            raise ScheduleError(f"{path}: parameters.{k}: expected a finite number; found {_short(v)}")
        if not isinstance(v, (int, float, str, bool)):
            raise ScheduleError(f"{path}: parameters.{k}: expected a number, a word or '${{...}}'; found {_short(v)}")
    model_raw = raw.get("model")
    if not isinstance(model_raw, dict) or not isinstance(model_raw.get("path"), str):
        found = "nothing" if model_raw is None else (
            _short(model_raw.get("path")) if isinstance(model_raw, dict) else _short(model_raw))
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

    design_raw = raw.get("design")
    design_names = [k for k in design_raw if isinstance(k, str)] if isinstance(design_raw, dict) else []
    from .safe_yaml import check_int

    for k, v in overrides.items():  # the library's overrides (a sweep's values) as --set's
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
    params = {**params, **{k: v for k, v in overrides.items() if k in params}}
    names: dict[str, Any] = {"pi": math.pi}
    # parameters may refer to earlier parameters
    resolved_params: dict[str, Any] = {}
    for k, v in params.items():
        resolved_params[k] = _substitute(v, {**names, **resolved_params}, ("parameters", k), path)
    names.update(resolved_params)

    model_args_raw = model_raw.get("args", {})
    model_args_raw = {} if model_args_raw is None else model_args_raw
    if not isinstance(model_args_raw, dict):
        raise ScheduleError(f"{path}: model.args: expected a mapping of xacro argument values, found {_short(model_args_raw)}")
    model_args = {k: _substitute(v, names, ("model", "args", k), path) for k, v in model_args_raw.items()}
    model_args.update({k: v for k, v in overrides.items() if k in declared and k not in params})
    bad_args = [k for k in model_args if k not in declared]
    if bad_args:
        raise ScheduleError(
            f"{path}: model.args: the model {model_file.name} declares no xacro argument "
            + ", ".join(f"'{k}'{did_you_mean(k, declared)}" for k in bad_args)
            + f"; it declares: {', '.join(declared) or 'none'}"
        )
    for k, v in model_args.items():
        if _non_finite(v) or not isinstance(v, (int, float, str, bool)):
            via = " (from --set)" if k in overrides else ""
            raise ScheduleError(f"{path}: model.args.{k}: expected a finite number (or a word){via}; found {_short(v)}")
    design_vars = _design_variables(design_raw, names, overrides, model_args, declared, is_xacro(model_file), path)
    try:
        model = load_model(model_file, model_args)
        if design_vars is not None:
            from .design import read_urdf_number, with_design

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
    if design_vars:
        used = _design_references(raw, {v.name for v in design_vars}, ())
        if used:
            raise _problems_error(path, used)
    for k, v in model.args.items():
        if isinstance(v, float):
            names.setdefault(k, v)

    written = {k: v for k, v in raw.items() if k != "parameters"}
    body = _substitute(written, names, (), path)
    body["parameters"] = resolved_params
    body["model"] = {**{k: v for k, v in model_raw.items() if k not in ("path", "args")},
                     "path": str(model_file), "args": model_args}
    written["parameters"] = raw.get("parameters")
    try:
        spec = ScheduleSpec.model_validate(body)
    except ValidationError as exc:
        raise _problems_error(path, _validation_problems(exc, body, written, overrides)) from None

    problems = check_references(spec, model)
    if problems:
        raise _problems_error(path, problems)
    check_requirements(spec, path, raw.get("requires"))
    return Schedule(spec, path.resolve(), hashlib.sha256(raw_bytes).hexdigest(), resolved_params, model.args, model)


def _design_variables(design_raw, names: dict, overrides: dict, model_args: dict, declared: dict, xacro: bool, path: Path):
    """The schedule's design variables (``design.NAME: {bounds, start, urdf}``), their start
    values set into ``model_args`` for a xacro model; None when the section is absent or
    malformed (the schema check then reports it)."""
    from .design import DesignVariable, parse_locator

    if not design_raw or not isinstance(design_raw, dict):
        return None
    body = _substitute(design_raw, names, ("design",), path)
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
                raise ScheduleError(f"{where}: --set {name}: expected a number; found {_short(overrides[name])}") from None
        loc = None
        if xacro:
            if d.urdf is not None:
                raise ScheduleError(f"{where}.urdf: the model is a xacro: a design variable is one of its arguments "
                                    f"({', '.join(declared)}), named by the key; drop urdf:")
            if name not in declared:
                raise ScheduleError(f"{where}: the model declares no xacro argument '{name}'{did_you_mean(name, declared)}; "
                                    f"it declares: {', '.join(declared) or 'none'}")
            if start is None:
                given = model_args.get(name, declared[name])
                try:
                    start = float(given)
                except (TypeError, ValueError):
                    raise ScheduleError(f"{where}: the argument's value {_short(given)} is not a number") from None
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


# --------------------------------------------------------------------------
# Pydantic's errors, in words: the field path, what was expected, what was found
# --------------------------------------------------------------------------

_MISSING = object()

# how a few types and models are written in a schedule, for "expected ..."
_MODEL_FORMS = {
    "Touchdown": "{touchdown: POINT, law: newton|guard, restitution: E, joint: JOINT, actuators: {JOINT: hold|free}}",
    "ImpactActuator": "hold | free | {law: hold|free, duration: S}",
    "Liftoff": "{liftoff: POINT}",
    "PhaseKnot": "{phase: NAME, knot: K}",
}


def _unwrap(t):
    """Strip ``Annotated`` and ``Optional`` from a type annotation; resolve forward references."""
    while True:
        if isinstance(t, (str, typing.ForwardRef)):
            t = globals().get(t if isinstance(t, str) else t.__forward_arg__)
            continue
        if typing.get_origin(t) is Annotated:
            t = typing.get_args(t)[0]
            continue
        if _is_union(t):
            args = [a for a in typing.get_args(t) if a is not type(None)]
            if len(args) == 1:
                t = args[0]
                continue
        return t


def _is_union(t) -> bool:
    return typing.get_origin(t) in (Union, types.UnionType)


def _branches(t) -> list:
    return [a for a in typing.get_args(t) if a is not type(None)]


def _is_model(t) -> bool:
    return inspect.isclass(t) and issubclass(t, BaseModel)


def _branch_for(tag, branches):
    """The branch of a union that pydantic names ``tag`` in an error location."""
    if not isinstance(tag, str):
        return None
    for b in branches:
        u = _unwrap(b)
        if _is_model(u):
            if tag == u.__name__ or tag.endswith(f", {u.__name__}]"):
                return b
        elif typing.get_origin(u) is Literal:
            if tag.startswith("literal["):
                return b
        elif inspect.isclass(u) and typing.get_origin(u) is None:
            if tag == u.__name__:
                return b
        elif typing.get_origin(u) is not None and tag.startswith(getattr(typing.get_origin(u), "__name__", "?") + "["):
            return b
    return None


def _walk(loc) -> tuple[list[int], list]:
    """Walk the schema along an error location.

    Returns the positions in ``loc`` that are pydantic's union-branch tags, and
    the (unwrapped) type at each prefix of ``loc`` (``len(loc) + 1`` entries).
    """
    t = ScheduleSpec
    tags: list[int] = []
    at: list = []
    for i, part in enumerate(loc):
        t = _unwrap(t) if t is not None else None
        at.append(t)
        if t is None or part == "[key]":
            continue
        if _is_union(t):
            b = _branch_for(part, _branches(t))
            if b is not None:
                tags.append(i)
            t = b
        elif _is_model(t):
            f = t.model_fields.get(part) if isinstance(part, str) else None
            t = f.annotation if f is not None else None
        elif typing.get_origin(t) in (list, tuple):
            args = typing.get_args(t)
            if typing.get_origin(t) is tuple and isinstance(part, int) and Ellipsis not in args and part < len(args):
                t = args[part]
            else:
                t = args[0] if args else None
        elif typing.get_origin(t) is dict:
            t = typing.get_args(t)[1]
        else:
            t = None
    at.append(_unwrap(t) if t is not None else None)
    return tags, at


def _lookup(node, loc):
    for part in loc:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and -len(node) <= part < len(node):
            node = node[part]
        else:
            return _MISSING
    return node


def _describe_type(t) -> str:
    """How a value of type ``t`` is written, for "expected ...": 'an integer', '{liftoff: POINT}', ..."""
    t = _unwrap(t)
    if _is_union(t):
        return " or ".join(_describe_type(b) for b in _branches(t))
    if _is_model(t):
        return _MODEL_FORMS.get(t.__name__) or "a mapping with " + ", ".join(t.model_fields)
    if typing.get_origin(t) is Literal:
        vals = [repr(v) if isinstance(v, str) else str(v) for v in typing.get_args(t)]
        return vals[0] if len(vals) == 1 else ", ".join(vals[:-1]) + " or " + vals[-1]
    if typing.get_origin(t) is tuple:
        return "a pair [lower, upper]"
    if typing.get_origin(t) is list:
        return "a list"
    if typing.get_origin(t) is dict:
        return "a mapping of NAME: value"
    return {int: "an integer", float: "a finite number", str: "a word (text)", bool: "true or false"}.get(t, str(t))


_SHALLOW = ("literal_error", "int_from_float", "model_type", "model_attributes_type", "missing")


def _is_shallow(err, end: int) -> bool:
    """An error about the type of the value itself (the union branch does not fit at all)."""
    return len(err["loc"]) == end and (err["type"].endswith(("_type", "_parsing")) or err["type"] in _SHALLOW)


def _expected(err, t) -> str:
    """'expected ...' for one pydantic error at a value of type ``t``."""
    kind, ctx = err["type"], err.get("ctx") or {}
    noun = "an integer" if t is int else "a number"
    if kind in ("int_type", "int_parsing"):
        return "an integer"
    if kind == "int_from_float":
        return "an integer (no fractional part)"
    if kind in ("float_type", "float_parsing", "finite_number"):
        return "a finite number"
    if kind == "string_type":
        return "a word (text)"
    if kind in ("bool_type", "bool_parsing"):
        return "true or false"
    if kind == "literal_error":
        expected = str(ctx.get("expected", ""))
        return f"one of {expected}" if " or " in expected else expected
    if kind == "greater_than_equal":
        return f"{noun} >= {ctx.get('ge')}"
    if kind == "greater_than":
        return f"{noun} > {ctx.get('gt')}"
    if kind == "less_than_equal":
        return f"{noun} <= {ctx.get('le')}"
    if kind == "less_than":
        return f"{noun} < {ctx.get('lt')}"
    if kind in ("too_short", "too_long", "tuple_type") and typing.get_origin(t) is tuple:
        return "a pair [lower, upper]"
    if kind == "too_short":
        n = ctx.get("min_length")
        return f"a list of at least {n} item{'' if n == 1 else 's'}"
    if kind == "too_long":
        return f"at most {ctx.get('max_length')} item(s)"
    if kind in ("list_type", "tuple_type"):
        return "a list"
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return _describe_type(t) if _is_model(t) else "a mapping of NAME: value"
    return err["msg"][:1].lower() + err["msg"][1:]


def _validation_problems(exc: ValidationError, body: dict, written: dict, overrides: dict) -> list[str]:
    """One line per problem: the field path, what was expected, what was found (and how it was written)."""
    errors = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        tags, at = _walk(loc)
        errors.append({**err, "loc": loc, "tags": list(tags), "alltags": tags, "at": at})

    # Pick the branch of each union that the value was meant to be (the one whose
    # errors are about its content, fewest first); when none fits, one message.
    synthetic = []
    for _ in range(8):  # nesting depth of unions in the schema
        pending = [e for e in errors if e["tags"]]
        if not pending:
            break
        sites: dict[tuple, dict[str, list]] = {}
        for e in pending:
            i = e["tags"][0]
            sites.setdefault(e["loc"][:i], {}).setdefault(e["loc"][i], []).append(e)
        for site, by_tag in sites.items():
            fits = {tag: es for tag, es in by_tag.items() if not any(_is_shallow(e, len(site) + 1) for e in es)}
            best = min(fits.values(), key=len) if fits else None
            if best is not None and sum(len(es) == len(best) for es in fits.values()) > 1:
                best = None
            for es in by_tag.values():
                for e in es:
                    if best is not None and es is best:
                        e["tags"] = e["tags"][1:]
                    else:
                        e["drop"] = True
            if best is None:
                first = next(iter(by_tag.values()))[0]
                clean = _clean(site, first["alltags"])
                synthetic.append({"type": "union", "clean": clean, "at": first["at"][: len(site) + 1],
                                  "input": _lookup(body, clean), "union": first["at"][len(site)]})
        errors = [e for e in errors if not e.get("drop")]
    for e in errors:
        e["clean"] = _clean(e["loc"], e["alltags"])

    extras = {}
    for e in errors:
        if e["type"] == "extra_forbidden":
            extras.setdefault(e["clean"][:-1], []).append(e)
    problems: list[tuple[str, str]] = []
    for e in errors + synthetic:
        clean = e["clean"]
        t = e["at"][-1]
        parent = e["at"][-2] if len(e["at"]) > 1 else None
        value = _lookup(body, clean)
        if e["type"] == "extra_forbidden":
            key = clean[-1]
            fields = list(parent.model_fields) if _is_model(parent) else []
            hint = did_you_mean(str(key), fields)
            what = f"unknown field '{key}'{hint}"
            if fields:
                what += f"; expected one of: {', '.join(fields)}"
            problems.append((field_path(clean), what))
            continue
        if e["type"] == "missing" and typing.get_origin(parent) is tuple:  # [lo] for [lo, hi]
            problems.append((field_path(clean[:-1]), f"expected a pair [lower, upper]; found {_short(_lookup(body, clean[:-1]))}"))
            continue
        if e["type"] == "missing":
            key = clean[-1]
            if any(did_you_mean(str(x["clean"][-1]), [key]) for x in extras.get(clean[:-1], [])):
                continue  # reported as the misspelt field
            problems.append((field_path(clean), "required field is missing"))
            continue
        if e["type"] == "union":
            text = f"expected {_describe_type(e['union'])}; found {_short(e['input'])}"
        elif e["type"] in ("value_error", "assertion_error"):
            msg = str((e.get("ctx") or {}).get("error") or e["msg"])
            text = f"{msg}; found {_short(value if value is not _MISSING else e.get('input'))}"
        elif clean and clean[-1] == "[key]":
            clean = clean[:-1]
            text = f"expected names (text) as keys; found {_short(e.get('input'))}"
        else:
            found = value if value is not _MISSING else e.get("input")
            text = f"expected {_expected(e, t)}; found {_short(found)}"
        text += _written_as(written, body, clean, overrides)
        problems.append((field_path(clean), text))

    return [f"{where}: {text}" for where, text in problems]


def _clean(loc, tags) -> tuple:
    return tuple(p for i, p in enumerate(loc) if i not in tags)


def _clean_loc(loc) -> tuple:
    """Drop pydantic's union-branch tags from an error location."""
    return _clean(loc, _walk(tuple(loc))[0])


def _written_as(written: dict, body: dict, loc: tuple, overrides: dict) -> str:
    """`` (written '${knots}', --set knots=1)`` when the value came from an expression."""
    raw = _lookup(written, loc)
    if raw is _MISSING or _short(raw) == _short(_lookup(body, loc)):
        return ""
    text = f" (written {_short(raw)}"
    used = set(re.findall(r"[A-Za-z_]\w*", str(raw)))
    sets = [f"--set {k}={_short(v)}" for k, v in overrides.items() if k in used]
    return text + (", " + ", ".join(sets) if sets else "") + ")"


class RequestRefused(ScheduleError):
    """A request the schedule declares it cannot meet (``requires:``): refused before solving."""


def check_requirements(spec: ScheduleSpec, path: Path, written=None) -> None:
    """Raise :class:`RequestRefused` naming the first ``requires`` entry the values do not meet."""
    for i, req in enumerate(spec.requires):
        lo = -math.inf if req.min is None else req.min
        hi = math.inf if req.max is None else req.max
        if not lo <= req.value <= hi:
            src = ""
            if isinstance(written, list) and i < len(written) and isinstance(written[i], dict):
                src = f" ('{written[i].get('value')}')"
            bound = f"below the minimum {lo:.4g}" if req.value < lo else f"above the maximum {hi:.4g}"
            raise RequestRefused(f"{path}: requires[{i}]: value {req.value:.4g}{src} is {bound}: {req.message}")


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
    names = [ph.name for ph in spec.phases]
    raise ValueError(f"no phase '{ref.phase}'{did_you_mean(ref.phase, names)}; phases: {', '.join(names)}")


def duplicate_problems(spec: ScheduleSpec) -> list[str]:
    """A name listed twice where each may appear once: a contact (its force would be split in two), a
    clearance point, a point in one transition's events; two contacts of a phase on one frame."""
    problems: list[str] = []

    def once(items, where: str, what: str):
        seen: dict = {}
        for j, x in enumerate(items):
            if x in seen:
                problems.append(f"{where}[{j}]: '{x}' is listed twice (also at {where}[{seen[x]}]); expected each {what} once")
            else:
                seen.setdefault(x, j)

    for i, ph in enumerate(spec.phases):
        where = f"phases[{i}]"
        once(ph.contacts, f"{where}.contacts", "contact")
        once(ph.clearance or [], f"{where}.clearance", "point")
        events = [ev.touchdown if isinstance(ev, Touchdown) else ev.liftoff for ev in ph.enter]
        once(events, f"{where}.enter", "point (one event per point and transition)")
        frames: dict = {}
        for j, c in enumerate(dict.fromkeys(ph.contacts)):
            p = spec.points.get(c)
            if p is None:
                continue
            if p.frame in frames:
                problems.append(f"{where}.contacts: '{frames[p.frame]}' and '{c}' are both the frame '{p.frame}'; "
                                f"expected contacts at distinct frames")
            frames.setdefault(p.frame, c)
    return problems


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
            problems.append(f"{where}: the model {model.path.name} has no joint '{name}'{did_you_mean(name, joints)}; its joints: {', '.join(joints)}")
            return False
        return True

    def point_ok(name, where):
        if name not in spec.points:
            declared = (f"expected one of the declared points: {', '.join(spec.points)}" if spec.points else
                        "the schedule declares no points (points: {NAME: {frame: FRAME, height: H}})")
            problems.append(f"{where}: no point '{name}'{did_you_mean(name, spec.points)}; {declared}")
            return False
        return True

    for jn in spec.joints:
        joint_ok(jn, f"joints.{jn}")
    def frame_problem(name, where):
        hint = did_you_mean(name, frames)
        listed = "" if hint else f"; its frames: {', '.join(f for f in model.frame_names if f != 'universe')}"
        return f"{where}: the model {model.path.name} has no frame '{name}'{hint}{listed}"

    for pn, p in spec.points.items():
        if p.frame not in frames:
            problems.append(frame_problem(p.frame, f"points.{pn}.frame"))
        elif m.frames[m.getFrameId(p.frame)].parentJoint == 0:
            problems.append(f"points.{pn}.frame: '{p.frame}' is fixed to the world (no joint of {model.path.name} "
                            f"moves it), so it cannot touch or leave the ground; expected a frame on a moving body")
    problems += duplicate_problems(spec)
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
                        touched.add(ev.touchdown)  # reported once: not again as an undeclared landing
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
                    problems += impact_actuator_problems(spec, ev, w, prev & cur)
                    touched.add(ev.touchdown)
                else:
                    if not point_ok(ev.liftoff, f"{w}.liftoff"):
                        lifted.add(ev.liftoff)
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
            for jn, val in getattr(b, kind).items():
                if joint_ok(jn, f"{section}.{kind}.{jn}"):
                    bounds = getattr(spec.joints[jn], kind) if jn in spec.joints else None
                    if bounds is not None and not bounds[0] <= val <= bounds[1]:
                        problems.append(f"{section}.{kind}.{jn}: {val:g} is outside joints.{jn}.{kind} "
                                        f"[{bounds[0]:g}, {bounds[1]:g}]; expected a value within the bounds")
    for i, c in enumerate(spec.constraints):
        if c.joint is not None and c.joint in spec.joints:
            bounds = getattr(spec.joints[c.joint], "velocity" if c.derivative else "position")
            lo, hi = (c.equals, c.equals) if c.equals is not None else (c.min, c.max)
            if bounds is not None and ((lo is not None and lo > bounds[1]) or (hi is not None and hi < bounds[0])):
                kind = "velocity" if c.derivative else "position"
                asked = (f"= {c.equals:g}" if c.equals is not None else
                         " and ".join(t for t in (c.min is not None and f">= {c.min:g}", c.max is not None and f"<= {c.max:g}") if t))
                problems.append(f"constraints[{i}]: asks {c.joint} {asked}, outside joints.{c.joint}.{kind} "
                                f"[{bounds[0]:g}, {bounds[1]:g}]; expected a value the bounds allow")

    def quantity_ok(q, where):
        if q.joint is not None:
            joint_ok(q.joint, f"{where}.joint")
        if q.frame is not None and q.frame not in frames:
            problems.append(frame_problem(q.frame, f"{where}.frame"))
        if q.at is not None:
            try:
                resolve_knot(spec, q.at)
            except ValueError as exc:
                problems.append(f"{where}.at: {exc}")

    for i, c in enumerate(spec.constraints):
        quantity_ok(c, f"constraints[{i}]")
    design = getattr(model, "design", None)
    design_names = list(design.names) if design is not None else []

    def design_ok(text, where):
        from .design import design_expression

        try:
            design_expression(text, {n: 1.0 for n in design_names})
        except (ValueError, ZeroDivisionError) as exc:
            problems.append(f"{where}: {exc}")

    for i, t in enumerate(spec.objective):
        if t.term in ("maximize", "minimize") and t.design is not None:
            design_ok(t.design, f"objective[{i}].design")
        elif t.term in ("maximize", "minimize"):
            quantity_ok(t, f"objective[{i}]")
    for i, c in enumerate(spec.design_constraints):
        design_ok(c.expr, f"design_constraints[{i}].expr")
    for name, r in spec.report.items():
        if r.phase_start is not None:
            if r.phase_start not in names:
                problems.append(f"report.{name}.phase_start: no phase '{r.phase_start}'{did_you_mean(r.phase_start, names)}; "
                                f"phases: {', '.join(names)}")
        else:
            quantity_ok(r, f"report.{name}")
    return problems


def torque_limited(js: JointSpec) -> bool:
    """True when the joint's effort is bounded (``effort`` or ``torque_speed``)."""
    return js.effort is not None or js.torque_speed is not None


def impact_actuator_problems(spec: ScheduleSpec, ev: Touchdown, where: str, stay: set[str]) -> list[str]:
    """What is wrong with a touchdown's actuator declarations (and the guard's scope)."""
    problems = []
    controlled = [n for n, js in spec.joints.items() if js.control == "acceleration"]
    for jn in ev.actuators:
        if jn not in controlled:
            problems.append(f"{where}.actuators.{jn}: '{jn}' is not a motion-controlled joint{did_you_mean(jn, controlled)}; "
                            f"expected one of: {', '.join(controlled) or '(none: no joint has control: acceleration)'}")
    if ev.law == "guard":
        if stay:
            problems.append(f"{where}.law: guard changes only v[{ev.joint}] and keeps every other velocity, so it cannot keep "
                            f"{', '.join(sorted(stay))} (staying down through the impact) at rest on the ground; "
                            f"expected law: newton here (it zeroes the staying contacts' normal velocity)")
        for jn in controlled:
            act, declared = ev.actuator(jn)
            if declared and act.law == "free":
                problems.append(f"{where}.actuators.{jn}: the guard keeps v[{jn}] (hold); found free; expected law: newton for a free actuator")
            elif torque_limited(spec.joints[jn]):
                problems.append(f"{where}.law: guard keeps v[{jn}] by an unbounded impulse, but joints.{jn} is torque-limited; "
                                f"expected law: newton with actuators: {{{jn}: free}} or {{{jn}: {{law: hold, duration: S}}}}")
        return problems
    for jn in controlled:
        act, declared = ev.actuator(jn)
        limited = torque_limited(spec.joints[jn])
        if act.law == "hold" and act.duration is None and limited:
            found = "hold with no duration" if declared else "nothing (the default is an unbounded hold)"
            problems.append(f"{where}.actuators.{jn}: joints.{jn} is torque-limited, so it cannot take an unbounded impulse at the "
                            f"impact; found {found}; expected {jn}: free or {jn}: {{law: hold, duration: S}} "
                            f"(impulse <= effort limit x S)")
        if act.law == "hold" and act.duration is not None and not limited:
            problems.append(f"{where}.actuators.{jn}.duration: a bounded hold needs an effort limit on joints.{jn} "
                            f"(effort or torque_speed); found none")
    return problems
