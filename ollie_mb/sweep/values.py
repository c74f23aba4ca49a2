"""The values of a swept parameter: ``--values`` specs, and how values are written in folder names and tables."""

from __future__ import annotations

from decimal import Decimal, InvalidOperation

from ..errors import InputError


def parse_values(spec: str) -> list:
    """The values of ``SPEC``: ``start:stop:step`` (stop included within rounding) or a comma list.

    A range of integers gives integers; otherwise the values are computed in
    decimal arithmetic (``0.15:0.55:0.05`` gives exactly 0.15, 0.2, ..., 0.55).
    A comma list's items are read as YAML (numbers, or words such as
    ``newton,guard``).  Raises :class:`InputError` for a bad SPEC.
    """
    import yaml

    from ..finite import non_finite

    text = str(spec).strip()
    if not text:
        raise InputError("--values: expected start:stop:step or a comma list, found nothing")
    if ":" in text:
        parts = [p.strip() for p in text.split(":")]
        if len(parts) != 3 or not all(parts):
            raise InputError(f"--values {spec!r}: expected start:stop:step (three numbers), e.g. 0.25:0.55:0.05")
        try:
            start, stop, step = (Decimal(p) for p in parts)
        except InvalidOperation:
            raise InputError(f"--values {spec!r}: expected three numbers start:stop:step, e.g. 0.25:0.55:0.05") from None
        if not all(d.is_finite() for d in (start, stop, step)):
            raise InputError(f"--values {spec!r}: expected finite numbers")
        if any(d != 0 and not -30 <= d.adjusted() <= 15 for d in (start, stop, step)):
            raise InputError(f"--values {spec!r}: expected numbers of magnitude between 1e-30 and 1e15")
        if step == 0:
            raise InputError(f"--values {spec!r}: the step is 0; expected a non-zero step")
        if (stop - start) * step < 0:
            raise InputError(f"--values {spec!r}: a step of {step} never goes from {start} to {stop}; "
                             f"expected a step of the sign of stop - start")
        span = (stop - start) / step
        if span > 10000:  # before int(): a span of 1e999999999 would take forever to convert
            raise InputError(f"--values {spec!r}: more than 10000 values; expected at most 10000")
        n = int(span + Decimal("1e-9"))  # stop included within rounding
        if n + 1 > 10000:
            raise InputError(f"--values {spec!r}: {n + 1} values; expected at most 10000")
        integral = all(_is_int_literal(p) for p in parts)
        vals = [start + i * step for i in range(n + 1)]
        return [int(v) if integral else float(v) for v in vals]
    out = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            raise InputError(f"--values {spec!r}: an empty item in the comma list")
        try:
            v = yaml.safe_load(item)
        except yaml.YAMLError:
            v = item
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            v = item
        if non_finite(v) or non_finite(item):
            raise InputError(f"--values {spec!r}: {item!r} is not a finite number")
        out.append(v)
    return out


def _is_int_literal(text: str) -> bool:
    t = text.lstrip("+-")
    return t.isdigit()


def format_value(v) -> str:
    """A value as written in folder names and tables: ``0.35``, ``65``, ``1e-05``, ``guard``."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.12g}"
    return str(v)


def folder_name(param: str, value) -> str:
    """``NAME=VALUE`` (characters that cannot be in a file name replaced by ``_``)."""
    text = f"{param}={format_value(value)}"
    return "".join("_" if c in '/\\\0' else c for c in text)


def is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def point_name(point: dict) -> str:
    """The folder name of a grid point: ``NAME=VALUE`` for one parameter, ``L=0.4,w=0.12`` for several."""
    return ",".join(folder_name(k, v) for k, v in point.items())


def joint_unit(model, joint: str) -> str:
    """``m`` or ``rad`` by the joint's type (``""`` for a name the model does not have)."""
    from ..model import POSITION_UNIT

    return POSITION_UNIT[model.joint_kind(joint)] if joint in model.joint_names else ""
