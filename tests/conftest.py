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
