"""Run one side job (drawing a figure) in a forked process while this one goes on.

``ollie-mb solve`` draws ``trajectory.png`` (matplotlib's import, layout and
PNG encoding: 0.6-0.8 s) while it verifies the result by re-simulation (the
same order of time); on two cores the two overlap.  :func:`start` forks where
the platform can (POSIX), and runs the job at once, in this process, where it
cannot; :meth:`Job.wait` returns the job's return value when it is done (a
value JSON can carry: a path as text, None) and raises :class:`BackgroundError`
with the child's message when it failed.  The job writes its own output (a
figure goes through a temporary file and a rename: nothing half-written
survives a failure or an interrupt).

:func:`prepare` forks the child *before* the long work (the solve) instead: it imports what
the job needs (matplotlib: 0.6 s) on the second core while this process solves, then
waits for the job, which :meth:`Prepared.submit` sends it pickled; so after the solve only
the drawing itself is left beside the verification.  A job that does not pickle, or a
child that is gone, falls back to :func:`start`.

Measured and not used for the sweep's figures: five small figures drawn in
forked children of the sweep's client took 1.9-2.5 s against 0.8 s one after
the other (load average 7.8): a fork of a large process and a figure of
0.16 s do not pair well.
"""

from __future__ import annotations

import json
import os
import sys


_NO_CONTEXT = object()  # prepare() without a context
# this process's ends of the pipes to its prepared children: a child forked later closes them, or a
# sibling would hold a job pipe open and its child would wait for the end of the job until that sibling
# ends (measured: the figure's job read only after the verifier's exit)
_OPEN_ENDS: set[int] = set()


def _fork() -> int:
    """``os.fork()``; in the child, the parent's ends of other prepared children's pipes closed."""
    pid = os.fork()
    if pid == 0:
        for fd in list(_OPEN_ENDS):
            try:
                os.close(fd)
            except OSError:
                pass
        _OPEN_ENDS.clear()
    return pid


def _close_end(fd) -> None:
    if fd is None:
        return
    _OPEN_ENDS.discard(fd)
    try:
        os.close(fd)
    except OSError:
        pass


class BackgroundError(RuntimeError):
    """The side job failed; the message is the child's exception."""


class Job:
    """A started side job: a child process id and the read end of its error pipe, or a finished inline job."""

    def __init__(self, pid: int | None, fd: int | None, error: BaseException | None = None, value=None):
        self.pid, self.fd, self.error, self.value = pid, fd, error, value

    def wait(self):
        """Wait for the job and return its value; raise :class:`BackgroundError` (or the inline job's
        exception) when it failed."""
        if self.pid is None:
            if self.error is not None:
                raise self.error
            return self.value
        chunks = []
        while True:
            data = os.read(self.fd, 65536)
            if not data:
                break
            chunks.append(data)
        _close_end(self.fd)
        _, status = os.waitpid(self.pid, 0)
        self.pid = None
        code = os.waitstatus_to_exitcode(status)
        text = b"".join(chunks).decode("utf-8", "replace").strip()
        if code != 0:
            raise BackgroundError(text or f"the side process ended with status {code}")
        self.value = json.loads(text) if text else None
        return self.value


def cancel(job: "Job | None") -> None:
    """End ``job``'s child if it still runs (SIGTERM: the handler it inherited raises there, so a figure
    being written removes its temporary file), and reap it; nothing for a finished or inline job."""
    if job is None or job.pid is None:
        return
    import signal

    import time

    try:
        os.kill(job.pid, signal.SIGTERM)
        deadline = time.monotonic() + 2.0
        while os.waitpid(job.pid, os.WNOHANG) == (0, 0):
            if time.monotonic() > deadline:  # it did not leave: end it for good
                os.kill(job.pid, signal.SIGKILL)
                os.waitpid(job.pid, 0)
                break
            time.sleep(0.01)
    except OSError:
        pass
    _close_end(job.fd)
    job.pid = None


def start(fn, *args, **kwargs) -> Job:
    """Run ``fn(*args, **kwargs)`` in a forked child (or here, at once, without ``os.fork``); see :class:`Job`."""
    if not hasattr(os, "fork") or os.environ.get("OLLIE_MB_NO_FORK"):
        try:
            value = fn(*args, **kwargs)
        except Exception as exc:  # reported by wait(), as a child's failure would be
            return Job(None, None, exc)
        return Job(None, None, value=_plain(value))
    sys.stdout.flush()
    sys.stderr.flush()
    r, w = os.pipe()
    pid = _fork()
    if pid == 0:  # the child: do the job, report a failure on the pipe, never return into the caller
        os.close(r)
        _child(w, lambda: fn(*args, **kwargs))
    os.close(w)
    return Job(pid, r)


def _child(w: int, job) -> None:
    """A forked child's life: ``job()``'s value as JSON on ``w``, or its exception's message (exit 1, 130 for
    an interruption); SIGTERM (:func:`cancel`) raises, so a file being written is cleaned up.  Never returns."""
    code = 0
    try:
        import signal

        signal.signal(signal.SIGTERM, _leave)
        os.write(w, json.dumps(_plain(job())).encode("utf-8"))
    except BaseException as exc:  # noqa: BLE001 - everything ends the child, with its message
        code = 130 if isinstance(exc, KeyboardInterrupt) else 1
        try:
            os.write(w, f"{type(exc).__name__}: {exc}".encode("utf-8", "replace"))
        except OSError:
            pass
    finally:
        os._exit(code)


def _prepared_job(r_job: int, module: str, warm: str | None, context=_NO_CONTEXT):
    """In a :func:`prepare` child: import ``module`` (and call ``warm``: with ``context`` when one was given,
    its value then handed to the job as ``prepared=``), then run the job read from ``r_job`` (None when the
    pipe closes without one); an import failure is raised once the job came."""
    import importlib
    import pickle

    failed = None
    state = None
    try:
        mod = importlib.import_module(module)
        if warm:
            state = getattr(mod, warm)() if context is _NO_CONTEXT else getattr(mod, warm)(context)
    except Exception as exc:  # noqa: BLE001 - reported once the job came (the pipe stays open till then)
        failed = exc
    with os.fdopen(r_job, "rb") as f:
        data = f.read()
    if not data:
        return None
    if failed is not None:
        raise failed
    fn, args, kwargs = pickle.loads(data)
    if context is not _NO_CONTEXT:
        kwargs["prepared"] = state
    return fn(*args, **kwargs)


def _leave(signum, frame):
    raise SystemExit(143)


def _plain(value):
    """The job's value as JSON carries it (a path becomes its text)."""
    return str(value) if isinstance(value, os.PathLike) else value



class Prepared:
    """A forked child that imported a job's modules and waits for one job on a pipe (:func:`prepare`)."""

    def __init__(self, pid: int, w_job: int, r_result: int, module: str = "", warm: str | None = None,
                 context=_NO_CONTEXT):
        self.pid, self.w_job, self.r_result = pid, w_job, r_result
        self.module, self.warm, self.context = module, warm, context

    def _fallback(self, fn, args, kwargs) -> Job:
        if self.context is _NO_CONTEXT:
            return start(fn, *args, **kwargs)
        return start(_with_prepared, self.module, self.warm, self.context, fn, args, kwargs)

    def submit(self, fn, *args, **kwargs) -> Job:
        """Hand ``fn(*args, **kwargs)`` (picklable: a module-level function and plain data) to the waiting
        child; :func:`start` instead when that cannot be done (with a context: ``warm(context)`` first, there)."""
        import pickle

        if self.pid is None:
            return self._fallback(fn, args, kwargs)
        try:
            payload = pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
            _OPEN_ENDS.discard(self.w_job)
            with os.fdopen(self.w_job, "wb", closefd=True) as f:  # the child reads it all, then runs it
                self.w_job = None
                f.write(payload)
        except (pickle.PicklingError, TypeError, AttributeError, OSError):
            self.close()
            return self._fallback(fn, args, kwargs)
        job = Job(self.pid, self.r_result)
        self.pid = self.r_result = None
        return job

    def close(self) -> None:
        """Release an unused child: its job pipe closes, so it leaves once its imports are done (reaped
        here if it already has; else by init when this process ends: no wait, no signal race)."""
        for fd in (self.w_job, self.r_result):
            _close_end(fd)
        self.w_job = self.r_result = None
        if self.pid is not None:
            try:
                os.waitpid(self.pid, os.WNOHANG)
            except OSError:
                pass
            self.pid = None


def prepare(module: str, warm: str | None = None, context=_NO_CONTEXT) -> "Prepared | None":
    """Fork a child now that imports ``module`` (and calls its function ``warm``, e.g. matplotlib's
    import) and then waits for one job (:meth:`Prepared.submit`); None where there is no ``os.fork``.

    With ``context`` (an object of this process, inherited by the fork: nothing is pickled) the child
    calls ``warm(context)`` and hands what it returns to the job as the keyword ``prepared`` (the
    verifier: the schedule in, its problem and SciPy's integrators ready, while this process solves)."""
    if not hasattr(os, "fork") or os.environ.get("OLLIE_MB_NO_FORK"):
        return None
    sys.stdout.flush()
    sys.stderr.flush()
    r_job, w_job = os.pipe()
    r_res, w_res = os.pipe()
    pid = _fork()
    if pid == 0:  # the child: import, wait for the job (none: leave quietly), run it like start()'s child
        os.close(w_job)
        os.close(r_res)
        _child(w_res, lambda: _prepared_job(r_job, module, warm, context))
    os.close(r_job)
    os.close(w_res)
    _OPEN_ENDS.update((w_job, r_res))
    return Prepared(pid, w_job, r_res, module, warm, context)


def _with_prepared(module: str, warm: str, context, fn, args, kwargs):
    """A prepared job run without its prepared child: ``warm(context)`` here, then the job with it."""
    import importlib

    kwargs = dict(kwargs, prepared=getattr(importlib.import_module(module), warm)(context))
    return fn(*args, **kwargs)
