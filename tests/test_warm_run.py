"""What a warm ``ollie-mb solve`` skips or moves off its critical path, and that nothing changes for it:
recorded URDF verdicts, stored default guesses, one parse per schedule text, the verification in a
prepared child, the prepared children's pipes.  Speed itself: experiments/benchmark_cache.py."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("OLLIE_MB_CACHE", str(folder))
    return folder


def _count_validations(monkeypatch):
    import ollie_mb.model as M

    calls = []
    real = M._validate_urdf
    monkeypatch.setattr(M, "_validate_urdf", lambda text, source: (calls.append(source), real(text, source))[1])
    return calls


def test_a_urdf_that_validated_is_not_validated_again_unless_it_changed(cache_dir, monkeypatch, tmp_path):
    from ollie_mb.model import load_model
    from ollie_mb.resources import default_model

    calls = _count_validations(monkeypatch)
    urdf = tmp_path / "board.urdf"
    urdf.write_text(load_model(default_model()).urdf)  # the xacro's output, as a plain URDF
    assert len(calls) == 1 and len(list((cache_dir / "verdicts" / "urdf").glob("*.json"))) == 1
    load_model(urdf)
    load_model(default_model())
    assert len(calls) == 1  # the same text: its verdict is on record
    urdf.write_text(urdf.read_text().replace("<robot", "<!-- edited -->\n<robot", 1))
    load_model(urdf)
    assert len(calls) == 2  # an edit is a new text: validated again
    load_model(urdf)
    assert len(calls) == 2


def test_an_invalid_urdf_is_reported_every_time_and_never_recorded(cache_dir, monkeypatch, tmp_path):
    from ollie_mb.errors import ModelError
    from ollie_mb.model import load_model
    from ollie_mb.resources import default_model

    calls = _count_validations(monkeypatch)
    text = load_model(default_model()).urdf
    bad = tmp_path / "bad.urdf"
    bad.write_text(text.replace('<mass value="', '<mass value="-', 1))
    for _ in range(2):
        with pytest.raises(ModelError, match="mass"):
            load_model(bad)
    assert len(calls) == 3  # the default model once, the bad one each time
    assert len(list((cache_dir / "verdicts" / "urdf").glob("*.json"))) == 1


def test_without_the_cache_every_load_validates(monkeypatch):
    from ollie_mb.model import load_model
    from ollie_mb.resources import default_model

    monkeypatch.setenv("OLLIE_MB_CACHE", "off")
    calls = _count_validations(monkeypatch)
    load_model(default_model())
    load_model(default_model())
    assert len(calls) == 2


def test_a_yaml_text_is_parsed_once_and_each_caller_gets_its_own_copy():
    from ollie_mb import safe_yaml

    text = "a: [1, 2]\nb: {c: 3}\n"
    first = safe_yaml.load(text, "x.yaml")
    first["a"].append(99)
    first["b"]["c"] = 0
    again = safe_yaml.load(text, "x.yaml")
    assert again == {"a": [1, 2], "b": {"c": 3}}
    with pytest.raises(safe_yaml.YAMLInputError):
        safe_yaml.load("n: " + "9" * 30, "big.yaml")
    with pytest.raises(safe_yaml.YAMLInputError):  # an error is not remembered as a value
        safe_yaml.load("n: " + "9" * 30, "big.yaml")


def _coarse_nlp(cache):
    from ollie_mb.problem import as_problem
    from ollie_mb.schedule import load_schedule
    from ollie_mb.transcription.formulation import build_nlp

    sch = load_schedule(None, {"knots": 8}).with_solver(cache=cache)
    return build_nlp(as_problem(sch))


def test_the_default_guess_is_stored_and_read_back_exactly(cache_dir, monkeypatch):
    import ollie_mb.solve.guess as G

    nlp = _coarse_nlp("compiled")
    built = []
    real = G.initial_guess
    monkeypatch.setattr(G, "initial_guess", lambda n: (built.append(1), real(n))[1])
    x0 = G.default_guess(nlp)
    assert built == [1] and len(list((cache_dir / "nlp").glob("*.guess.npy"))) == 1
    x1 = G.default_guess(nlp)
    assert built == [1] and np.array_equal(x0, x1)
    assert np.array_equal(x0, real(nlp))  # what is stored is what the guess builds


def test_a_bad_stored_guess_is_rebuilt_and_other_caches_store_none(cache_dir):
    import ollie_mb.solve.guess as G

    nlp = _coarse_nlp("compiled")
    x0 = G.default_guess(nlp)
    (path,) = (cache_dir / "nlp").glob("*.guess.npy")
    np.save(path, np.zeros(3))  # another size
    with pytest.warns(RuntimeWarning, match="initial guess"):
        x1 = G.default_guess(nlp)
    assert np.array_equal(x0, x1)
    other = _coarse_nlp("memory")
    for f in (cache_dir / "nlp").glob("*.guess.npy"):
        f.unlink()
    G.default_guess(other)
    assert not list((cache_dir / "nlp").glob("*.guess.npy"))


def _value(x):
    return x


def test_a_prepared_child_is_not_held_up_by_a_sibling_prepared_after_it():
    """Two prepared children: the first's job comes back while the second still waits for its own (the
    second must not hold the first's job pipe open)."""
    from ollie_mb.cli.background import prepare

    if not hasattr(os, "fork"):
        pytest.skip("no fork here")
    first = prepare("json")
    second = prepare("json")
    try:
        out = {}
        t = threading.Thread(target=lambda: out.setdefault("v", first.submit(_value, 42).wait()), daemon=True)
        t.start()
        t.join(20)
        assert out.get("v") == 42, "the first child's job did not come back while its sibling waited"
    finally:
        second.close()


def test_verification_in_the_prepared_child_is_the_in_process_one(coarse_ollie):
    from ollie_mb.cli.background import prepare
    from ollie_mb.cli.solve import _verify
    from ollie_mb.trajectory import _jsonable
    from ollie_mb.verify import verify_trajectory

    if not hasattr(os, "fork"):
        pytest.skip("no fork here")
    sch, traj = coarse_ollie
    here = _jsonable(verify_trajectory(traj).to_json())
    child = prepare("ollie_mb.cli.solve", "_verifier_ready", context=sch)
    there = _verify(traj, child)
    assert there == here  # the same record (on this coarse grid a FAIL, with the same figures)
    gone = prepare("ollie_mb.cli.solve", "_verifier_ready", context=sch)
    os.kill(gone.pid, 9)
    os.waitpid(gone.pid, 0)
    assert _jsonable(_verify(traj, gone)) == here  # a dead child: verified here instead


@pytest.mark.parametrize("argv", [["--set", "knots=10"], ["--set", "knots=10", "--rule", "euler"],
                                  ["--schedule", "experiments/schedules/ollie_codesign.yaml", "--set", "knots=8"]])
def test_solve_writes_the_same_verification_with_and_without_the_verifier_child(tmp_path, monkeypatch, capsys, argv):
    """``ollie-mb solve`` verifies in a prepared child; with ``OLLIE_MB_NO_FORK`` (no children) in this process:
    the same record in ``solution.json`` (another rule, a design schedule: the child rebuilds the same problem)."""
    import json
    from pathlib import Path

    from conftest import run_cli

    root = Path(__file__).resolve().parents[1]
    argv = [str(root / a) if a.endswith(".yaml") else a for a in argv]
    got = {}
    for fork in (True, False):
        if not fork:
            monkeypatch.setenv("OLLIE_MB_NO_FORK", "1")
        out = tmp_path / ("fork" if fork else "inline")
        code, _, err = run_cli(capsys, "solve", *argv, "--out", str(out), "--no-plot")
        assert code in (0, 1, 3), err
        got[fork] = json.loads((out / "solution.json").read_text())
    assert "verify" in got[True] and got[True]["verify"] == got[False]["verify"]
    assert got[True]["success"] == got[False]["success"]


def test_solve_draws_its_figure_without_forked_children(tmp_path, monkeypatch, capsys):
    """With ``OLLIE_MB_NO_FORK`` (no prepared children, as where there is no ``os.fork``) ``ollie-mb solve``
    draws the figure in this process: ``trajectory.png`` is written beside the other files (the CLI once
    called a local string where it meant ``background.start``: exit 70 on every such run)."""
    from conftest import run_cli

    monkeypatch.setenv("OLLIE_MB_NO_FORK", "1")
    out = tmp_path / "inline"
    code, _, err = run_cli(capsys, "solve", "--set", "knots=10", "--out", str(out))
    assert code in (0, 1, 3), err
    assert (out / "trajectory.png").stat().st_size > 0 and (out / "solution.json").is_file()
