"""Where ollie-mb's on-disk caches live, and the small verdict records kept there.

The root is ``$OLLIE_MB_CACHE`` (a directory; ``off``: no on-disk cache at all), else
``$XDG_CACHE_HOME/ollie-mb``, else ``~/.cache/ollie-mb``.  Below it: ``nlp/`` (compiled NLP
functions and their records, :mod:`ollie_mb.solve.compiled`) and ``verdicts/KIND/KEY.json``
(:func:`has_verdict`, :func:`record_verdict`): a check that passed once for an input whose key
covers everything the check depends on, so that a later run can skip it (only passes are
recorded; a failing input is checked, and reported, every time).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def cache_root() -> Path | None:
    """The cache directory (``$OLLIE_MB_CACHE``, ``$XDG_CACHE_HOME/ollie-mb``, ``~/.cache/ollie-mb``); None when ``off``."""
    env = os.environ.get("OLLIE_MB_CACHE", "").strip()
    if env:
        return None if env.lower() == "off" else Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    return (Path(xdg) if xdg else Path.home() / ".cache") / "ollie-mb"


def _verdict_path(kind: str, key: str) -> Path | None:
    root = cache_root()
    return None if root is None else root / "verdicts" / kind / f"{key}.json"


def has_verdict(kind: str, key: str) -> bool:
    """Whether a pass of check ``kind`` for input ``key`` (a hex digest) is on record."""
    path = _verdict_path(kind, key)
    return path is not None and path.is_file()


def record_verdict(kind: str, key: str, note: dict) -> None:
    """Record a pass of check ``kind`` for ``key`` (``note``: what was checked, for a reader); written to a
    temporary file and renamed.  A cache that cannot be written is left alone: the check runs again next time."""
    path = _verdict_path(kind, key)
    if path is None:
        return
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{key[:16]}.", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(note, f)
        os.replace(tmp, path)
    except OSError:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def clear_verdicts() -> int:
    """Remove every verdict on record (``ollie-mb cache clear``); returns how many files went."""
    root = cache_root()
    n = 0
    if root is None or not (root / "verdicts").is_dir():
        return 0
    for path in (root / "verdicts").glob("*/*.json"):
        try:
            path.unlink()
            n += 1
        except OSError:
            pass
    return n
