"""Work given to the pipeline's workers as ``idle`` (pipeline/workers.py): run once, in this process, the first
time it would wait for a worker -- never when nothing is waited for, never twice, and a failing job changes no
result.  (`report` gives it WeasyPrint's import when a PDF is written.)"""

from __future__ import annotations

import os
import time

import pytest

from ppmc_verify.pipeline.workers import Workers


def _slow(x: float) -> tuple[float, int]:
    time.sleep(x)
    return x, os.getpid()


def test_idle_work_runs_once_while_waiting_for_a_worker() -> None:
    calls: list[tuple[str, int, float]] = []
    with Workers(1, idle=[lambda: calls.append(("idle", os.getpid(), time.monotonic()))]) as pool:
        if not pool.parallel:
            pytest.skip("no forked workers on this platform")
        t0 = time.monotonic()
        a, b = pool.submit(_slow, 0.4), pool.submit(_slow, 0.2)
        va = a.result()
        t1 = time.monotonic()
        vb = b.result()
    assert va[0] == 0.4 and vb[0] == 0.2 and va[1] != os.getpid()  # the results come from the worker
    assert len(calls) == 1 and calls[0][1] == os.getpid()  # once, in this process
    assert t0 <= calls[0][2] <= t1  # during the first wait, before its result


def test_no_idle_work_when_nothing_is_waited_for() -> None:
    calls: list[int] = []
    with Workers(0, idle=[lambda: calls.append(1)]) as pool:  # no workers: the task runs here, nothing to wait for
        assert pool.submit(_slow, 0.0).result()[1] == os.getpid()
    assert calls == []
    with Workers(1, idle=[lambda: calls.append(1)]) as pool:
        t = pool.submit(_slow, 0.0)
        deadline = time.monotonic() + 30
        while not t.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        t.result()  # already done: no wait
    assert calls == []


def test_a_failing_idle_job_changes_no_result() -> None:
    calls: list[int] = []

    def boom() -> None:
        raise RuntimeError("preload failed")

    with Workers(1, idle=[boom, lambda: calls.append(1)]) as pool:
        if not pool.parallel:
            pytest.skip("no forked workers on this platform")
        assert pool.submit(_slow, 0.3).result()[0] == 0.3
    assert calls == [1]  # the next job still ran
