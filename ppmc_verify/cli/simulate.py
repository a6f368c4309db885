"""`ppmc-verify simulate`."""

from __future__ import annotations

from ._app import app  # noqa: F401
