"""Pydantic's errors in words: the field path, what was expected, what was found (and how it was written)."""

from __future__ import annotations

import inspect
import math
import re
import types
import typing
from typing import Annotated, Literal, Union

from pydantic import BaseModel, Tag, ValidationError

from ..errors import did_you_mean
from . import spec as _spec
from .spec import ScheduleSpec


def field_path(loc) -> str:
    """``("phases", 2, "contacts", 0)`` -> ``"phases[2].contacts[0]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def shorten(value, limit: int = 80) -> str:
    """A value as the user wrote it (YAML-ish), cut to ``limit`` characters."""
    if isinstance(value, dict):
        text = "{" + ", ".join(f"{k}: {shorten(v, limit)}" for k, v in value.items()) + "}"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(shorten(v, limit) for v in value) + "]"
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
            t = vars(_spec).get(t if isinstance(t, str) else t.__forward_arg__)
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
    for b in branches:  # a discriminated union: each branch carries its Tag
        if typing.get_origin(b) is Annotated and any(isinstance(m, Tag) and m.tag == tag for m in b.__metadata__):
            return b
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


def validation_problems(exc: ValidationError, body: dict, written: dict, overrides: dict) -> list[str]:
    """One line per problem: the field path, what was expected, what was found (and how it was written)."""
    errors = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        tags, at = _walk(loc)
        errors.append({**err, "loc": loc, "tags": list(tags), "alltags": tags, "at": at})
    errors, synthetic = _resolve_unions(errors, body)
    for e in errors:
        e["clean"] = _clean(e["loc"], e["alltags"])
    extras = {}
    for e in errors:
        if e["type"] == "extra_forbidden":
            extras.setdefault(e["clean"][:-1], []).append(e)
    problems = [_problem(e, body, written, overrides, extras) for e in errors + synthetic]
    return [f"{where}: {text}" for where, text in (x for x in problems if x is not None)]


def _resolve_unions(errors: list[dict], body: dict) -> tuple[list[dict], list[dict]]:
    """The branch of each union the value was meant to be.  The unions of models (an event, an impact
    actuator, a knot reference) are discriminated by the value's shape (spec.py): their errors carry one
    branch's tag.  A plain union of scalars (a number or a word) has errors from every branch: the one branch
    whose errors are about the value's content (a number that is not finite) is kept; when none or several
    are, one synthetic error names every branch.  Returns the kept errors and the synthetic ones."""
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
            best = next(iter(fits.values())) if len(fits) == 1 else None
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
    return errors, synthetic


def _problem(e: dict, body: dict, written: dict, overrides: dict, extras: dict) -> tuple[str, str] | None:
    """``(field path, what was expected and found)`` of one error; None for a missing field reported as the
    misspelt one beside it."""
    clean = e["clean"]
    t = e["at"][-1]
    parent = e["at"][-2] if len(e["at"]) > 1 else None
    value = _lookup(body, clean)
    if e["type"] == "extra_forbidden":
        key = clean[-1]
        fields = list(parent.model_fields) if _is_model(parent) else []
        what = f"unknown field '{key}'{did_you_mean(str(key), fields)}"
        if fields:
            what += f"; expected one of: {', '.join(fields)}"
        return field_path(clean), what
    if e["type"] == "missing" and typing.get_origin(parent) is tuple:  # [lo] for [lo, hi]
        return field_path(clean[:-1]), f"expected a pair [lower, upper]; found {shorten(_lookup(body, clean[:-1]))}"
    if e["type"] == "missing":
        if any(did_you_mean(str(x["clean"][-1]), [clean[-1]]) for x in extras.get(clean[:-1], [])):
            return None  # reported as the misspelt field
        return field_path(clean), "required field is missing"
    if e["type"] == "union":
        text = f"expected {_describe_type(e['union'])}; found {shorten(e['input'])}"
    elif e["type"] in ("union_tag_not_found", "union_tag_invalid"):  # a discriminated union: no branch fits
        text = f"expected {_describe_type(t)}; found {shorten(value if value is not _MISSING else e.get('input'))}"
    elif e["type"] in ("value_error", "assertion_error"):
        msg = str((e.get("ctx") or {}).get("error") or e["msg"])
        text = f"{msg}; found {shorten(value if value is not _MISSING else e.get('input'))}"
    elif clean and clean[-1] == "[key]":
        clean = clean[:-1]
        text = f"expected names (text) as keys; found {shorten(e.get('input'))}"
    else:
        found = value if value is not _MISSING else e.get("input")
        text = f"expected {_expected(e, t)}; found {shorten(found)}"
    return field_path(clean), text + _written_as(written, body, clean, overrides)


def _clean(loc, tags) -> tuple:
    return tuple(p for i, p in enumerate(loc) if i not in tags)


def _clean_loc(loc) -> tuple:
    """Drop pydantic's union-branch tags from an error location."""
    return _clean(loc, _walk(tuple(loc))[0])


def _written_as(written: dict, body: dict, loc: tuple, overrides: dict) -> str:
    """`` (written '${knots}', --set knots=1)`` when the value came from an expression."""
    raw = _lookup(written, loc)
    if raw is _MISSING or shorten(raw) == shorten(_lookup(body, loc)):
        return ""
    text = f" (written {shorten(raw)}"
    used = set(re.findall(r"[A-Za-z_]\w*", str(raw)))
    sets = [f"--set {k}={shorten(v)}" for k, v in overrides.items() if k in used]
    return text + (", " + ", ".join(sets) if sets else "") + ")"
