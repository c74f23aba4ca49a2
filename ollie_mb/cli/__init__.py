"""The ``ollie-mb`` command: a thin shell over the library.

One module per subcommand, each with ``add_command(subparsers)`` (its options) and
its ``cmd_*`` function (parse, call the library, print), registered in
:data:`COMMANDS`: ``model``, ``solve``, ``schedule``, ``sweep``, ``view``, ``verify``,
``track``; what they share (``--set`` pairs, writable outputs, the signal
handlers, the one-line error printing) is in :mod:`.common`.

Exit codes: 0 success; 1 the solver (or a check) did not succeed — files are
still written, marked as failed; 2 bad input (the message names the file, the
field and the value; no traceback; nothing written); 3 (``solve``) IPOPT solved
but the verification (re-simulation) rejects the result — files written with
``success: false``, ``solver_success: true`` and the reason in ``failure``;
130 interrupted (Ctrl-C); 143 terminated (SIGTERM); 70 an internal error — an
exception no check anticipated, a bug: one line naming the exception and where it
was raised, no traceback (``OLLIE_MB_TRACEBACK=1`` re-raises it).

An interrupted ``solve`` never leaves a folder that looks complete: before
solving, ``solve`` removes the result files an earlier run left in ``--out``
(``solution.json`` first) — only after everything that can be checked (the
schedule, the model, IPOPT's options, the NLP's construction) passed — and
:meth:`Trajectory.write` writes ``solution.json`` last; a signal during the
writing waits until the files are complete.  So a folder holding ``solution.json`` holds one run's complete result,
and a folder without it is incomplete.  (Chosen over writing a temporary folder
and renaming it at the end, which would replace a folder the user may keep
other files in.)  While the solver runs (inside IPOPT, where CasADi would
swallow the exception a signal raises), SIGINT and SIGTERM end the process at
once: nothing is being written then.
"""

from __future__ import annotations

import argparse
import signal
import sys

from .clock import STARTED  # noqa: F401 - first: the command's start, before the imports below

from . import model, schedule, solve, sweep, track, verify, view
from ..errors import OllieError
from .common import EXIT_CODES, print_error, run

# Every subcommand, registered explicitly, in the order of --help: a module that fails to import is an error,
# not a missing command.  Each module's add_command(subparsers) adds its parser and sets func.
COMMANDS = (model, solve, schedule, sweep, view, verify, track)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``ollie-mb`` parser; ``argv`` (default: ``sys.argv[1:]``) names the schedule whose declared options
    (``aliases:``, e.g. ``solve --height``) the subcommands add."""
    p = argparse.ArgumentParser(
        prog="ollie-mb",
        description="Optimal hybrid trajectories through planned contact sequences, from a URDF model and a "
                    "contact-schedule file. Units are SI (m, s, kg, rad, N). 'ollie-mb COMMAND --help' lists a "
                    "command's options with their units and defaults.",
        epilog=EXIT_CODES + ".",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_command(sub, argv)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    except ValueError:  # not the main thread (an embedding program's signals are its own)
        pass
    try:
        parser = build_parser(argv)
    except OllieError as exc:  # a schedule's declared option that cannot be added (aliases:)
        return print_error(exc)
    args, extra = parser.parse_known_args(argv)
    if extra:
        # an option the schedule would declare, but the schedule cannot be read: its own error first
        if getattr(args, "command", None) == "solve" and getattr(args, "aliases", None) is None:
            code = run(_load_only, args)
            if code:
                return code
        hint = ""
        if getattr(args, "command", None) == "solve":
            declared = ", ".join("--" + d[len("alias_"):].replace("_", "-") for d in (getattr(args, "aliases", None) or {})) or "none"
            hint = f" (the schedule's own options, its aliases: section: {declared})"
        parser.error(f"unrecognized arguments: {' '.join(extra)}{hint}")
    return run(args.func, args)


def _load_only(args) -> int:
    from ..schedule import load_schedule

    load_schedule(args.schedule)
    return 0


if __name__ == "__main__":
    sys.exit(main())
