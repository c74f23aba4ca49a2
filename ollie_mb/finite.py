"""Whether a value as a user wrote it (a number, or text) stands for a number that is not finite."""

from __future__ import annotations

import math


def non_finite(value) -> bool:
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
