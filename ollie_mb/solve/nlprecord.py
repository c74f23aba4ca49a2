"""The numeric part of a transcribed NLP on disk, next to its compiled library: a warm run skips the SX build.

With a compiled library in the cache (:mod:`ollie_mb.solve.compiled`) IPOPT no longer needs the
SX graph of the NLP, but building it (:func:`~ollie_mb.transcription.formulation.transcribe`) was
still paid at every run (~1 s for the shipped ollie, fine and coarse grids) for what the solver
reads besides: the bounds, the labels, the index maps and the fingerprint.  After a full build
:func:`save` writes those (every field of the :class:`~ollie_mb.transcription.formulation.HybridNLP`
but the problem, the symbolic model and ``x, f, g``; with the fingerprint and its probe values) to
``KEY.nlprec`` in the cache's ``nlp/`` folder (temporary name, renamed); :func:`load` gives, when that
record and the library of its fingerprint exist, a :class:`~ollie_mb.transcription.formulation.LazyNLP`
whose ``x, f, g`` are built only if something reads them.  The library is then checked against the
stored probe values (:func:`ollie_mb.solve.compiled.load`).

- **Key** (:func:`transcription_key`): a SHA-256 of everything the transcription reads: the problem's
  content (the repr of its fields but the model, its origin and the solver options), the rule, the
  model's URDF text, the versions of CasADi and Pinocchio, the symbolic backend, and the source
  files of :data:`SOURCES` (a code change invalidates every record) with the compiled bridge.
- Not for a model with design variables (co-design), nor for a rule with midpoint variables
  (``hermite_simpson``: its midpoints hold symbols): those always build.
- Any error reading a record (truncated, foreign, another key inside) is warned about, the record
  removed, and the NLP built in full; so is a library that fails its checks (the lazy NLP is then
  built in place: :meth:`~ollie_mb.transcription.formulation.LazyNLP.materialize`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import pickle
import tempfile
import warnings
from pathlib import Path

import casadi as ca

FORMAT = 1
SUFFIX = ".nlprec"
# what determines a transcription besides the problem and the model (paths under ollie_mb/)
SOURCES = ("transcription", "schedule", "problem.py", "model.py", "symbolic.py", "design.py",
           "solve/nlpcache.py", "solve/nlprecord.py")
_SKIP = ("problem", "sym", "x", "f", "g")  # HybridNLP fields not stored
# records kept at most (the least recently used removed beyond): each point of a sweep over a value that
# enters only bounds has its own record (~1 MB for the shipped 500-knot ollie) but shares one library
MAX_RECORDS = 32


@functools.lru_cache(maxsize=1)
def _code_hash() -> str:
    """SHA-256 of the :data:`SOURCES` (every ``.py`` under them) and of the compiled bridge's bytes."""
    pkg = Path(__file__).resolve().parents[1]
    files = []
    for s in SOURCES:
        p = pkg / s
        files += sorted(p.rglob("*.py")) if p.is_dir() else [p]
    files += sorted(pkg.glob("_pinocchio_casadi*"))
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(pkg)).encode() + b"\0")
        h.update(f.read_bytes() if f.is_file() else b"(missing)")
        h.update(b"\0")
    return h.hexdigest()


def transcription_key(problem, rule: str | None = None) -> str | None:
    """The record's key for ``problem`` transcribed with ``rule`` (default the problem's); None when the
    problem gets no record (a design, a rule with midpoints, a field whose repr is not its content)."""
    from .. import symbolic
    from ..transcription.rules import get_rule

    model = problem.model
    if getattr(model, "design", None) is not None:
        return None
    name = rule or problem.rule
    if get_rule(name).midpoint:
        return None
    content = repr([(f.name, getattr(problem, f.name)) for f in dataclasses.fields(problem)
                    if f.name not in ("model", "origin", "solver")])
    if " at 0x" in content or "..." in content:  # an object without a value repr, or a summarized array
        return None
    import pinocchio

    h = hashlib.sha256()
    for part in (f"format {FORMAT}", f"rule {name}", content, model.urdf, f"casadi {ca.__version__}",
                 f"pinocchio {pinocchio.__version__}", f"backend {symbolic.BACKEND}", _code_hash()):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _path(key: str) -> Path | None:
    from .compiled import nlp_dir

    folder = nlp_dir()
    return None if folder is None else folder / f"{key[:40]}{SUFFIX}"


def save(nlp) -> Path | None:
    """Write ``nlp``'s record (a full build) unless there is one or it gets none; returns its path or None.
    Never raises (a record is an optimisation)."""
    from . import compiled
    from .nlpcache import fingerprint, probe_values

    try:
        key = transcription_key(nlp.problem, nlp.rule)
        path = None if key is None else _path(key)
        if path is None or path.is_file() or getattr(nlp, "lazy", False):
            return None
        e = compiled.entry(fingerprint(nlp))
        if e is None or not (e.ready() or compiled.compiler()):  # no library now nor later: no use
            return None
        fields = {f.name: getattr(nlp, f.name) for f in dataclasses.fields(nlp) if f.name not in _SKIP}
        # a transition's impact and actuators are the problem's objects: taken from the problem at load
        fields["transitions"] = [dataclasses.replace(tr, touchdown=None, actuators={}) for tr in nlp.transitions]
        rec = {"format": FORMAT, "key": key, "fingerprint": fingerprint(nlp), "probe": probe_values(nlp),
               "fields": fields}
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(rec, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
        _prune(path.parent)
        return path
    except Exception as exc:
        warnings.warn(f"ollie-mb: could not write the NLP record to the cache ({exc})", RuntimeWarning, stacklevel=2)
        return None


def _prune(folder: Path, suffix: str = SUFFIX) -> None:
    """Remove the least recently used records beyond :data:`MAX_RECORDS` (a load touches its record)."""
    recs = []
    for p in folder.glob(f"*{suffix}"):
        try:
            recs.append((p.stat().st_mtime, p))
        except OSError:
            pass
    for _, p in sorted(recs, reverse=True)[MAX_RECORDS:]:
        try:
            p.unlink()
        except OSError:
            pass


def _with_impact(tr, problem):
    """A stored transition with its impact and actuators from ``problem`` (as :func:`transition_rows` sets them)."""
    from ..transcription.impacts import impact_actuators

    td = problem.event(tr.phase).impact
    acts = impact_actuators(problem, td, problem.model) if td is not None else {}
    return dataclasses.replace(tr, touchdown=td, actuators=acts)


def load(problem, rule: str | None = None):
    """The :class:`~ollie_mb.transcription.formulation.LazyNLP` of ``problem`` from its record, when the
    record and the compiled library of its fingerprint are in the cache; else None (build in full)."""
    from . import compiled
    from .nlpcache import fingerprint
    from ..transcription.formulation import LazyNLP

    key = transcription_key(problem, rule)
    path = None if key is None else _path(key)
    if path is None or not path.is_file():
        return None
    try:
        with open(path, "rb") as f:
            rec = pickle.load(f)
        if rec.get("format") != FORMAT or rec.get("key") != key:
            raise ValueError("it holds another key")
        e = compiled.entry(rec["fingerprint"])
        if e is None or not e.ready():
            return None  # no library: IPOPT needs the SX graph anyway
        fields = dict(rec["fields"])
        fields["transitions"] = [_with_impact(tr, problem) for tr in fields["transitions"]]
        sym = problem.model.symbolic(problem.frames_used())
        nlp = LazyNLP(problem=problem, sym=sym, x=None, f=None, g=None, **fields)
        nx, ng = nlp.n_x, nlp.n_g
        for x, fv, gv in rec["probe"]:
            if x.shape != (nx,) or fv.shape != (1,) or gv.shape != (ng,):
                raise ValueError("its probe values do not fit its sizes")
        if len(nlp.x_labels) != nx or len(nlp.g_labels) != ng or len(nlp.ubx) != nx or len(nlp.ubg) != ng:
            raise ValueError("its bounds and labels differ in size")
        nlp._probe_values = rec["probe"]
        if fingerprint(nlp) != rec["fingerprint"]:
            raise ValueError("its fingerprint does not match its probe values")
        try:
            os.utime(path)  # recently used (see _prune)
        except OSError:
            pass
        return nlp
    except Exception as exc:  # truncated, corrupt, foreign: never fatal
        warnings.warn(f"ollie-mb: the NLP record in the cache {path} is not usable "
                      f"({' '.join(str(exc).split())[:200]}); building the NLP (the record will be rewritten)",
                      RuntimeWarning, stacklevel=2)
        try:
            path.unlink()
        except OSError:
            pass
        return None


# --- the default initial guess of an NLP with a record -------------------------------------------
GUESS_SUFFIX = ".guess.npy"


def _guess_path(nlp) -> Path | None:
    """Where the default initial guess of ``nlp`` is kept: only for an NLP whose solver uses the on-disk
    cache and whose problem gets a record; the key adds the guess's own code (``solve/guess.py``)."""
    if getattr(nlp.problem.solver, "cache", "memory") != "compiled":
        return None
    key = transcription_key(nlp.problem, nlp.rule)
    if key is None:
        return None
    h = hashlib.sha256(key.encode())
    h.update((Path(__file__).resolve().parent / "guess.py").read_bytes())
    folder = _path(key)
    return None if folder is None else folder.parent / f"{h.hexdigest()[:40]}{GUESS_SUFFIX}"


def load_guess(nlp):
    """The stored default initial guess of ``nlp`` (an array of ``nlp.n_x``), or None."""
    import numpy as np

    try:
        path = _guess_path(nlp)
        if path is None or not path.is_file():
            return None
        x0 = np.load(path, allow_pickle=False)
        if x0.shape != (nlp.n_x,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"it holds {x0.shape} values, expected ({nlp.n_x},) finite ones")
        os.utime(path)
        return x0
    except Exception as exc:  # noqa: BLE001 - a cache is never fatal: the guess is built again
        warnings.warn(f"ollie-mb: the stored initial guess is not usable ({' '.join(str(exc).split())[:200]}); "
                      "building it", RuntimeWarning, stacklevel=2)
        try:
            path.unlink()
        except (OSError, AttributeError, UnboundLocalError):
            pass
        return None


def save_guess(nlp, x0) -> None:
    """Keep ``x0``, the default initial guess of ``nlp`` (temporary name, renamed); never raises."""
    import numpy as np

    try:
        path = _guess_path(nlp)
        if path is None:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.save(f, np.asarray(x0, float), allow_pickle=False)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
        _prune(path.parent, GUESS_SUFFIX)
    except Exception:  # noqa: BLE001 - an optimisation
        pass
