"""The NLP's numeric part on disk (ollie_mb/solve/nlprecord.py), on the hopper of tests/tiny_problem.py.

With a record and the compiled library in the cache, ``Solver.create`` takes a
:class:`~ollie_mb.transcription.formulation.LazyNLP` (no SX graph): it must hold the same bounds,
labels and index maps as the full build and solve the same (iterations, objective, motion); a change
of anything the transcription reads must miss the record (a bounds-only change too, which shares the
library); a corrupt record, or a library that fails its checks, falls back to the full build.
"""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from tiny_problem import HOPPER_URDF, hop_problem  # noqa: E402

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="the compiled cache needs fork")


@pytest.fixture()
def cache(compiled_cache):
    return compiled_cache  # the folder of the libraries (tests/conftest.py)


def _problem(model, cache="compiled", **kw):
    prob = hop_problem(model, **kw)
    return prob.replace(solver=dataclasses.replace(prob.solver, cache=cache))


def _full_and_library(model, **kw):
    """A full build solved from the SX graph, the library of its nlpsol built, and the record written by
    a compiled-mode ``Solver.create`` (which finds the library but no record: builds, then saves)."""
    from ollie_mb.solve import compiled, nlprecord
    from ollie_mb.solve.nlpcache import NLPSOL_CACHE
    from ollie_mb.solve.solver import Solver

    S = Solver.create(_problem(model, cache="memory", **kw))
    ref = S.run()
    compiled.build_now(S.solver, S._key)
    NLPSOL_CACHE.clear()
    key = nlprecord.transcription_key(S.nlp.problem, S.nlp.rule)
    record = nlprecord._path(key)
    assert not record.exists()
    S1 = Solver.create(_problem(model, **kw))
    assert not getattr(S1.nlp, "lazy", False) and record.is_file()  # built in full, then recorded
    NLPSOL_CACHE.clear()
    return S, ref, record


def _same_numeric_part(a, b):
    for f in dataclasses.fields(a):
        if f.name in ("problem", "sym", "x", "f", "g"):
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if f.name == "transitions":
            assert len(va) == len(vb)
            for ta, tb in zip(va, vb):
                for tf in dataclasses.fields(ta):
                    x, y = getattr(ta, tf.name), getattr(tb, tf.name)
                    assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, (f.name, tf.name)
        elif isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and np.array_equal(va, vb), f.name
        elif f.name == "f_idx":
            assert va == vb
        else:
            assert va == vb, f.name


def test_lazy_nlp_holds_the_full_builds_numbers_and_solves_the_same(hopper, cache):
    from ollie_mb.solve.nlpcache import fingerprint
    from ollie_mb.solve.solver import Solver

    S, ref, record = _full_and_library(hopper)
    seen = []
    S2 = Solver.create(_problem(hopper), progress=seen.append)
    nlp = S2.nlp
    assert nlp.lazy
    assert S2._key == S._key
    _same_numeric_part(nlp, S.nlp)
    assert (nlp.n_x, nlp.n_g) == (S.nlp.x.shape[0], S.nlp.g.shape[0])
    got = S2.run()
    assert nlp.lazy  # nothing in a solve read x, f or g
    assert seen and seen[-1]["iteration"] >= 1  # the progress callback sized from the bounds
    assert got.info["nlp_source"] == "compiled" and got.success
    assert got.info["iterations"] == ref.info["iterations"]
    assert got.info["objective"] == pytest.approx(ref.info["objective"], rel=1e-10)
    np.testing.assert_allclose(got.q, ref.q, atol=1e-9)
    # reading g builds the graph in place: the same NLP as the full build
    assert nlp.g.shape[0] == nlp.n_g and not nlp.lazy
    _same_numeric_part(nlp, S.nlp)
    assert fingerprint(nlp) == S._key  # from the graph now, not from the record's probe values


def test_a_change_the_transcription_reads_misses_the_record(hopper, cache, tmp_path):
    from dataclasses import replace

    from ollie_mb import problem as P
    from ollie_mb.model import load_model
    from ollie_mb.solve import nlprecord
    from ollie_mb.solve.nlpcache import fingerprint
    from ollie_mb.solve.solver import Solver

    S, ref, record = _full_and_library(hopper)
    base = _problem(hopper)
    key = nlprecord.transcription_key(base)
    assert key == nlprecord.transcription_key(_problem(hopper, cache="memory"))  # the solver's options: not in it
    # a bound only: the same function of x (the library is shared) but other bounds: must not take the record
    wider = base.replace(joints={"leg": replace(base.joints["leg"], position=(-0.45, -0.1))})
    assert nlprecord.transcription_key(wider) != key
    S2 = Solver.create(wider)
    assert not getattr(S2.nlp, "lazy", False)
    assert S2._key == S._key  # same library
    assert S2.nlp.lbx.min() < S.nlp.lbx.min() or not np.array_equal(S2.nlp.lbx, S.nlp.lbx)
    assert nlprecord.transcription_key(_problem(hopper, knots=5)) != key
    assert nlprecord.transcription_key(base, rule="euler") != key
    assert nlprecord.transcription_key(base.replace(terms=(P.Term("effort"), P.Term("time", 2.0)))) != key
    heavier = tmp_path / "heavier"
    heavier.mkdir()
    text = HOPPER_URDF.replace('mass value="', 'mass value="1', 1)
    assert text != HOPPER_URDF
    (heavier / "hopper.urdf").write_text(text)
    assert nlprecord.transcription_key(base.replace(model=load_model(heavier / "hopper.urdf"))) != key
    with mock.patch.object(nlprecord, "_code_hash", return_value="another version of the code"):
        assert nlprecord.transcription_key(base) != key
    assert nlprecord.transcription_key(base, rule="hermite_simpson") is None  # midpoints hold symbols: no record
    assert fingerprint(S.nlp) == S._key


def test_a_corrupt_record_or_a_missing_library_means_the_full_build(hopper, cache):
    from ollie_mb.solve import compiled
    from ollie_mb.solve.nlpcache import NLPSOL_CACHE
    from ollie_mb.solve.solver import Solver

    S, ref, record = _full_and_library(hopper)
    good = record.read_bytes()
    for damage in (good[: len(good) // 2], b"not a pickle", None):
        if damage is None:  # another problem's record under this one's name: its key inside differs
            other = _full_and_library(hopper, knots=5)[2]
            damage = other.read_bytes()
        record.write_bytes(damage)
        with pytest.warns(RuntimeWarning, match="record in the cache .* is not usable"):
            S2 = Solver.create(_problem(hopper))
        assert not getattr(S2.nlp, "lazy", False)
        got = S2.run()
        assert got.info["nlp_source"] == "compiled"
        assert got.info["iterations"] == ref.info["iterations"]
        assert record.read_bytes() != damage  # removed, then rewritten by the full build
        assert Solver.create(_problem(hopper)).nlp.lazy  # and usable again
    # the record without its library: no lazy NLP (IPOPT needs the graph)
    e = compiled.entry(S._key)
    e.lib.unlink()
    NLPSOL_CACHE.clear()
    with mock.patch.object(compiled, "build_later", return_value=False):
        S3 = Solver.create(_problem(hopper))
        assert not getattr(S3.nlp, "lazy", False)
        assert S3.run().info["nlp_source"] == "symbolic"


def test_a_library_failing_its_check_builds_the_lazy_nlp_in_place(hopper, cache):
    from ollie_mb.solve import compiled
    from ollie_mb.solve.solver import Solver
    from ollie_mb.transcription.formulation import LazyNLP

    S, ref, record = _full_and_library(hopper)
    e = compiled.entry(S._key)
    data = e.lib.read_bytes()
    e.lib.unlink()  # a new file (as the builder installs them), damaged
    e.lib.write_bytes(data[: len(data) // 3])
    with mock.patch.object(compiled, "build_later", return_value=False), \
            pytest.warns(RuntimeWarning, match="compiled NLP in the cache .* is not usable"):
        S2 = Solver.create(_problem(hopper))  # a cold start: IPOPT's function made now, the library refused
        got = S2.run()
    assert isinstance(S2.nlp, LazyNLP)  # from the record (the record and a library were there) ...
    assert not S2.nlp.lazy and got.info["nlp_source"] == "symbolic"  # ... then built in full
    assert S2._key == S._key
    assert got.info["iterations"] == ref.info["iterations"]
    assert got.info["objective"] == pytest.approx(ref.info["objective"], rel=1e-10)


def test_records_beyond_the_limit_are_pruned_least_recently_used_first(hopper, cache, monkeypatch):
    from ollie_mb.solve import nlprecord
    from ollie_mb.transcription.formulation import build_nlp

    monkeypatch.setattr(nlprecord, "MAX_RECORDS", 2)
    paths = []
    for knots in (3, 4, 5):
        paths.append(nlprecord.save(build_nlp(_problem(hopper, knots=knots))))
        assert paths[-1].is_file()
        os.utime(paths[-1], (1e9 + knots, 1e9 + knots))  # distinct ages whatever the clock's resolution
    assert [p.is_file() for p in paths] == [False, True, True]
    assert nlprecord.save(build_nlp(_problem(hopper, knots=4))) is None  # there already: not rewritten
