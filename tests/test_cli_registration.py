"""The ``ollie-mb`` command as a package of thin subcommands, registered explicitly (``ollie_mb/cli/``)."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

import ollie_mb
from ollie_mb import cli

PACKAGE = Path(ollie_mb.__file__).parent


def _subparsers(parser):
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))


def test_each_module_registers_its_own_subcommand():
    """cli.COMMANDS lists one module per subcommand; each adds exactly its own parser, dispatching to its cmd_."""
    names = [m.__name__.rsplit(".", 1)[1] for m in cli.COMMANDS]
    assert names == ["model", "solve", "schedule", "sweep", "view", "verify", "track"]
    for module, name in zip(cli.COMMANDS, names):
        p = argparse.ArgumentParser()
        sub = p.add_subparsers(dest="command")
        module.add_command(sub)
        assert list(sub.choices) == [name]
        assert sub.choices[name].get_default("func") is getattr(module, f"cmd_{name}")
    assert list(_subparsers(cli.build_parser([])).choices) == names  # --help lists them in this order


def test_a_subcommand_that_fails_to_import_is_an_error():
    """No command disappears silently: an ImportError below a subcommand stops the CLI's import."""
    code = "import sys; sys.modules['ollie_mb.view'] = None; import ollie_mb.cli"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode != 0 and "import of ollie_mb.view halted" in p.stderr  # ModuleNotFoundError, an ImportError


def test_python_dash_m_runs_the_command():
    p = subprocess.run([sys.executable, "-m", "ollie_mb.cli", "schedule", "--list"], capture_output=True, text=True)
    assert p.returncode == 0 and "ollie" in p.stdout


def _sources(exclude: str):
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] != exclude:
            yield rel, path.read_text(encoding="utf-8")


def test_argument_handling_lives_in_the_cli_package():
    """Library modules parse no command line (the Meshcat server script, a program of its own, aside)."""
    offenders = [str(rel) for rel, text in _sources("cli") if "import argparse" in text
                 and rel != Path("view/server.py")]
    assert offenders == []


def test_the_library_does_not_import_the_cli():
    """The CLI depends on the library, never the other way (sweep used to import helpers back from cli.py)."""
    offenders = [str(rel) for rel, text in _sources("cli")
                 if any(s in text for s in ("from .cli", "from ..cli", "import ollie_mb.cli", "from ollie_mb.cli"))]
    assert offenders == []


@pytest.mark.parametrize("argv", [["solve", "--help"], ["verify", "--help"], ["track", "--help"]])
def test_subcommand_help(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 0
    assert f"usage: ollie-mb {argv[0]}" in capsys.readouterr().out
