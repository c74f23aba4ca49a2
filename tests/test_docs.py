"""The README, docs/*.md and experiments/speed.md say only what the code accepts: cheap checks, no solves.

- every ``ollie-mb COMMAND ...`` line of a fenced ``bash``/``sh``/``console`` block names a registered
  command and only options its argparse parser accepts (parsed by the real parser of
  :func:`ollie_mb.cli.build_parser`, never run);
- every fenced ``python`` block compiles;
- every relative link ``[text](path)`` points at a file that exists (and, into a Markdown file, at one of
  its headings when it names an anchor).
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "experiments" / "speed.md",
        ROOT / "experiments" / "README.md", *sorted((ROOT / "experiments" / "studies").glob("*.md")),
        *sorted((ROOT / "experiments").glob("*/README.md"))]
SHELL = {"bash", "sh", "shell", "console"}

_FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>```+|~~~+)[ \t]*(?P<lang>[\w+-]*)[^\n]*$")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\((?P<target><[^>]+>|[^)\s]+)(?:\s+\"[^\"]*\")?\)")
_INLINE_CODE = re.compile(r"`[^`\n]*`")


def _blocks(path: Path) -> list[tuple[str, int, str]]:
    """``(language, first line number, text)`` of every fenced block of ``path``."""
    out, lines = [], path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, lang, start, body = m["fence"], m["lang"].lower(), i + 1, []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence):
            body.append(lines[i])
            i += 1
        out.append((lang, start + 1, "\n".join(body) + "\n"))
        i += 1
    return out


def _prose(path: Path) -> str:
    """The text of ``path`` outside fenced blocks and inline code (where links live)."""
    keep, lines, fence = [], path.read_text(encoding="utf-8").splitlines(), None
    for line in lines:
        m = _FENCE.match(line)
        if fence is None and m:
            fence = m["fence"]
            keep.append("")
            continue
        if fence is not None:
            if line.strip().startswith(fence):
                fence = None
            keep.append("")
            continue
        keep.append(_INLINE_CODE.sub("", line))
    return "\n".join(keep)


def _commands(text: str) -> list[list[str]]:
    """The ``ollie-mb`` command lines of a shell block, as argument lists (continuations joined, comments and a
    ``$ `` prompt dropped, ``&&``/``;``/``|`` chains split)."""
    out = []
    for line in text.replace("\\\n", " ").splitlines():
        line = line.strip().removeprefix("$ ")
        lex = shlex.shlex(line, posix=True, punctuation_chars=";&|")
        lex.whitespace_split = True
        try:
            tokens = list(lex)
        except ValueError as exc:
            raise AssertionError(f"cannot split the shell line {line!r}: {exc}") from None
        words: list[str] = []
        for tok in tokens + [";"]:
            if tok and set(tok) <= set(";&|"):
                if words and words[0] == "ollie-mb":
                    out.append(words[1:])
                words = []
            else:
                words.append(tok)
    return out


def _cases(kind: str):
    cases = []
    for path in DOCS:
        for lang, line, text in _blocks(path):
            name = f"{path.relative_to(ROOT)}:{line}"
            if kind == "python" and lang in ("python", "py"):
                cases.append(pytest.param(text, id=name))
            elif kind == "shell" and lang in SHELL:
                for argv in _commands(text):
                    cases.append(pytest.param(argv, id=f"{name}: ollie-mb {' '.join(argv)}"[:150]))
    return cases


def _parse(argv: list[str]) -> tuple[int | None, str]:
    """Parse ``argv`` with the real ``ollie-mb`` parser (built for this command line, as :func:`main` builds it:
    a ``--schedule`` file's declared options included): ``(exit code or None, what argparse printed)``."""
    from ollie_mb.cli import build_parser

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            build_parser(argv).parse_args(argv)
        except SystemExit as exc:  # argparse's error (2) or --help (0)
            return int(exc.code or 0), err.getvalue()
    return None, err.getvalue()


def test_the_docs_are_found():
    names = {p.name for p in DOCS}
    assert "README.md" in names and {"commands.md", "schedule.md", "solver.md", "files.md",
                                     "architecture.md"} <= names, names
    assert _cases("shell") and _cases("python")


def _subparsers(argv: list[str]) -> dict:
    """The ``ollie-mb`` parser's commands (name -> its parser), as registered in :data:`ollie_mb.cli.COMMANDS`."""
    import argparse

    from ollie_mb.cli import build_parser

    parser = build_parser(argv)
    return next(a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction))


@pytest.mark.parametrize("argv", _cases("shell"))
def test_a_documented_command_line_parses(argv, monkeypatch):
    monkeypatch.chdir(ROOT)  # the docs' relative paths (--schedule experiments/...) are the repository's
    commands = _subparsers(argv)
    if argv and not argv[0].startswith("-"):
        assert argv[0] in commands, f"ollie-mb {argv[0]}: not a command; the commands: {sorted(commands)}"
    if "..." in argv:  # an elided line: its options must exist, the rest is left out on purpose
        known = set(commands[argv[0]]._option_string_actions)
        unknown = [a.split("=", 1)[0] for a in argv[1:] if a.startswith("--") and a.split("=", 1)[0] not in known]
        assert not unknown, f"ollie-mb {argv[0]} has no option {unknown}"
        return
    code, said = _parse(argv)
    assert code in (None, 0), f"ollie-mb {' '.join(argv)}: argparse refuses it (exit {code}): {said.strip()}"


@pytest.mark.parametrize("src", _cases("python"))
def test_a_documented_python_block_compiles(src, request):
    compile(src, request.node.callspec.id, "exec")


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = _INLINE_CODE.sub(lambda m: m.group(0)[1:-1], heading.strip().lower())
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link's text
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in _prose_with_code(path).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = _slug(m.group(1))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _prose_with_code(path: Path) -> str:
    """``path`` without its fenced blocks (headings keep their inline code)."""
    keep, fence = [], None
    for line in path.read_text(encoding="utf-8").splitlines():
        m = _FENCE.match(line)
        if fence is None and m:
            fence = m["fence"]
            continue
        if fence is not None:
            if line.strip().startswith(fence):
                fence = None
            continue
        keep.append(line)
    return "\n".join(keep)


def _links():
    cases = []
    for path in DOCS:
        for m in _LINK.finditer(_prose(path)):
            target = m["target"].strip("<>")
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto:
                continue
            cases.append(pytest.param(path, target, id=f"{path.relative_to(ROOT)} -> {target}"))
    return cases


@pytest.mark.parametrize("path, target", _links())
def test_a_relative_link_points_at_a_file(path, target):
    file, _, anchor = target.partition("#")
    dest = (path.parent / file).resolve() if file else path
    assert dest.exists(), f"{path.relative_to(ROOT)}: the link {target!r} points at {dest}, which does not exist"
    if anchor and dest.suffix == ".md":
        assert anchor in _anchors(dest), (f"{path.relative_to(ROOT)}: the link {target!r}: {dest.name} has no heading "
                                          f"with the anchor #{anchor}")


def test_the_readme_is_a_front_door():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    # CI (.ci/run) runs exactly these commands of the README
    for command in ("python3 -m venv .venv && . .venv/bin/activate && pip install '.[test]'", "ollie-mb solve", "pytest"):
        assert any(line.split("#")[0].strip() == command for line in text.splitlines()), command
