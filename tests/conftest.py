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
