"""What every subcommand shares: ``--set`` pairs, number options, writable outputs, the signal
handlers (exit at once while solving, finish the files first while writing) and the error printing."""

from __future__ import annotations

import argparse
import contextlib
import functools
import math
import os
import signal
import sys
from pathlib import Path

from ..errors import InputError, OllieError


def parse_overrides(pairs: list[str] | None) -> dict:
    from ..schedule import parse_override

    out = {}
    for text in pairs or []:
        k, v = parse_override(text)
        out[k] = v
    return out


def check_writable(out: Path) -> None:
    p = out
    while not p.exists() and p != p.parent:
        p = p.parent
    if p == out and not p.is_dir():
        raise InputError(f"{out}: expected an output folder, found a file")
    if not p.is_dir():
        raise InputError(f"{out}: the output folder cannot be created: {p} is a file, not a folder")
    if not os.access(p, os.W_OK):
        raise InputError(f"{out}: the output folder cannot be written ({p} is not a writable folder)")


def check_file_writable(path: Path, option: str) -> None:
    """``path`` can be written: its folder exists and takes a new file."""
    import tempfile

    if path.is_dir():
        raise InputError(f"{option} {path}: expected a file name, found a folder")
    folder = path.parent
    if not folder.is_dir():
        raise InputError(f"{option} {path}: the folder {folder} does not exist (create it first)")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".ollie-mb-write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{option} {path}: the folder {folder} cannot be written ({exc.strerror or exc})") from None


def write_file(path: Path, text: str, failure: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`~ollie_mb.trajectory.atomic_write`); an OSError as the
    InputError ``failure: why``."""
    from ..trajectory import atomic_write

    try:
        atomic_write(path, text)
    except OSError as exc:
        raise InputError(f"{failure}: {exc.strerror or exc}") from None


@contextlib.contextmanager
def _signal_handlers(make):
    """Within: SIGTERM handled by ``make(143, "terminated")`` and Ctrl-C by ``make(130, "interrupted")``
    (Ctrl-C only where it is not ignored; nothing outside the main thread); the old handlers after."""
    saved = {}
    try:
        saved[signal.SIGTERM] = signal.signal(signal.SIGTERM, make(143, "terminated"))
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not when Ctrl-C is ignored
            saved[signal.SIGINT] = signal.signal(signal.SIGINT, make(130, "interrupted"))
    except ValueError:  # not the main thread: signals are not ours to handle
        pass
    try:
        yield
    finally:
        for sig, old in saved.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def exit_at_once_on_signals():
    """Within: SIGTERM exits 143 and Ctrl-C 130 at once, with a message.

    Inside IPOPT, CasADi catches the exception a Python signal handler raises:
    the solve goes on (or returns a garbled point), and the interruption is
    lost.  Nothing is written while the solver runs, so leaving at once loses
    nothing (the output folder holds no ``solution.json`` then).
    """
    def handler(code: int, what: str):
        def stop(signum, frame):
            try:
                sys.stdout.flush()
                print(f"\nollie-mb: {what} while solving; no new result written", file=sys.stderr, flush=True)
            finally:
                os._exit(code)
        return stop

    with _signal_handlers(handler):
        yield


@contextlib.contextmanager
def signals_after_writing():
    """Within: SIGTERM and Ctrl-C wait until the block ends, then exit 143 / 130.

    The block writes the result files (each through a temporary file and a
    rename); an exit in the middle could leave a temporary file or a folder
    without its ``solution.json``.  Writing takes about a second.
    """
    pending: list[tuple[int, str]] = []

    def defer(code: int, what: str):
        def note(signum, frame):
            if not pending:
                print(f"\nollie-mb: {what}; finishing the files first", file=sys.stderr, flush=True)
            pending.append((code, what))
        return note

    with _signal_handlers(defer):
        yield
    if pending:
        code, what = pending[0]
        print(f"ollie-mb: {what} after writing the results", file=sys.stderr, flush=True)
        raise SystemExit(code)


def finite_type(unit: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number ({unit}), found {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a finite number ({unit}), found {text!r}")
        return v
    return parse


def count_type(lo: int, hi: int, what: str):
    """An argparse type: an integer in ``[lo, hi]`` (``what`` names its unit in the message): a count large enough
    to run for ever, or a negative one, is refused before any work."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number of {what}, found {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"expected {lo} to {hi} {what}, found {v}")
        return v
    return parse


EXIT_CODES = ("exit codes: 0 success; 1 the solver (or a check) did not succeed, files still written and marked "
              "failed; 2 bad input (the message names the file, the field and the value; nothing is written) or a "
              "request the schedule refuses (its requires: list, e.g. a jump height below the kick-off height); "
              "3 (solve) IPOPT solved but the verification by simulation rejects the result, files written with "
              "success: false and the reason in 'failure' (--no-verify skips the check); 130 interrupted (Ctrl-C); "
              "143 terminated (SIGTERM); 70 an internal error (a bug: one line naming it, OLLIE_MB_TRACEBACK=1 shows the "
              "traceback)")

SIGNAL_AND_BUG_EXITS = ("130 interrupted (Ctrl-C); 143 terminated (SIGTERM); 70 an internal error (a bug: one line "
                        "naming it, OLLIE_MB_TRACEBACK=1 shows the traceback)")

EXIT_INTERNAL = 70  # sysexits.h EX_SOFTWARE: an exception no check anticipated

# units of the shipped schedule's parameters and the skateboard's xacro arguments, for --help
# (the units in --help come from the files: the schedule's figures: section and the xacro's <ollie:range unit>)


def defaults_text(argv: list[str] | None = None) -> tuple[str, str]:
    """``name=default (unit)`` lists of the shipped schedule's parameters and the model's xacro arguments, for
    ``--help``: empty when ``argv`` (the command line) asks for no help (reading the files costs a solve ~0.07 s)."""
    if not {"-h", "--help"} & set(sys.argv[1:] if argv is None else argv):
        return "", ""
    return _defaults_from_files()


@functools.lru_cache(maxsize=1)
def _defaults_from_files() -> tuple[str, str]:
    try:
        from .. import safe_yaml
        from ..model import argument_ranges, xacro_arguments
        from ..resources import default_model, default_schedule

        raw = safe_yaml.load(default_schedule().read_text(), str(default_schedule())) or {}
        params = raw.get("parameters") or {}
        args = xacro_arguments(default_model())
        units = {k: (f or {}).get("unit") for k, f in (raw.get("figures") or {}).items()}  # the schedule's words
        units.update({k: r.get("unit") for k, r in argument_ranges(default_model()).items()})  # <ollie:range unit>
    except Exception:  # the help must come up whatever the files hold
        return "", ""

    def item(k, v):
        unit = units.get(k)
        return f"{k}={v}" + (f" ({unit})" if unit else "")

    return ", ".join(item(k, v) for k, v in params.items()), ", ".join(item(k, v) for k, v in args.items())


def print_error(exc: OllieError) -> int:
    """``ollie-mb: error: ...`` on standard error, one message (no traceback); the error's exit code."""
    print(f"ollie-mb: error: {shipped_names(str(exc))}", file=sys.stderr)
    return exc.exit_code


def shipped_names(text: str) -> str:
    """``text`` with the paths of files shipped with ollie-mb (schedules, models) as ``NAME (shipped)``: where the
    package is installed says nothing to the reader (``ollie-mb schedule --copy`` gives an editable copy)."""
    import re

    from ..resources import folder

    for kind in ("schedules", "xacro", "urdf"):
        try:
            root = str(folder(kind).resolve())
        except Exception:  # noqa: BLE001 - a folder that cannot be found: the text as it is
            continue
        text = re.sub(re.escape(root + os.sep) + r"([\w.+\-]+)", r"\1 (shipped)", text)
    return text


def run(func, args) -> int:
    """Run a subcommand: its exit code, or the one of the error it raised, printed in one line (no traceback)."""
    try:
        return int(func(args) or 0)
    except OllieError as exc:
        return print_error(exc)
    except KeyboardInterrupt:
        print("ollie-mb: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `ollie-mb model --info | head`: the reader left; no traceback
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    except Exception as exc:  # noqa: BLE001 - a bug, not bad input: one line, its own exit code
        if os.environ.get("OLLIE_MB_TRACEBACK"):
            raise
        where = ""
        tb = exc.__traceback__
        while tb is not None:
            if "ollie_mb" in Path(tb.tb_frame.f_code.co_filename).parts:
                where = f" (in {Path(tb.tb_frame.f_code.co_filename).name}:{tb.tb_lineno}, {tb.tb_frame.f_code.co_name})"
            tb = tb.tb_next
        print(f"ollie-mb: internal error{where}: {type(exc).__name__}: {exc}. This is a bug in ollie-mb, not in the "
              f"input; please report it with the command line (OLLIE_MB_TRACEBACK=1 shows the traceback).",
              file=sys.stderr)
        return EXIT_INTERNAL
