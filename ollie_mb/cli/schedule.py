"""``ollie-mb schedule``: print or copy a shipped schedule, to start one's own from it.

An installed package keeps its schedules inside the package; ``--show``
prints one (default: the paper's ollie) and ``--copy FILE`` writes it where
the user can edit it (and refuses to overwrite an existing file).  The copy
names its model by file name (``skateboard.urdf.xacro``), which the loader
finds among the shipped models, so it solves from any folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .common import write_file


def shipped_schedules() -> dict[str, Path]:
    """Name (file stem) -> path of each schedule shipped with ollie-mb."""
    from ..resources import folder

    return {p.stem: p for p in sorted(folder("schedules").glob("*.yaml"))}


def describe(path: Path, width: int = 100) -> str:
    """The first sentence of a schedule file's opening comment (its description), shortened to ``width``
    characters; empty when the file opens with no comment."""
    words = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        text = line.lstrip("#").strip()
        if not text:
            if words:
                break
            continue
        words.append(text)
    first = " ".join(words)
    end = first.find(". ")
    first = first if end < 0 else first[:end + 1]
    return first if len(first) <= width else first[:width - 3].rstrip() + "..."


def cmd_schedule(args) -> int:
    from ..errors import did_you_mean

    ships = shipped_schedules()
    if args.list:
        width = max(map(len, ships), default=0)
        for name, p in ships.items():
            print(f"{name:<{width}}  {describe(p)}")
        print(f"(in {next(iter(ships.values())).parent})" if ships else "(none shipped)")
        return 0
    if args.name not in ships:
        raise InputError(f"schedule: no shipped schedule '{args.name}'{did_you_mean(args.name, ships)}; "
                         f"shipped: {', '.join(ships)}")
    src = ships[args.name]
    text = src.read_text(encoding="utf-8")
    if args.copy:
        dst = Path(args.copy)
        if dst.is_dir():
            dst = dst / src.name
        if dst.exists():
            raise InputError(f"--copy {dst}: the file exists; expected a new file name (nothing is overwritten)")
        if not dst.parent.is_dir():
            raise InputError(f"--copy {dst}: the folder {dst.parent} does not exist (create it first)")
        write_file(dst, text, f"--copy {dst}: cannot write")
        print(f"wrote {dst.resolve()} (a copy of {src}); solve it with: ollie-mb solve --schedule {dst}")
        return 0
    print(text, end="" if text.endswith("\n") else "\n")
    return 0


def add_command(subparsers, argv: list[str] | None = None) -> None:
    """Register ``ollie-mb schedule`` on the CLI's subparsers."""
    s = subparsers.add_parser(
        "schedule", help="print or copy a shipped contact schedule (to start your own)",
        description="Print a contact schedule shipped with ollie-mb (default: ollie, the paper's trick used by "
                    "'ollie-mb solve'), or copy it to a file you can edit and solve with --schedule FILE.",
        epilog="exit codes: 0 done; 2 bad input (an unknown schedule name, an existing --copy file).")
    s.add_argument("name", nargs="?", default="ollie", help="the shipped schedule (default: ollie; --list names them)")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--show", action="store_true", help="print it to standard output (the default action)")
    g.add_argument("--copy", metavar="FILE", help="write it to FILE (a new file, or into a folder), e.g. my.yaml")
    g.add_argument("--list", action="store_true", help="list the shipped schedules, each with its description, and where they are")
    s.set_defaults(func=cmd_schedule)


__all__ = ["add_command", "cmd_schedule", "describe", "shipped_schedules", "argparse"]
