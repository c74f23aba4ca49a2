"""Compiled NLP functions on disk: IPOPT's ``nlpsol`` loaded from a shared library instead of created from SX.

Creating CasADi's ``nlpsol`` from the SX graph (the Jacobian and Hessian of the
Lagrangian, their sparsity, the evaluation machine) costs 1.5-2 s for the default
500-knot schedule at every run.  Its functions, generated as C and compiled, load
in milliseconds (``ca.nlpsol(name, "ipopt", "lib.so", opts)``; the IPOPT options are
given at load time and are not part of the library).

- **Key** (:func:`library_key`): the NLP's :func:`~ollie_mb.solve.nlpcache.fingerprint`
  (its function ``x -> (f, g)``, with CasADi's version and the rule), the compiler,
  its flags and this module's format; the bounds and IPOPT's options are not in it.
- **Build** (:func:`build`): each function IPOPT's interface needs (``nlp``, ``nlp_f``,
  ``nlp_g``, ``nlp_grad``, ``nlp_grad_f``, ``nlp_jac_g``, ``nlp_hess_l``) generated into
  its own ``.c`` (``ca.CodeGenerator``), compiled with ``-O0`` on up to two cores, the
  largest first, linked into one library, written under a temporary name and renamed;
  a manifest (size, sha256) is renamed last.  ``-O0``: measured on the 100-knot coarse
  grid (experiments/README.md, "Speed, round 4"), the split compiles in 15 s of CPU at
  -O0 against 51 s at -O1 and 38 s at -Og, and evaluates as fast as CasADi's SX machine
  (Hessian 0.42 vs 0.44 ms, Jacobian 0.27 vs 0.26 ms); -O1 halves those evaluations, which
  are ~0.1 s of a 33-iteration solve, so the 3.4x longer compile does not pay.
- **In the background** (:func:`build_later`, :func:`start_pending`): after an ``nlpsol``
  is created from SX and the cache has no library for its key, the build is queued; when
  the process ends (``atexit``; a pool worker's exit) one detached process is forked (it has
  the functions already built; ``nice``) and, once the run has ended (or after
  :data:`PARENT_WAIT_S`), generates and compiles them, so the run neither waits nor shares
  its cores with gcc nor pays the copy-on-write of a fork during its work (measured: a
  builder compiling beside the run made the first run 25% slower; forked at once but
  waiting, 1.0 s slower at the median).  A lock per key (``flock``: released if the builder dies) keeps two runs from
  building the same key; one more lock makes builders run one after another (the coarse
  grid, smaller, first), and at most :data:`QUEUE` of them exist (a sweep over structures
  does not pile up builders: the rest are left to later runs).  Compiles run two at a time
  only when the memory available holds both (gcc -O0 needs up to ~500 bytes per byte of C:
  5.9 GB for the largest function of the 500-knot ollie, 8.4 GB for all of it in one file).
  A failure is written to ``KEY.log`` and ``KEY.failed`` in the cache (retried after a day
  or ``ollie-mb cache clear``), never raised.
- **Load** (:func:`load`): the manifest's size and sha256 checked, the library's
  ``nlp`` compared with the SX graph at the fingerprint's probe points (with an NLP from
  its on-disk record, :mod:`ollie_mb.solve.nlprecord`, with the probe values stored
  there); a library that fails any check is moved aside with a warning and the SX
  ``nlpsol`` is used.

Location: ``$OLLIE_MB_CACHE`` (a directory; ``off``: no on-disk cache), else
``$XDG_CACHE_HOME/ollie-mb``, else ``~/.cache/ollie-mb``; the libraries under ``nlp/``.
Without a C compiler (``$CC``, else ``cc``/``gcc`` on PATH) or ``os.fork`` nothing is
built and every run uses the SX graph.  Which one a solve used is in its
``info["nlp_source"]`` (``compiled`` or ``symbolic``).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import warnings
import weakref
from pathlib import Path

import casadi as ca
import numpy as np

from ..cachedir import cache_root

FORMAT = 1  # of the library and its manifest; bump when the generation changes
CFLAGS = ("-O0", "-fPIC")
FUNCTIONS = ("nlp", "nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")  # what IPOPT's interface loads
RETRY_AFTER_S = 86400.0  # a failed build is tried again after a day
PARENT_WAIT_S = 120.0  # a builder starts once the run that started it has ended, or after this long
STALE_BUILD_S = 6 * 3600.0  # a build folder this old belongs to a builder that was killed
QUEUE = 3  # background builders at most (one compiling, the others waiting): a sweep over structures queues no more
RSS_PER_C_BYTE = 500.0  # gcc -O0's peak memory per byte of generated C (measured: 280-490 on these NLPs)
SUFFIX = {"darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")

_CHECKED: dict[str, tuple] = {}  # libraries this process has checked: path -> (inode, size, mtime)
# how each nlpsol was made ("compiled" or "symbolic"), for the result's info
NLP_SOURCE: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def nlp_dir() -> Path | None:
    root = cache_root()
    return None if root is None else root / "nlp"


def compiler() -> str | None:
    """The C compiler's path (``$CC``, else ``cc`` or ``gcc`` on PATH), or None."""
    for name in ([os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc"]):
        path = shutil.which(name.split()[0])
        if path:
            return path
    return None


def library_key(fp: str) -> str:
    """The cache key of an NLP of fingerprint ``fp``: with the compiler's name, flags and the format."""
    cc = compiler() or "none"
    text = f"format {FORMAT}; {fp}; casadi {ca.__version__}; {Path(cc).name} {' '.join(CFLAGS)}; {sys.platform} {platform.machine()}"
    return hashlib.sha256(text.encode()).hexdigest()[:40]


class Entry:
    """The files of one key in the cache directory."""

    def __init__(self, key: str, folder: Path):
        self.key, self.folder = key, Path(folder)
        self.lib = self.folder / f"{key}{SUFFIX}"
        self.manifest = self.folder / f"{key}.json"
        self.lock = self.folder / f"{key}.lock"
        self.log = self.folder / f"{key}.log"
        self.failed = self.folder / f"{key}.failed"

    def ready(self) -> bool:
        return self.lib.is_file() and self.manifest.is_file()

    def recently_failed(self) -> bool:
        try:
            return time.time() - self.failed.stat().st_mtime < RETRY_AFTER_S
        except OSError:
            return False


def entry(fp: str, folder: Path | None = None) -> Entry | None:
    folder = folder if folder is not None else nlp_dir()
    return None if folder is None else Entry(library_key(fp), folder)


# ------------------------------------------------------------------ load
def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            h.update(block)
    return h.hexdigest()


def _quarantine(e: Entry, why: str) -> None:
    """Move a bad library aside (``KEY.bad``) with a warning; the next build replaces it."""
    warnings.warn(f"ollie-mb: the compiled NLP in the cache {e.lib} is not usable ({why}); "
                  f"using the symbolic one (the cache will be rebuilt)", RuntimeWarning, stacklevel=3)
    for p in (e.manifest, e.lib):
        try:
            os.replace(p, p.with_name(p.name + ".bad"))
        except OSError:
            pass


def load(fp: str, nlp, options: dict) -> ca.Function | None:
    """IPOPT for ``nlp`` from its compiled library in the cache, with ``options`` (CasADi's nlpsol
    options, IPOPT's under ``ipopt``); None when there is none, or it fails a check (warned, moved aside)."""
    from .nlpcache import probe_values

    e = entry(fp)
    if e is None or not e.ready():
        return None
    try:
        st = e.lib.stat()
        if _CHECKED.get(str(e.lib)) == (st.st_ino, st.st_size, st.st_mtime_ns):  # checked in this process
            fn = ca.nlpsol("hybrid", "ipopt", str(e.lib), options)
            NLP_SOURCE[fn] = "compiled"
            return fn
        man = json.loads(e.manifest.read_text())
        size = e.lib.stat().st_size
        if man.get("format") != FORMAT or man.get("size") != size:
            raise ValueError(f"size {size} bytes, the manifest says {man.get('size')}")
        if man.get("sha256") != _sha256(e.lib):
            raise ValueError("its sha256 differs from the manifest's")
        ext = ca.external("nlp", str(e.lib))
        nx, ng = nlp.n_x, nlp.n_g
        if ext.size1_in(0) != nx or ext.size1_out(1) != ng:
            raise ValueError(f"its NLP differs from this one ({ext.size1_in(0)} variables and {ext.size1_out(1)} "
                             f"rows, not {nx} and {ng})")
        for x, f, g in probe_values(nlp):
            fl, gl = ext(x, [])
            if not (np.allclose(np.asarray(fl, float).ravel(), f, rtol=1e-9, atol=1e-12)
                    and np.allclose(np.asarray(gl, float).ravel(), g, rtol=1e-9, atol=1e-12)):
                raise ValueError("its NLP differs from this one at the probe points")
        fn = ca.nlpsol("hybrid", "ipopt", str(e.lib), options)
    except Exception as exc:  # a truncated, corrupt or foreign file: never fatal
        _quarantine(e, " ".join(str(exc).split())[:300])
        return None
    _CHECKED[str(e.lib)] = (st.st_ino, st.st_size, st.st_mtime_ns)
    NLP_SOURCE[fn] = "compiled"
    return fn


# ------------------------------------------------------------------ build
def _functions(fn: ca.Function) -> list[ca.Function]:
    have = set(fn.get_function())
    missing = [n for n in FUNCTIONS[1:] if n not in have]
    if missing:
        raise ValueError(f"the nlpsol has no {', '.join(missing)} (not an exact-Hessian IPOPT?)")
    return [fn.oracle()] + [fn.get_function(n) for n in FUNCTIONS[1:]]


def _compile(cc: str, work: Path, names: list[str], jobs: int, log) -> dict[str, float]:
    """``cc CFLAGS -c`` each ``NAME.c`` in ``work``, at most ``jobs`` at a time, the largest first.
    Returns each file's compile time (CPU s, user + system)."""
    todo = sorted(names, key=lambda n: -(work / f"{n}.c").stat().st_size)
    running: dict[int, tuple[str, subprocess.Popen]] = {}
    failed, cpu = [], {}
    while todo or running:
        while todo and len(running) < jobs:
            n = todo.pop(0)
            p = subprocess.Popen([cc, *CFLAGS, "-c", f"{n}.c", "-o", f"{n}.o"], cwd=work, stdout=log, stderr=log)
            running[p.pid] = (n, p)
        time.sleep(0.05)
        for pid in list(running):  # its own compiles only (never another child of this process)
            done, status, usage = os.wait4(pid, os.WNOHANG)
            if done == 0:
                continue
            n, p = running.pop(pid)
            p.returncode = os.waitstatus_to_exitcode(status)
            cpu[n] = round(usage.ru_utime + usage.ru_stime, 2)
            if p.returncode != 0:
                failed.append(n)
                todo.clear()
    if failed:
        raise RuntimeError(f"{Path(cc).name} failed on {', '.join(failed)} (see the log)")
    return cpu


def _available_memory() -> float | None:
    """Bytes of memory available now (Linux's MemAvailable; else None: unknown)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _jobs(sizes: list[int], jobs: int | None) -> int:
    """How many compiles run at once: ``jobs`` or up to two cores, as many of the largest files as fit in
    the available memory; raises when even the largest alone does not fit."""
    jobs = jobs or max(1, min(2, os.cpu_count() or 1))
    avail = _available_memory()
    if avail is None:
        return jobs
    need = sorted((RSS_PER_C_BYTE * b for b in sizes), reverse=True)
    if need and need[0] > 0.8 * avail:
        raise MemoryError(f"compiling needs ~{need[0] / 1e9:.1f} GB for the largest function, "
                          f"{avail / 1e9:.1f} GB available")
    while jobs > 1 and sum(need[:jobs]) > 0.8 * avail:
        jobs -= 1
    return jobs


def build(fn: ca.Function, e: Entry, jobs: int | None = None, log=None) -> Path:
    """Generate ``fn``'s functions as C, compile, link and install them as ``e.lib`` (temp names, renamed).

    Raises on failure (:func:`build_later` catches and records it).  ``log``: a file for the compiler's output."""
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler (set $CC or put cc/gcc on PATH)")
    e.folder.mkdir(parents=True, exist_ok=True)
    for old in e.folder.glob("build-*"):  # left by a builder that was killed
        try:
            if time.time() - old.stat().st_mtime > STALE_BUILD_S:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"build-{e.key[:12]}-", dir=e.folder) as tmp:
        work = Path(tmp)
        funcs = _functions(fn)
        for f in funcs:
            cg = ca.CodeGenerator(f"{f.name()}.c", {"with_header": False})
            cg.add(f)
            cg.generate(str(work) + os.sep)
        t_gen = time.perf_counter() - t0
        names = [f.name() for f in funcs]
        jobs = _jobs([(work / f"{n}.c").stat().st_size for n in names], jobs)
        t1 = time.perf_counter()
        cpu = _compile(cc, work, names, jobs, log)
        t_cc = time.perf_counter() - t1
        lib = work / f"lib{SUFFIX}"
        r = subprocess.run([cc, "-shared", *[f"{n}.o" for n in names], "-o", lib.name], cwd=work,
                           stdout=log, stderr=log)
        if r.returncode != 0:
            raise RuntimeError(f"{Path(cc).name} could not link the library (see the log)")
        c_bytes = sum((work / f"{n}.c").stat().st_size for n in names)
        man = {"format": FORMAT, "key": e.key, "size": lib.stat().st_size, "sha256": _sha256(lib),
               "casadi": ca.__version__, "compiler": cc, "flags": list(CFLAGS), "c_bytes": c_bytes,
               "generate_s": round(t_gen, 3), "compile_wall_s": round(t_cc, 3), "compile_cpu_s": cpu,
               "jobs": jobs, "build_s": round(time.perf_counter() - t0, 3),
               "nx": int(fn.size1_in("x0")), "ng": int(fn.size1_in("lbg")), "built": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        tmp_man = work / "manifest.json"
        tmp_man.write_text(json.dumps(man, indent=1))
        os.replace(lib, e.lib)          # the library first, its manifest last: a reader needs both
        os.replace(tmp_man, e.manifest)
    try:
        e.failed.unlink()
    except OSError:
        pass
    return e.lib


def _flock(fd: int, blocking: bool) -> bool:
    try:
        import fcntl
    except ImportError:  # no flock (Windows): nothing is built in the background there; a foreground build goes on
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        return True
    except OSError:
        return False


def build_now(fn: ca.Function, fp: str, folder: Path | None = None, jobs: int | None = None) -> Path:
    """Build the library of ``fn`` (of fingerprint ``fp``) in the foreground, unless it is there; waits for
    a background build of the same key.  Returns its path; raises on failure."""
    e = entry(fp, folder)
    if e is None:
        raise RuntimeError("the on-disk cache is off (OLLIE_MB_CACHE=off)")
    e.folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(e.lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        _flock(fd, True)
        if not e.ready():
            with open(e.log, "ab") as log:
                build(fn, e, jobs, log)
        return e.lib
    finally:
        os.close(fd)


def _wait_for_exit(pid: int, limit: float) -> None:
    """Until process ``pid`` has ended (it is not this one's parent: polled), or ``limit`` s."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        except OSError:
            return
        time.sleep(0.2)


def _background(jobs: list[tuple[ca.Function, Entry, int]], slot: int, run_pid: int) -> None:
    """In the detached process: wait for the run that started it to end (its CPU is the user's), then for
    the builders' lock; build each ``(fn, entry, key lock)`` in turn; record failures; never returns."""
    import signal

    code = 0
    try:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # not the run's handlers: a kill ends it, no
            signal.signal(sig, signal.SIG_DFL)                        # failure recorded (the locks go with it)
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):  # nothing of the parent's (its terminal, its pipes) stays open here
            os.dup2(null, fd)
        keep = {0, 1, 2, slot, *(k for _, _, k in jobs)}
        for fd in range(3, 1024):
            if fd not in keep:
                try:
                    os.close(fd)
                except OSError:
                    pass
        try:
            os.nice(10)
        except OSError:
            pass
        for _, e, _ in jobs:
            with open(e.log, "a") as log:
                log.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} pid {os.getpid()}: queued by pid {run_pid}, "
                          f"waiting for it to end\n")
        _wait_for_exit(run_pid, PARENT_WAIT_S)
        all_fd = os.open(jobs[0][1].folder / "builders.lock", os.O_RDWR | os.O_CREAT, 0o644)
        _flock(all_fd, True)  # one builder at a time (this one holds a place in the queue: start_pending)
        for fn, e, key_fd in jobs:
            with open(e.log, "a") as log:
                log.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} pid {os.getpid()}: building {e.lib.name}\n")
                log.flush()
                try:
                    if not e.ready():
                        t0 = time.perf_counter()
                        build(fn, e, None, log)
                        log.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} built in {time.perf_counter() - t0:.1f} s\n")
                except Exception as exc:
                    code = 1
                    log.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} failed: {exc}\n{traceback.format_exc()}\n")
                    try:
                        e.failed.write_text(f"{exc}\n(log: {e.log})\n")
                    except OSError:
                        pass
            os.close(key_fd)  # this key is done: free for others
    except BaseException:
        code = 1
    finally:
        os._exit(code)


# builds asked for in this process, started together by one builder when it ends (start_pending)
_PENDING: list[tuple[ca.Function, str, int]] = []  # (nlpsol, fingerprint, the pid that asked)
_HOOKED = False


def build_later(fn: ca.Function, fp: str) -> bool:
    """Ask for a background build of ``fn``'s library (of fingerprint ``fp``) unless it exists, failed lately,
    or there is no compiler or ``fork``.  The builder is forked once, when this process ends
    (:func:`start_pending`; a fork now would make the run pay the copy-on-write of its memory), and
    compiles after the process has ended.  True when queued."""
    global _HOOKED
    e = entry(fp)
    if e is None or e.ready() or e.recently_failed() or compiler() is None or not hasattr(os, "fork"):
        return False
    if any(k == fp and pid == os.getpid() for _, k, pid in _PENDING):
        return True
    _PENDING.append((fn, fp, os.getpid()))
    if not _HOOKED:
        import atexit

        atexit.register(start_pending)
        mp = sys.modules.get("multiprocessing")  # a pool's worker ends through multiprocessing, not atexit
        if mp is not None and mp.current_process().name != "MainProcess":
            from multiprocessing.util import Finalize

            Finalize(None, start_pending, exitpriority=1)
        _HOOKED = True
    return True


def start_pending() -> int:
    """Fork one detached builder for the builds :func:`build_later` queued (the ones no other run is
    building, while the builders' queue has room); returns how many it was given.  Nothing when threads
    are running (forking a threaded process is unsafe: a later run builds them)."""
    items = [(fn, fp) for fn, fp, pid in _PENDING if pid == os.getpid()]  # not a forked child's inheritance
    _PENDING.clear()
    if not items or not hasattr(os, "fork") or threading.active_count() > 1:
        return 0
    jobs, slot = [], None
    try:
        for fn, fp in items:
            e = entry(fp)
            if e is None or e.ready():
                continue
            e.folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(e.lock, os.O_RDWR | os.O_CREAT, 0o644)
            if _flock(fd, False):
                jobs.append((fn, e, fd))
            else:
                os.close(fd)  # another run is building it
        if jobs:
            slot = _queue_slot(jobs[0][1].folder)
        if slot is None:
            return 0  # QUEUE builders already (or nothing to do): left to a later run
        sys.stdout.flush()
        sys.stderr.flush()
        run_pid = os.getpid()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # Python 3.12's note on forking
            pid = os.fork()
        if pid == 0:  # the middle process: a session of its own, then the builder as its child; exits at once
            try:
                os.setsid()
                if os.fork() == 0:
                    _background(jobs, slot, run_pid)
            finally:
                os._exit(0)
        os.waitpid(pid, 0)
        return len(jobs)
    except OSError:
        return 0
    finally:
        for _, _, fd in jobs:  # the builder holds the locks now (the same open files)
            os.close(fd)
        if slot is not None:
            os.close(slot)


def _queue_slot(folder: Path) -> int | None:
    """An open, locked file of one of the :data:`QUEUE` places of the builders' queue, or None when all are taken."""
    for i in range(QUEUE):
        fd = os.open(folder / f"queue-{i}.lock", os.O_RDWR | os.O_CREAT, 0o644)
        if _flock(fd, False):
            return fd
        os.close(fd)
    return None


# ------------------------------------------------------------------ the cache as a whole
def status(folder: Path | None = None) -> dict:
    """What the cache holds: its folder, and one record per library (key, size, when, build time) and failure."""
    folder = folder if folder is not None else nlp_dir()
    out = {"folder": str(folder) if folder else None, "compiler": compiler(), "libraries": [], "failed": [],
           "building": []}
    if folder is None or not folder.is_dir():
        return out
    for man in sorted(folder.glob("*.json")):
        try:
            m = json.loads(man.read_text())
        except (OSError, ValueError):
            continue
        out["libraries"].append({k: m.get(k) for k in ("key", "size", "built", "build_s", "nx", "ng", "c_bytes")})
    for f in sorted(folder.glob("*.failed")):
        out["failed"].append({"key": f.stem, "why": f.read_text(errors="replace").splitlines()[0] if f.stat().st_size else ""})
    for lk in sorted(folder.glob("*.lock")):
        if lk.name == "builders.lock" or lk.name.startswith("queue-"):
            continue
        fd = os.open(lk, os.O_RDWR)
        try:
            if not _flock(fd, False):
                out["building"].append(lk.stem)
        finally:
            os.close(fd)
    return out


def clear(folder: Path | None = None) -> int:
    """Remove every library, manifest, log and failure record (not a build in progress's lock); returns the count."""
    folder = folder if folder is not None else nlp_dir()
    if folder is None or not folder.is_dir():
        return 0
    n = 0
    for p in folder.iterdir():
        if p.suffix == ".lock" or p.name.startswith("build-"):  # a build in progress keeps its files
            continue
        try:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
            n += 1
        except OSError:
            pass
    return n
