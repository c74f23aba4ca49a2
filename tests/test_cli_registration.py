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


def test_schedule_list_aligns_the_names_and_describes_each():
    """Each shipped schedule on one line: its name padded to the longest, then its file's first sentence."""
    from ollie_mb.cli.schedule import describe, shipped_schedules

    p = subprocess.run([sys.executable, "-m", "ollie_mb.cli", "schedule", "--list"], capture_output=True, text=True)
    ships = shipped_schedules()
    lines = p.stdout.splitlines()[:len(ships)]
    width = max(map(len, ships))
    for (name, path), line in zip(ships.items(), lines):
        assert line[:width].rstrip() == name and line[width:width + 2] == "  "
        assert line[width + 2:] == describe(path) and describe(path)  # every shipped file opens with a comment
    # the folder: the subprocess's own (``python -m`` from the checkout imports the source tree, which may not
    # be the installed package this process imported)
    last = p.stdout.splitlines()[-1]
    assert last.startswith("(in ") and last.endswith("schedules)")


def test_describe_takes_the_opening_comments_first_sentence(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("#\n# A hop. On one leg.\n#\n# Details.\nmodel: x\n", encoding="utf-8")
    from ollie_mb.cli.schedule import describe

    assert describe(f) == "A hop."
    f.write_text("model: x\n", encoding="utf-8")
    assert describe(f) == ""


def test_each_commands_help_names_its_own_exit_codes():
    """``model`` never solves: its help does not promise solve's exit codes 1 and 3."""
    p = subprocess.run([sys.executable, "-m", "ollie_mb.cli", "model", "--help"], capture_output=True, text=True)
    epilog = " ".join(p.stdout.split("exit codes:")[1].split())
    assert p.returncode == 0 and "0 done; 2 bad input" in epilog
    assert "verification" not in epilog and " 3 " not in epilog and "1 the solver" not in epilog


def test_an_error_names_a_shipped_schedule_by_its_name(tmp_path):
    """Where the package is installed is no help in a message: the shipped schedule is ``ollie.yaml (shipped)``."""
    from ollie_mb.resources import folder

    p = subprocess.run([sys.executable, "-m", "ollie_mb.cli", "solve", "--set", "nope=1", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "ollie.yaml (shipped): --set: unknown name(s) 'nope'" in p.stderr
    assert str(folder("schedules").resolve()) not in p.stderr and not (tmp_path / "o").exists()


def test_a_shipped_schedule_is_found_by_its_bare_name(tmp_path, monkeypatch):
    """As a model's bare name is looked up among the shipped models: ``ollie_rider.yaml`` (or ``ollie_rider``)
    from any folder is the shipped file, unless a file of that name is here; an unknown name stays an error."""
    from ollie_mb.cli.schedule import shipped_schedules
    from ollie_mb.errors import ScheduleError
    from ollie_mb.schedule import load_schedule

    monkeypatch.chdir(tmp_path)
    ships = shipped_schedules()
    for name in ("ollie_rider.yaml", "ollie_rider"):
        assert load_schedule(name, {"knots_load": 4, "knots_pop": 4, "knots_rise": 4}).path == ships["ollie_rider"]
    (tmp_path / "ollie.yaml").write_text((ships["ollie"]).read_text().replace("name: ollie\n", "name: local\n"))
    assert load_schedule("ollie.yaml", {"knots": 4}).spec.name == "local"
    with pytest.raises(ScheduleError, match="nothere.yaml: schedule file not found.*ollie-mb schedule --list"):
        load_schedule("nothere.yaml")
