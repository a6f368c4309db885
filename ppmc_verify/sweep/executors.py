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


def _die_with_parent(parent: int) -> None:
    """Make this worker process end when its parent does (even after a SIGKILL of the parent).

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``; everywhere: a daemon thread that watches
    ``os.getppid()`` (a worker re-parented to init has lost its sweep) -- the 90-140 MB of a
    worker must not outlive the command that started it.
    """
    import signal
    import threading

    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        import time

        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="ppmc-parent-watch", daemon=True).start()


def _worker_init(parent: int | None = None) -> None:
    # Ctrl-C goes to the whole process group: only the parent handles it (it keeps what
    # is on disk and shuts the pool down); workers would otherwise print tracebacks.
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if parent is not None:
        _die_with_parent(parent)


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
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_worker_init,
                                             initargs=(os.getpid(),))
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


def parse_scheduler_address(address: str) -> tuple[str, str, int]:
    """``(protocol, host, port)`` of ``tcp://HOST:PORT`` (or ``tls://``); one InputError otherwise.

    Checked before a Dask client is made: a malformed address would otherwise be a
    traceback followed by a connection attempt that waits for its timeout.
    """
    import re

    if not isinstance(address, str) or len(address) > 300 or any(ord(c) < 33 for c in address):
        raise InputError(f"--scheduler = {str(address)[:80]!r}: must be an address tcp://HOST:PORT")
    m = re.fullmatch(r"(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.\-]+):(\d{1,5})", address)
    if not m:
        raise InputError(f"--scheduler = {address!r}: must be an address tcp://HOST:PORT (HOST a name or an IP, PORT 1-65535)")
    port = int(m.group(3))
    if not 1 <= port <= 65535:
        raise InputError(f"--scheduler = {address!r}: port {port} is not in 1..65535")
    return m.group(1), m.group(2).strip("[]"), port


#: Seconds a Dask sweep waits without any worker (none at the start, or the last one lost)
#: before it stops with a message (the finished points are journaled; a rerun resumes).
DASK_NO_WORKER_TIMEOUT = 60.0


class DaskExecutor:
    """Tasks on a Dask ``distributed`` cluster.

    Parameters
    ----------
    scheduler
        Address ``tcp://HOST:PORT`` of a running scheduler, or an existing
        ``distributed.Client``.
    no_worker_timeout
        Seconds without any worker after which :meth:`imap_unordered` raises
        :class:`ExecutorError` (default :data:`DASK_NO_WORKER_TIMEOUT`).

    Raises
    ------
    InputError
        If Dask is not installed (``pip install 'ppmc-verify[dask]'``), the
        address is malformed or the scheduler cannot be reached.
    """

    def __init__(self, scheduler: Any, *, timeout: float = 10.0, no_worker_timeout: float | None = None,
                 max_in_flight: int = 4) -> None:
        if isinstance(scheduler, str):
            parse_scheduler_address(scheduler)  # before importing Dask or connecting
        try:
            from distributed import Client
        except ImportError:
            raise InputError(
                "--scheduler needs Dask distributed, which is not installed; pip install 'ppmc-verify[dask]'"
            ) from None
        self._own = False
        self.no_worker_timeout = DASK_NO_WORKER_TIMEOUT if no_worker_timeout is None else float(no_worker_timeout)
        self._max_in_flight = max(1, max_in_flight)
        if isinstance(scheduler, str):
            try:
                self._client = Client(scheduler, timeout=timeout, set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise InputError(f"--scheduler = {scheduler!r}: cannot connect to the Dask scheduler ({exc})") from None
            self._own = True
            address = scheduler
        else:
            self._client = scheduler
            address = getattr(scheduler.scheduler, "address", "client")
        self.address = address
        n = self._n_workers()
        self.workers = max(1, n)
        self.description = f"dask {address} ({n} workers)"

    def _n_workers(self) -> int:
        try:
            return len(self._client.scheduler_info().get("workers", {}))
        except Exception:  # noqa: BLE001 - a lost scheduler: no workers
            return 0

    def _no_worker_error(self, waited: float) -> ExecutorError:
        return ExecutorError(
            f"no Dask worker for {waited:.0f} s at {self.address}; the sweep is journaled -- start a worker "
            "(dask worker ADDRESS) and resume with the same command"
        )

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` in completion order, a bounded number of tasks in flight.

        Waits in short steps; when the cluster has had no worker for ``no_worker_timeout``
        seconds (none at the start, or the last one lost), raises :class:`ExecutorError`
        with the message to resume -- a sweep never waits forever in silence.
        """
        import threading
        import time

        it = iter(tasks)
        pending: set[Any] = set()
        limit = self._max_in_flight * max(1, self._n_workers())
        no_worker_since: float | None = None
        finished = threading.Event()  # set by the client's loop whenever a future completes
        step = min(1.0, max(0.05, self.no_worker_timeout / 4))
        try:
            while True:
                while len(pending) < limit:
                    try:
                        task = next(it)
                    except StopIteration:
                        break
                    # pure=False: equal tasks are still distinct work items (no result caching across calls).
                    fut = self._client.submit(fn, task, pure=False)
                    fut.add_done_callback(lambda _f: finished.set())
                    pending.add(fut)
                if not pending:
                    return
                finished.clear()  # cleared before looking: a completion after the look still wakes the wait
                done = {f for f in pending if f.done()}
                if not done:
                    finished.wait(step)
                    done = {f for f in pending if f.done()}
                if not done:
                    if self._n_workers() == 0:
                        now = time.monotonic()
                        no_worker_since = no_worker_since or now
                        if now - no_worker_since >= self.no_worker_timeout:
                            raise self._no_worker_error(now - no_worker_since)
                    else:
                        no_worker_since = None
                    continue
                no_worker_since = None
                for fut in done:
                    pending.discard(fut)
                    try:
                        result = fut.result()
                    except Exception as exc:  # noqa: BLE001 - KilledWorker, a worker without ppmc_verify, ...
                        _raise_executor_error(exc, "dask task")
                    yield result
        finally:
            if pending:
                try:
                    self._client.cancel(list(pending))
                except Exception:  # noqa: BLE001 - the scheduler may be gone
                    pass

    def close(self) -> None:
        if self._own:
            try:
                self._client.close(timeout=5)
            except Exception:  # noqa: BLE001 - closing a client of a lost scheduler
                pass

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_executor(*, workers: int | None = None, scheduler: str | None = None,
                  no_worker_timeout: float | None = None) -> Executor:
    """The executor of the CLI options: Dask if ``scheduler``, else local processes.

    ``workers = 1`` without a scheduler runs in-process (no pool start-up).
    """
    if scheduler:
        if workers is not None:
            raise InputError("--workers and --scheduler exclude each other; the Dask cluster decides its workers")
        return DaskExecutor(scheduler, no_worker_timeout=no_worker_timeout)
    if workers == 1:
        return SerialExecutor()
    return LocalExecutor(workers)


__all__ = ["ExecutorError", "Executor", "SerialExecutor", "LocalExecutor", "DaskExecutor", "make_executor", "default_workers",
           "parse_scheduler_address", "DASK_NO_WORKER_TIMEOUT"]
