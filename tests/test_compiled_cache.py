"""The on-disk cache of compiled NLP functions (ollie_mb/solve/compiled.py), on the hopper of tests/tiny_problem.py.

The library is built in the foreground into a temporary cache (``OLLIE_MB_CACHE``); a solve then loads
it and must take IPOPT through the same iterates as the SX graph (the same iteration count and objective:
the same functions, evaluated by compiled C instead of CasADi's virtual machine).  A damaged library
falls back to the SX graph with a warning; the key follows the NLP.  The background build is checked
end to end through the CLI in a subprocess.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from tiny_problem import HOP_YAML, hop_problem, hopper_model  # noqa: E402

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="the background build needs fork")


@pytest.fixture()
def cache(compiled_cache):
    return compiled_cache  # the folder of the libraries (tests/conftest.py)


def _problem(model, cache="compiled", **kw):
    from dataclasses import replace

    prob = hop_problem(model, **kw)
    return prob.replace(solver=replace(prob.solver, cache=cache))


def _symbolic_and_built(model, folder, **kw):
    """A solve from the SX graph (cache: memory, nothing on disk), then the library of its nlpsol built."""
    from ollie_mb.solve import compiled
    from ollie_mb.solve.solver import Solver

    S = Solver.create(_problem(model, cache="memory", **kw))
    ref = S.run()
    assert not folder.exists()  # memory: nothing written
    path = compiled.build_now(S.solver, S._key)
    return S, ref, path


def test_loaded_library_solves_as_the_symbolic_nlp(hopper, cache):
    from ollie_mb.solve.nlpcache import NLPSOL_CACHE
    from ollie_mb.solve.solver import Solver

    S, ref, path = _symbolic_and_built(hopper, cache)
    assert ref.success and ref.info["nlp_source"] == "symbolic"
    assert path.is_file() and path.parent == cache
    NLPSOL_CACHE.clear()
    seen = []
    S2 = Solver.create(_problem(hopper), progress=seen.append)
    got = S2.run()
    assert got.info["nlp_source"] == "compiled"
    assert got.success
    assert got.info["iterations"] == ref.info["iterations"]
    assert got.info["objective"] == pytest.approx(ref.info["objective"], rel=1e-10)
    np.testing.assert_allclose(got.q, ref.q, atol=1e-9)
    assert seen and seen[-1]["iteration"] >= 1  # the iteration callback works on the loaded nlpsol


def test_damaged_library_falls_back_to_symbolic_with_a_warning(hopper, cache):
    from ollie_mb.solve import compiled
    from ollie_mb.solve.nlpcache import NLPSOL_CACHE

    S, ref, path = _symbolic_and_built(hopper, cache)
    data = path.read_bytes()
    for damage in ("truncated", "not a library, manifest matching"):
        # a new file each time (as the builder installs them): rewriting a mapped library in place is fatal
        path.unlink()
        path.write_bytes(data[: len(data) // 3] if damage == "truncated" else b"not an ELF file\n" * 1000)
        if damage == "not a library, manifest matching":  # the size and hash checks pass: loading itself must fail
            man = json.loads(path.with_suffix(".json").read_text())
            man.update(size=path.stat().st_size, sha256=compiled._sha256(path))
            path.with_suffix(".json").write_text(json.dumps(man))
        NLPSOL_CACHE.clear()
        with pytest.warns(RuntimeWarning, match="not usable"):
            got = _solve_no_build(hopper)
        assert got.info["nlp_source"] == "symbolic", damage
        assert got.success and got.info["iterations"] == ref.info["iterations"], damage
        assert not path.exists(), damage  # moved aside; the next build replaces it
        path.write_bytes(data)  # restored for the next damage (never loaded in this process)
        (path.parent / f"{path.name}.bad").unlink()
        (path.parent / f"{path.stem}.json.bad").rename(path.with_suffix(".json"))


def _solve_no_build(model):
    """A compiled-mode solve whose SX fallback does not start a background build (the test checks the fallback)."""
    from unittest import mock

    from ollie_mb.solve import compiled
    from ollie_mb.solve.solver import Solver

    with mock.patch.object(compiled, "build_later", return_value=False) as later:
        got = Solver.create(_problem(model)).run()
    assert later.called
    return got


def test_a_library_of_another_nlp_is_refused(hopper, cache):
    """A library whose NLP differs from this one (a key collision, a stale file) is not used."""
    from ollie_mb.solve import compiled
    from ollie_mb.solve.nlpcache import NLPSOL_CACHE, fingerprint
    from ollie_mb.transcription.formulation import build_nlp

    S, ref, path = _symbolic_and_built(hopper, cache)
    from ollie_mb import problem as P

    opts = {"ipopt": {"print_level": 0}, "print_time": False}
    assert compiled.load(S._key, S.nlp, opts) is not None  # its own NLP: loaded
    for other in (build_nlp(_problem(hopper, knots=5)),  # another size
                  build_nlp(_problem(hopper, terms=(P.Term("effort"), P.Term("time", 2.0))))):  # same size, another f
        e, e_other = compiled.entry(S._key), compiled.entry(fingerprint(other))
        assert e_other.key != e.key
        os.link(e.lib, e_other.lib)  # the library of the first NLP filed under the other's key
        os.link(e.manifest, e_other.manifest)
        NLPSOL_CACHE.clear()
        with pytest.warns(RuntimeWarning, match="differs from this one"):
            assert compiled.load(fingerprint(other), other, opts) is None
        assert not e_other.lib.exists() and e.lib.exists()


def test_key_follows_the_nlp_and_the_compiler_flags(hopper, monkeypatch):
    from ollie_mb.solve import compiled
    from ollie_mb.solve.nlpcache import fingerprint
    from ollie_mb.transcription.formulation import build_nlp

    def key(**kw):
        return compiled.library_key(fingerprint(build_nlp(_problem(hopper, **kw))))

    base = key()
    assert key() == base
    assert key(knots=5) != base                      # more knots
    assert key(rule="euler") != base                 # another rule
    assert key(terms=hop_problem(hopper).terms[:1]) != base  # another objective
    fp = fingerprint(build_nlp(_problem(hopper)))
    monkeypatch.setattr(compiled, "CFLAGS", ("-O1", "-fPIC"))
    assert compiled.library_key(fp) != base          # other flags: another library


def test_off_and_memory_leave_the_disk_alone(hopper, cache):
    from ollie_mb.solve.solver import Solver

    for mode in ("off", "memory"):
        got = Solver.create(_problem(hopper, cache=mode)).run()
        assert got.success and got.info["nlp_source"] == "symbolic"
    assert not cache.exists()


def test_background_build_then_the_next_run_loads_it(tmp_path):
    """``ollie-mb solve`` twice on a schedule file: the first run returns at once and leaves a detached
    build behind; once its library is there, the second run loads it (``nlp_source: compiled``)."""
    from ollie_mb.solve import compiled

    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    work = tmp_path / "work"  # outside the checkout: the installed package is imported
    work.mkdir()
    hopper_model(work)
    (work / "hop.yaml").write_text(HOP_YAML.format(knots=4, rule="trapezoidal"))
    env = {**os.environ, "OLLIE_MB_CACHE": str(tmp_path / "cache")}
    cmd = [sys.executable, "-m", "ollie_mb.cli", "solve", "--schedule", "hop.yaml", "--no-verify", "--no-plot"]
    first = subprocess.run(cmd + ["--out", "a"], cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert first.returncode == 0, first.stderr
    info = json.loads((work / "a" / "solution.json").read_text())
    assert info["nlp_source"] == "symbolic"
    folder = tmp_path / "cache" / "nlp"
    deadline = time.time() + 120
    while time.time() < deadline and not list(folder.glob("*.json")):
        time.sleep(0.2)
    assert list(folder.glob("*.json")), (list(folder.iterdir()), [p.read_text() for p in folder.glob("*.log")])
    assert not list(folder.glob("*.failed"))
    second = subprocess.run(cmd + ["--out", "b"], cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert second.returncode == 0, second.stderr
    info2 = json.loads((work / "b" / "solution.json").read_text())
    assert info2["nlp_source"] == "compiled"
    assert info2["iterations"] == info["iterations"]
    assert info2["objective"] == pytest.approx(info["objective"], rel=1e-10)


def test_no_background_build_when_the_queue_is_full_or_the_key_is_being_built(hopper, cache):
    """At most compiled.QUEUE builders wait at once, and one per key: a run ending with them busy starts none."""
    import fcntl

    from ollie_mb.solve import compiled
    from ollie_mb.solve.solver import Solver

    S = Solver.create(_problem(hopper, cache="memory"))
    fn, e = S.solver, compiled.entry(S._key)
    cache.mkdir(parents=True)
    held = []
    for name in [f"queue-{i}.lock" for i in range(compiled.QUEUE)] + [e.lock.name]:
        fd = os.open(cache / name, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX)
        held.append(fd)
    try:
        assert compiled.build_later(fn, S._key) is True  # queued for this process's end
        assert compiled.start_pending() == 0  # the key is being built
        os.close(held.pop())  # the key free, the queue full
        assert compiled.build_later(fn, S._key) is True
        assert compiled.start_pending() == 0
        assert not e.log.exists()  # no builder started
    finally:
        for fd in held:
            os.close(fd)


def test_a_failed_background_build_is_recorded_not_raised(hopper, cache, monkeypatch):
    """A compiler that fails: the builder writes KEY.failed and KEY.log; the run goes on (symbolic), and
    no builder is started again for that key (until a day passes or the cache is cleared)."""
    from ollie_mb.solve import compiled
    from ollie_mb.solve.solver import Solver

    if not Path("/bin/false").exists() and not Path("/usr/bin/false").exists():
        pytest.skip("no 'false' program")
    monkeypatch.setenv("CC", "false")
    monkeypatch.setattr(compiled, "PARENT_WAIT_S", 0.0)  # the builder does not wait for pytest to end
    S = Solver.create(_problem(hopper, cache="memory"))
    e = compiled.entry(S._key)
    assert compiled.build_later(S.solver, S._key) is True
    assert compiled.start_pending() == 1  # at the process's end, normally
    deadline = time.time() + 60
    while time.time() < deadline and not e.failed.exists():
        time.sleep(0.1)
    assert e.failed.exists() and "false failed" in e.failed.read_text()
    assert "failed" in e.log.read_text() and not e.ready()
    assert compiled.build_later(S.solver, S._key) is False  # not retried at once
    got = Solver.create(_problem(hopper)).run()
    assert got.success and got.info["nlp_source"] == "symbolic"


def test_cache_command_status_build_clear(tmp_path, hopper, cache, capsys):
    from conftest import run_cli

    from ollie_mb.transcription.formulation import build_nlp

    nlp = build_nlp(_problem(hopper))  # the same problem as the file's
    size = f"{nlp.x.shape[0]} variables, {nlp.g.shape[0]} rows"

    hopper_model(tmp_path)
    (tmp_path / "hop.yaml").write_text(HOP_YAML.format(knots=4, rule="trapezoidal"))
    rc, out, _ = run_cli(capsys, "cache", "status")
    assert rc == 0 and "empty" in out and str(cache) in out
    rc, out, _ = run_cli(capsys, "cache", "build", "--schedule", str(tmp_path / "hop.yaml"))
    assert rc == 0 and "12 knots: compiling ... done" in out
    rc, out, _ = run_cli(capsys, "cache", "build", "--schedule", str(tmp_path / "hop.yaml"))
    assert rc == 0 and "12 knots: in the cache" in out  # built once
    rc, out, _ = run_cli(capsys, "cache", "status")
    assert rc == 0 and out.count("library ") == 1 and size in out
    rc, out, _ = run_cli(capsys, "cache", "clear")
    assert rc == 0 and not list(cache.glob("*.so"))
    rc, out, _ = run_cli(capsys, "cache", "status")
    assert "empty" in out
