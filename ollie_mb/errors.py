"""Errors the user can act on.

Every error that reaches the command line is an :class:`OllieError`: the CLI
prints its message (no traceback) and exits with its ``exit_code``.  Messages
name the file, the field path and the offending value, so that the user can fix
the input without reading the code.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class OllieError(Exception):
    """Base class of the errors the CLI reports without a traceback."""

    exit_code = 2


class InputError(OllieError):
    """Bad input: a file, a field or a value that cannot be used (exit code 2).

    ``problems`` holds one line per problem when a file has several.
    """

    def __init__(self, message: str, problems: Iterable[str] = ()):
        self.problems = list(problems)
        text = message
        if self.problems:
            text += "\n" + "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(text)


class ModelError(InputError):
    """A model file that does not parse, or lacks a frame or joint asked for."""


class ScheduleError(InputError):
    """A contact-schedule file that does not validate."""


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """A ``" (did you mean 'x'?)"`` suffix when ``name`` is close to a choice, else ``""``."""
    close = difflib.get_close_matches(str(name), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
