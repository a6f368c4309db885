"""Shared test configuration.

Under CI (``CI=true``) hypothesis runs derandomized: the same examples every run, so a
submission's CI verdict is reproducible.  Local runs keep exploring new random examples,
and whatever they find is added to the tests as an explicit example.
"""

from __future__ import annotations

import os
import sys

from hypothesis import settings

# The project's machines set PYTHONDONTWRITEBYTECODE=1: then every xdist worker and every CLI process a test starts
# compiles the package again and pytest rewrites every test module's asserts again (on a clean clone ~11 s of CPU
# per worker for the collection alone).  The suite writes the caches once, into the gitignored __pycache__
# directories, and every later process of the run reads them (benchmarks/README.md, issue 24, sixth round).
sys.dont_write_bytecode = False
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    settings.load_profile("ci")


def pytest_addoption(parser):
    # tests/test_fuzz_inputs.py: every generated hostile input instead of a sample
    parser.addoption("--fuzz-full", action="store_true", default=False,
                     help="run every generated hostile input of test_fuzz_inputs.py (default: a sample)")


import contextlib  # noqa: E402
import functools  # noqa: E402

import pytest  # noqa: E402

# -- Two workers (pytest-xdist, ``-n 2 --dist loadgroup`` in pyproject.toml's addopts) -------------------------------
# The suite is one process's work on one core otherwise: the second core idles while the session pipeline, the CLI
# round trips and the bisections run one after another.  Each xdist worker is a fresh interpreter with its own
# session fixtures, so the tests are grouped: every file that reads the session's pipeline run or the shared
# analyses (found by name in its source) is one group, "session", which one worker takes first and computes once;
# every other file is its own group, so module-scoped fixtures are computed once as well.
_SESSION_NAMES = ("paper_run", "paper_pipeline_run", "session_run", "session_report", "session_html",
                  "shared_analyses", "shared_sampled_analyses", "from test_report import")


@functools.lru_cache(maxsize=None)
def _reads_the_session(path: str) -> bool:
    from pathlib import Path

    text = Path(path).read_text(encoding="utf-8")
    return any(name in text for name in _SESSION_NAMES)


def pytest_collection_modifyitems(config, items):
    def group(item) -> str:
        path = str(item.path)
        return "session" if _reads_the_session(path) else path

    for item in items:
        item.add_marker(pytest.mark.xdist_group(group(item)))
    # the session group is the longest unit of work: handed out first, it overlaps everything else
    items.sort(key=lambda item: group(item) != "session")


def pytest_configure(config):
    # execnet starts each xdist worker with COLUMNS=80 and LINES=24 in its environment; the CLI reads COLUMNS as the
    # width to lay out for, so in-process CLI tests would see a terminal of 80 columns that a serial run has not.
    if os.environ.get("PYTEST_XDIST_WORKER"):
        for name in ("COLUMNS", "LINES"):
            if os.environ.get(name) in ("80", "24"):
                os.environ.pop(name, None)


def pytest_xdist_auto_num_workers(config):
    """``-n auto``: at most 2 workers -- each one more recomputes the session fixtures of the groups it takes."""
    return min(2, os.cpu_count() or 1)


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


@pytest.fixture(autouse=True)
def _private_cache_per_test(_private_cache, monkeypatch):
    """Each test its own (empty) results cache under the session's: a result one test stored never stands in for a
    stage another test runs or breaks on purpose."""
    d = _private_cache / os.environ.get("PYTEST_CURRENT_TEST", "t").split(" ")[0].replace("/", "_").replace(":", "_")[-120:]
    monkeypatch.setenv("PPMC_VERIFY_CACHE_DIR", str(d))
    yield d


DELETE = object()
"""The value for :func:`edited_at` that removes the entry."""


def edited_at(doc: dict, dotted: "str | tuple", value: object) -> dict:
    """A deep copy of ``doc`` with the entry at the dotted path ``a.b.c`` set to ``value`` (:data:`DELETE`: removed):
    a hostile or changed input built from a valid one.  A tuple path gives the keys as they are (an int indexes a
    list: ``("cells", 4, "radius")``)."""
    import copy

    out = copy.deepcopy(doc)
    *path, last = dotted.split(".") if isinstance(dotted, str) else dotted
    node = out
    for k in path:
        node = node[k]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return out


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


_SHARED_ANALYSES: dict = {}


@contextlib.contextmanager
def shared_sampled_analyses():
    """Within the block, :func:`~ppmc_verify.sampled.analysis.analyse_sampled` and
    :func:`~ppmc_verify.sampled.performance.analyse_performance` (~5-7 s each for the paper's gain set) are computed
    once per session for each distinct input -- the gain set's SHA-256, the options and every keyword -- and every
    later call gets a deep copy of that result.  Both are deterministic functions of exactly those inputs, so a test
    of what a command does with their results (the CLI's files, JSON, exit codes, bindings) sees what it would see
    without it.  Opt-in, for such tests only: never for a test of the analyses themselves, nor for one that patches
    their internals or compares two computations."""
    import copy

    import ppmc_verify.sampled.analysis as analysis
    import ppmc_verify.sampled.performance as performance

    def shared(name, fn):
        def call(gs, opts=None, **kw):
            key = (name, gs.sha256(), repr(opts), repr(sorted(kw.items())))
            if key not in _SHARED_ANALYSES:
                _SHARED_ANALYSES[key] = fn(gs, opts, **kw)
            return copy.deepcopy(_SHARED_ANALYSES[key])

        return call

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(analysis, "analyse_sampled", shared("sampled", analysis.analyse_sampled))
        mp.setattr(performance, "analyse_performance", shared("performance", performance.analyse_performance))
        yield


@pytest.fixture
def shared_analyses():
    """:func:`shared_sampled_analyses` for one test."""
    with shared_sampled_analyses():
        yield


def cli_in_process(*args: str, cwd=None, env: dict | None = None):
    """``ppmc-verify ARGS`` in this process, as the console script runs it: :func:`ppmc_verify.cli.main` (with
    check-cert's fast path) reading ``sys.argv``, under Click's runner, which captures stdout and stderr apart and
    turns SystemExit into the exit code.  A :class:`subprocess.CompletedProcess` (``returncode``, ``stdout``,
    ``stderr``), so that a test written for a fresh interpreter reads it unchanged.  For the properties of what the
    command prints and exits with; a test of hangs, time limits, signals or imports needs a real process."""
    import subprocess
    import sys

    from click.testing import CliRunner

    from ppmc_verify.cli import main

    class Entry:  # the runner calls .main(args=...); the entry point reads sys.argv
        name = "ppmc-verify"

        def main(self, args, **kw):
            old = sys.argv
            sys.argv = ["ppmc-verify", *args]
            try:
                main()
            finally:
                sys.argv = old

    with contextlib.chdir(cwd or os.getcwd()):
        res = CliRunner().invoke(Entry(), list(args), env=env, catch_exceptions=False)  # type: ignore[arg-type]
    return subprocess.CompletedProcess(list(args), res.exit_code, res.stdout, res.stderr)
