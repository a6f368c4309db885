"""Forked worker processes for the stages that do not depend on each other (the one place that forks).

:class:`Workers` is a small pool of processes started with ``fork`` (so a worker inherits the imported
modules and the compiled problems of its parent) with a serial fallback: where processes cannot be
made (no ``fork`` on the platform, a sandbox) or a worker breaks, :meth:`Task.result` runs the same
function in this process.  A task therefore always gives the result of ``fn(*args)`` -- the workers
change when the work is done, never what it gives.  Tasks must be top-level functions with picklable
arguments and results (results come back through the pool's pipe; nothing is stored).
"""

from __future__ import annotations

import os
import pickle
from concurrent.futures import BrokenExecutor
from collections.abc import Callable, Sequence
from typing import Any

WORKERS_ENV = "PPMC_VERIFY_WORKERS"
"""Environment variable: the number of worker processes (0: none, everything in this process)."""


def default_workers() -> int:
    """Worker processes to use: ``PPMC_VERIFY_WORKERS`` if set, else min(2, cores)."""
    env = os.environ.get(WORKERS_ENV, "").strip()
    if env.isdigit():
        return int(env)
    return max(1, min(2, os.cpu_count() or 1))


class Task:
    """The result of one ``fn(*args)``: from a worker when it ran there, else computed here on :meth:`result`."""

    def __init__(self, fn: Callable[..., Any], args: tuple[Any, ...], future: Any = None,
                 idle: list[Callable[[], Any]] | None = None) -> None:
        self._fn, self._args, self._future = fn, args, future
        self._idle = idle if idle is not None else []
        self._done = False
        self._value: Any = None

    @classmethod
    def of(cls, value: Any) -> "Task":
        """A task already done with ``value`` (a result taken from the results cache)."""
        t = cls(_noop, ())
        t._done, t._value = True, value
        return t

    def done(self) -> bool:
        """True when :meth:`result` will not wait (a finished worker task, or a result already taken)."""
        return self._done or (self._future is not None and self._future.done())

    def result(self) -> Any:
        """``fn(*args)``; an exception of ``fn`` is raised here (with the worker's traceback as its cause)."""
        if not self._done:
            fut, self._future = self._future, None
            value: Any = _MISSING
            if fut is not None:
                if self._idle and not fut.done():
                    _run_idle(self._idle)  # this process would only wait: do the work given for that now
                try:
                    value = fut.result()
                except (BrokenExecutor, pickle.PicklingError):  # the worker, not the work, failed: redo it here
                    value = _MISSING
            self._value = self._fn(*self._args) if value is _MISSING else value
            self._done = True
        return self._value


_MISSING = object()


class Workers:
    """At most ``n`` forked worker processes (``n = 0``: none; every task runs in this process on demand).

    ``idle``: callables run once each, in this process, the first time it would wait for a worker's result (work
    that is needed later and would otherwise cost wall time, e.g. an import the presentation needs); an exception
    of one is ignored, since it only moves work that is done again where it is needed.
    """

    def __init__(self, n: int | None = None, idle: Sequence[Callable[[], Any]] = ()) -> None:
        self.n = default_workers() if n is None else max(0, int(n))
        self._idle: list[Callable[[], Any]] = list(idle)
        self._pool: Any = None
        if self.n > 0:
            import concurrent.futures as cf
            import multiprocessing as mp

            if "fork" in mp.get_all_start_methods():
                try:
                    self._pool = cf.ProcessPoolExecutor(max_workers=self.n, mp_context=mp.get_context("fork"))
                    for f in [self._pool.submit(_noop) for _ in range(self.n)]:
                        f.result()  # fork now, before the heavy imports and solvers have run in this process
                except Exception:  # no processes here: serial fallback
                    self.close()

    @property
    def parallel(self) -> bool:
        return self._pool is not None

    def submit(self, fn: Callable[..., Any], *args: Any) -> Task:
        """Start ``fn(*args)`` in a worker (or defer it to :meth:`Task.result` when there is none)."""
        fut = None
        if self._pool is not None:
            try:
                fut = self._pool.submit(fn, *args)
            except Exception:  # a broken pool: this task and the next ones run here
                self.close()
        return Task(fn, args, fut, self._idle)

    def then(self, first: Task, fn: Callable[..., Any], *args: Any) -> Task:
        """``fn(first.result(), *args)``, started in a worker as soon as ``first`` is done (no round trip through
        this process's stage order); here on :meth:`Task.result` when there are no workers."""
        import concurrent.futures as cf

        fallback = Task(_apply, (fn, first, args), idle=self._idle)
        if first._done and self._pool is not None:  # a cached first result: start fn now
            return self.submit(fn, first.result(), *args)
        if self._pool is None or first._future is None:
            return fallback
        outer: cf.Future = cf.Future()
        pool = self._pool

        def started(f: Any) -> None:
            try:
                inner = pool.submit(fn, f.result(), *args)
            except BaseException:  # first failed, or the pool is gone: Task.result decides here
                outer.set_exception(BrokenExecutor("chained task not started"))
                return
            inner.add_done_callback(lambda g: _copy(g, outer))

        first._future.add_done_callback(started)
        fallback._future = outer
        return fallback

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> "Workers":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _apply(fn: Callable[..., Any], first: Task, args: tuple[Any, ...]) -> Any:
    return fn(first.result(), *args)


def _copy(src: Any, dst: Any) -> None:
    if src.cancelled():
        dst.set_exception(BrokenExecutor("chained task cancelled"))
    elif src.exception() is not None:
        dst.set_exception(src.exception())
    else:
        dst.set_result(src.result())


def _run_idle(idle: list[Callable[[], Any]]) -> None:
    while idle:
        job = idle.pop(0)
        try:
            job()
        except Exception:  # noqa: BLE001 -- see Workers: the work is done again where it is needed
            pass


def _noop() -> None:
    """Makes a worker process start (fork) now."""


__all__ = ["Task", "Workers", "WORKERS_ENV", "default_workers"]
