"""Shared test configuration.

Under CI (``CI=true``) hypothesis runs derandomized: the same examples every run, so a
submission's CI verdict is reproducible.  Local runs keep exploring new random examples,
and whatever they find is added to the tests as an explicit example.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    settings.load_profile("ci")


def pytest_addoption(parser):
    # tests/test_fuzz_inputs.py: every generated hostile input instead of a sample
    parser.addoption("--fuzz-full", action="store_true", default=False,
                     help="run every generated hostile input of test_fuzz_inputs.py (default: a sample)")


import functools  # noqa: E402

import pytest  # noqa: E402

PAPER_SCALE = 0.1
"""duration_scale of the session's pipeline run (the durations of Cases I–III and the validation runs x 0.1)."""


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """The results cache of the whole session lives in a temporary directory: the suite never reads or writes
    the user's cache (a cached result would hide the stage under test)."""
    d = tmp_path_factory.mktemp("ppmc-cache")
    old = os.environ.get("PPMC_VERIFY_CACHE_DIR")
    os.environ["PPMC_VERIFY_CACHE_DIR"] = str(d)
    yield d
    if old is None:
        os.environ.pop("PPMC_VERIFY_CACHE_DIR", None)
    else:
        os.environ["PPMC_VERIFY_CACHE_DIR"] = old


@functools.lru_cache(maxsize=None)
def paper_pipeline_run():
    """The paper's pipeline, once per test session (process): reduced durations, and without the critical-rate
    bisection (~1 min of synthesis, tested in test_critical_rate.py and in the committed full report)."""
    from ppmc_verify.pipeline.run import run_pipeline

    return run_pipeline(duration_scale=PAPER_SCALE, skip=("critical rates",), cache=False)


@pytest.fixture(scope="session")
def paper_run():
    """The session's :func:`paper_pipeline_run`."""
    return paper_pipeline_run()
