"""Shared pieces of the problem's dataclasses: a range, the default time-step bounds, the impulse scale, and
frozen mappings (the dataclasses are immutable, their dict fields too)."""

from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

Range = tuple[float, float]
DEFAULT_STEP = (1e-4, 0.1)  # s: a phase's time-step bounds when it declares neither step nor duration
IMPULSE_TIME = 0.1  # s: impulses are scaled (NLP) and compared (verify) in units of total weight x this time


def frozen_map(m) -> Mapping:
    """``m`` (a mapping or None) as a read-only dict."""
    return MappingProxyType(dict(m or {}))
