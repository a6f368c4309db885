"""Command-line interface: ``ppmc-verify check | derive | certify | check-cert | simulate | report | sweep``.

Each command lives in its own module and only presents a library result; the
library raises :class:`~ppmc_verify.errors.PpmcError` on bad input, which the
:func:`~ppmc_verify.cli._app.edge` decorator turns into one line and exit code 2.
"""

from __future__ import annotations

from . import cache, check, derive, certify, simulate, report, sweep  # noqa: F401  (register commands)
from ._app import app


def main() -> None:
    import sys

    if sys.argv[1:2] == ["check-cert"]:
        from ._fast import check_cert_fast

        code = check_cert_fast(sys.argv[2:])
        if code is not None:
            sys.exit(code)
    app()


__all__ = ["app", "main"]
