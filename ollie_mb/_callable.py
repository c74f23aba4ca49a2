"""A package that is also its own public function (``ollie_mb.solve``, ``ollie_mb.verify``).

``ollie_mb.solve(problem)`` and ``ollie_mb.verify(traj)`` are the public
functions of the API, and ``ollie_mb/solve/`` and ``ollie_mb/verify/`` are packages of
the same names.  Importing a submodule (``ollie_mb.verify.checks``) makes Python set
the attribute ``ollie_mb.verify`` to the package, which would hide the function; so
each package's module object calls its function: both spellings work whichever was
imported first.
"""

from __future__ import annotations

import sys
import types


class _CallableModule(types.ModuleType):
    """A module whose call is its ``__call_target__`` (named by module and attribute, imported on first call)."""

    def __call__(self, *args, **kwargs):
        return getattr(self, self.__call_target__)(*args, **kwargs)


def make_callable(module_name: str, target: str) -> None:
    """Let ``sys.modules[module_name](...)`` call its attribute ``target``."""
    mod = sys.modules[module_name]
    mod.__call_target__ = target
    mod.__class__ = _CallableModule
