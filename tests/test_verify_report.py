"""The typed verification report (``ollie_mb.verify.VerifyReport``): its JSON form, its text, its mapping view."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ollie_mb.verify import VerifyReport, format_report, verify_trajectory

# the keys of verify.json (``ollie-mb verify --json``, and solution.json's "verify"), in their order:
# the dict verify returned before the report was typed, which other programs read
VERIFY_JSON_KEYS = ["ok", "verdict", "summary", "problems", "rule", "weight_N", "tolerances", "phases", "impacts",
                    "transitions", "constraints", "report"]


@pytest.fixture(scope="module")
def report(coarse_ollie):
    sch, traj = coarse_ollie
    return verify_trajectory(traj, sch)


def test_report_is_typed_and_its_json_keeps_the_format(report):
    assert isinstance(report, VerifyReport)
    d = report.to_json()
    assert list(d) == VERIFY_JSON_KEYS
    assert isinstance(report.ok, bool) and report.ok == (not report.problems)
    assert report.verdict.startswith("PASS" if report.ok else "FAIL")
    assert [p["name"] for p in report.phases] == ["both_down", "back_only", "flight", "front_only", "both_down_end"]


def test_json_round_trip(report):
    text = json.dumps(report.to_json())
    back = VerifyReport.from_json(json.loads(text))
    assert back == report
    assert json.dumps(back.to_json()) == text
    with pytest.raises(ValueError, match="unknown keys"):
        VerifyReport.from_json({**report.to_json(), "extra": 1})


def test_format_is_the_printed_text(report):
    text = report.format("TITLE")
    assert text == format_report(report.to_json(), "TITLE")
    lines = text.splitlines()
    assert lines[0] == "TITLE" and lines[-1] == f"verdict: {report.verdict}"
    for p in report.phases:
        assert p["name"] in text
    for problem in report.problems:
        assert f"  - {problem}" in lines


def test_mapping_view_reads_the_fields(report):
    assert report["verdict"] is report.verdict and report["ok"] is report.ok
    assert "phases" in report and "no_such_key" not in report
    assert list(report) == VERIFY_JSON_KEYS and len(report) == len(VERIFY_JSON_KEYS)
    assert report.get("impacts") == report.impacts
    with pytest.raises(KeyError):
        report["no_such_key"]  # noqa: B018


def test_cli_json_is_the_report(coarse_ollie, tmp_path, capsys):
    """``ollie-mb verify DIR --json FILE`` writes ``to_json()`` of the report the library returns."""
    from ollie_mb.cli import main
    from ollie_mb.trajectory import Trajectory
    sch, traj = coarse_ollie
    folder = traj.write(tmp_path / "run")
    rc = main(["verify", str(folder), "--json", str(tmp_path / "v.json")])
    out = capsys.readouterr().out
    rep = verify_trajectory(Trajectory.read(folder), Trajectory.read(folder).load_schedule())
    assert rc == (0 if rep.ok else 1)
    assert json.loads((tmp_path / "v.json").read_text()) == json.loads(json.dumps(rep.to_json()))
    assert out.rstrip().endswith(f"verdict: {rep.verdict}")


@pytest.mark.parametrize("first", ["ollie_mb.verify.checks", "ollie_mb.solve.coarse", "ollie_mb"])
def test_public_functions_survive_their_packages(first):
    """``ollie_mb.verify`` and ``ollie_mb.solve`` are callable whichever of package and function is met first."""
    code = (f"import importlib, ollie_mb as om; importlib.import_module({first!r}); "
            "import ollie_mb.verify.report, ollie_mb.solve.guess; "
            "print(callable(om.verify), callable(om.solve), om.Solver.__module__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "True", "ollie_mb.solve.solver"]
