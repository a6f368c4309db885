"""Executors for sweeps and campaigns: in-process, local processes, Dask distributed.

An executor runs a picklable function over a list of tasks and yields the
results **as they complete** (in any order).  The sweep stage never relies on
the order: every task carries the ids of its points and every point its own
seed, so a result never depends on which worker ran it or when
(:mod:`ppmc_verify.sweep.run`).  That is what makes the three executors give
identical tables for the same spec.

* :class:`SerialExecutor` -- in the calling process (``workers = 1``); used by
  tests that count evaluator calls.
* :class:`LocalExecutor` -- :class:`concurrent.futures.ProcessPoolExecutor`
  with all cores by default.
* :class:`DaskExecutor` -- a Dask ``distributed`` scheduler at
  ``tcp://HOST:PORT`` (the optional ``dask`` extra, imported lazily).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

from ppmc_verify.errors import InputError, PpmcError


class ExecutorError(PpmcError, RuntimeError):
    """The executor itself failed (a worker died, a task could not be shipped).

    Not a verdict: the points finished so far are on disk and a rerun resumes.
    """


def _raise_executor_error(exc: BaseException, where: str) -> None:
    if isinstance(exc, PpmcError):
        raise exc
    text = str(exc).strip().splitlines()
    raise ExecutorError(
        f"{where}: {type(exc).__name__}: {text[0] if text else ''} -- the finished points are kept; run again to resume"
    ) from exc


class Executor(Protocol):
    """What the sweep needs from an executor."""

    workers: int
    description: str

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` for every task, in completion order."""
        ...

    def close(self) -> None:
        """Release workers (and cancel outstanding work)."""
        ...


class SerialExecutor:
    """Run every task in the calling process, in order."""

    workers = 1
    description = "serial (in-process)"

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        for task in tasks:
            yield fn(task)

    def close(self) -> None:
        return None

    def __enter__(self) -> "SerialExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def default_workers() -> int:
    """All cores this process may use (``os.sched_getaffinity`` where available)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group: only the parent handles it (it keeps what
    # is on disk and shuts the pool down); workers would otherwise print tracebacks.
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalExecutor:
    """A local process pool (:class:`concurrent.futures.ProcessPoolExecutor`).

    Parameters
    ----------
    workers
        Number of processes; ``None`` uses all cores.  ``1`` still uses one
        worker process (so timings of 1 vs 2 workers compare like with like).
    max_in_flight
        Tasks submitted ahead of completion, per worker; bounds memory for
        large sweeps.
    """

    def __init__(self, workers: int | None = None, *, max_in_flight: int = 4) -> None:
        if workers is not None and (not isinstance(workers, int) or workers < 1):
            raise InputError(f"--workers = {workers!r}: must be an integer >= 1")
        self.workers = workers or default_workers()
        self.description = f"local processes ({self.workers})"
        self._max_in_flight = max(1, max_in_flight) * self.workers
        self._pool: Any = None
        import multiprocessing as mp

        self._fork = "fork" in mp.get_all_start_methods()

    def _get_pool(self) -> Any:
        if self._pool is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            # fork is cheap and keeps imported modules (numpy, cvxpy) warm; fall back where absent.
            methods = mp.get_all_start_methods()
            ctx = mp.get_context("fork" if "fork" in methods else None)
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_worker_init)
        return self._pool

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` in completion order.

        With the ``fork`` start method the first task runs in this process before the
        pool is forked, so the workers inherit whatever it cached (the compiled LMI
        problems, the generated control laws) instead of each building it again.
        """
        from concurrent.futures import FIRST_COMPLETED, wait

        it = iter(tasks)
        if self._pool is None and self._fork:
            try:
                first = next(it)
            except StopIteration:
                return
            yield fn(first)
        pool = self._get_pool()
        pending: set[Any] = set()
        try:
            while True:
                while len(pending) < self._max_in_flight:
                    try:
                        task = next(it)
                    except StopIteration:
                        break
                    try:
                        pending.add(pool.submit(fn, task))
                    except Exception as exc:  # noqa: BLE001 - BrokenProcessPool: a worker died meanwhile
                        _raise_executor_error(exc, "local worker")
                if not pending:
                    return
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    try:
                        result = fut.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. BrokenProcessPool when a worker is killed
                        _raise_executor_error(exc, "local worker")
                    yield result
        finally:
            for fut in pending:
                fut.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> "LocalExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DaskExecutor:
    """Tasks on a Dask ``distributed`` cluster.

    Parameters
    ----------
    scheduler
        Address ``tcp://HOST:PORT`` of a running scheduler, or an existing
        ``distributed.Client``.

    Raises
    ------
    InputError
        If Dask is not installed (``pip install 'ppmc-verify[dask]'``), the
        address is malformed or the scheduler cannot be reached.
    """

    def __init__(self, scheduler: Any, *, timeout: float = 10.0) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise InputError(
                "--scheduler needs Dask distributed, which is not installed; pip install 'ppmc-verify[dask]'"
            ) from None
        self._own = False
        if isinstance(scheduler, str):
            if not scheduler.startswith(("tcp://", "tls://", "inproc://")) or ":" not in scheduler.split("://", 1)[1]:
                raise InputError(f"--scheduler = {scheduler!r}: must be an address tcp://HOST:PORT")
            try:
                self._client = Client(scheduler, timeout=timeout, set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise InputError(f"--scheduler = {scheduler!r}: cannot connect to the Dask scheduler ({exc})") from None
            self._own = True
            address = scheduler
        else:
            self._client = scheduler
            address = getattr(scheduler.scheduler, "address", "client")
        n = len(self._client.scheduler_info().get("workers", {}))
        self.workers = max(1, n)
        self.description = f"dask {address} ({n} workers)"

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        from distributed import as_completed

        task_list = list(tasks)
        if not task_list:
            return
        # pure=False: equal tasks are still distinct work items (no result caching across calls).
        futures = self._client.map(fn, task_list, pure=False)
        try:
            for fut in as_completed(futures, loop=self._client.loop):
                try:
                    result = fut.result()
                except Exception as exc:  # noqa: BLE001 - KilledWorker, a worker without ppmc_verify, ...
                    _raise_executor_error(exc, "dask task")
                yield result
        finally:
            self._client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        if self._own:
            self._client.close()

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_executor(*, workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor of the CLI options: Dask if ``scheduler``, else local processes.

    ``workers = 1`` without a scheduler runs in-process (no pool start-up).
    """
    if scheduler:
        if workers is not None:
            raise InputError("--workers and --scheduler exclude each other; the Dask cluster decides its workers")
        return DaskExecutor(scheduler)
    if workers == 1:
        return SerialExecutor()
    return LocalExecutor(workers)


__all__ = ["ExecutorError", "Executor", "SerialExecutor", "LocalExecutor", "DaskExecutor", "make_executor", "default_workers"]
