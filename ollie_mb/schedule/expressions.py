"""Values of a schedule: ``${...}`` expressions of its parameters and the model's arguments, and ``--set`` overrides."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from ..errors import InputError, ScheduleError, did_you_mean
from ..finite import non_finite
from .messages import field_path, shorten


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

    from ..safe_yaml import check_int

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
        raise ScheduleError(f"{path}: {where}: expected a finite number; found {shorten(value)} (written '${{{expr}}}')")
    try:
        check_int(value, f"{path}: {where}")
    except InputError as exc:
        raise ScheduleError(f"{exc} (written '${{{expr[:60]}}}')") from None
    return value


def substitute_names(node, names: dict, loc: tuple, path: Path):
    if isinstance(node, dict):
        return {k: substitute_names(v, names, loc + (k,), path) for k, v in node.items()}
    if isinstance(node, list):
        return [substitute_names(v, names, loc + (i,), path) for i, v in enumerate(node)]
    if isinstance(node, str):
        s = node.strip()
        if s.startswith("${") and s.endswith("}"):
            return _evaluate(s[2:-1], names, field_path(loc), path)
    return node


def parse_override(text: str) -> tuple[str, Any]:
    """``"NAME=VALUE"`` -> ``(NAME, VALUE)``; VALUE is read as YAML (a number, a word, a list)."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ScheduleError(f"--set {text!r}: expected NAME=VALUE, e.g. --set jump_height=0.4")
    if not raw.strip():
        raise ScheduleError(f"--set {text!r}: expected a value after '{name}=', found nothing")
    from ..safe_yaml import YAMLInputError, check_int, load

    try:
        value = load(raw, f"--set {name}")
    except YAMLInputError as exc:
        raise ScheduleError(str(exc).replace(": line 1:", ":")) from None
    except yaml.YAMLError:
        value = raw
    check_int(value, f"--set {name}")
    if non_finite(value):
        raise ScheduleError(f"--set {name}: expected a finite number; found {raw.strip()!r}")
    return name, value
