"""The README's commands and Python blocks run as printed, in a fresh folder (issue 28: "every command and code
block in README ... runs as printed"), with small knots where a solve is involved: ``--set knots=8`` appended
to ``solve`` and ``sweep``, ``"knots": 8`` added to the API block's overrides.  A coarse solve may be rejected
by the verification (exit 3) or fail (1): what is checked is that each command runs (no bad-input exit 2, no
internal error 70, no traceback) and writes what the README says it writes.  ``tests/test_docs.py`` parses
the commands of docs/ too; this runs the front door's."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from test_docs import _blocks, _commands

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
KNOTS = "8"


def _run(argv: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("readme")


def test_the_readmes_commands_run_as_printed(folder):
    shell = [argv for lang, _, text in _blocks(README) if lang == "bash" for argv in _commands(text)]
    assert [a[0] for a in shell][:2] == ["solve", "solve"], shell  # the three commands' solve comes first
    wrote = {"solve": ["out/solution.json"], "schedule": ["my.yaml"], "view": ["ollie.html"],
             "sweep": ["runs/heights/summary.csv"]}
    for argv in shell:
        cmd = argv + (["--set", f"knots={KNOTS}"] if argv[0] in ("solve", "sweep") else [])
        p = _run([sys.executable, "-m", "ollie_mb.cli", *cmd], folder)
        assert p.returncode in (0, 1, 3), (cmd, p.returncode, p.stderr[-2000:])
        assert "Traceback" not in p.stderr, (cmd, p.stderr[-2000:])
        out = next((argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--out"), None)
        for f in ([f"{out}/solution.json"] if argv[0] == "solve" and out else wrote.get(argv[0], [])):
            assert (folder / f).is_file(), (cmd, f, p.stderr[-2000:])


def test_the_readmes_python_blocks_run_as_printed(folder):
    blocks = [text for lang, _, text in _blocks(README) if lang == "python"]
    assert len(blocks) == 2, "the API block and the hopper"
    api, hopper = blocks
    small = api.replace('overrides={"jump_height": 0.35}', f'overrides={{"jump_height": 0.35, "knots": {KNOTS}}}')
    assert small != api, "the API block's overrides changed: update this test's small-knots edit"
    for name, code in (("api.py", small), ("hopper.py", hopper)):
        (folder / name).write_text(code)
        p = _run([sys.executable, name], folder)
        assert p.returncode == 0, (name, p.stderr[-3000:])
    assert (folder / "out" / "trajectory.csv").is_file() and (folder / "ollie.html").is_file()
    assert (folder / "trajectory.png").is_file() and (folder / "hopper.urdf").is_file()
    last = p.stdout.strip().splitlines()[-1]
    assert last.startswith("True PASS"), last  # the hopper solves and passes verify, as printed
