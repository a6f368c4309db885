"""A fast path for ``ppmc-verify check-cert``: the exact check without building the Typer app.

Typer (0.29) coerces every parameter through pydantic, ~0.1-0.3 s of import before a
command runs -- more than the whole exact check of a certificate.  ``check-cert`` has a
fixed, tiny command line, so :func:`check_cert_fast` parses the usual forms itself and
calls the same command function; anything else (``--help``, an unknown option, two
files) returns None and the full Typer app handles it, with its usage messages.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path


def check_cert_fast(argv: Sequence[str]) -> int | None:
    """Run ``check-cert`` for ``argv`` (after the command name); None if not a plain form."""
    flags = {"--json": False, "--simulate": False, "--continuous": False, "--debug": False}
    files: list[str] = []
    after_dashes = False
    for a in argv:
        if not after_dashes and a == "--":
            after_dashes = True
        elif not after_dashes and a in flags:
            flags[a] = True
        elif not after_dashes and a.startswith("-") and a != "-":
            return None  # --help, a typo, a new option: the full app answers
        else:
            files.append(a)
    if len(files) != 1:
        return None
    from ._app import report_error
    from .certify import check_cert

    debug = flags["--debug"] or os.environ.get("PPMC_VERIFY_DEBUG", "") not in ("", "0")
    try:
        check_cert(file=Path(files[0]), gainset_file=None, pwa_file=None, simulate=flags["--simulate"],
                   continuous=flags["--continuous"], json_output=flags["--json"])
        return 0
    except SystemExit as exc:
        return int(exc.code or 0)
    except BaseException as exc:  # noqa: BLE001 - the same edge as the full app
        # the command ends with typer.Exit(code): a RuntimeError in typer 0.29, not a SystemExit
        code = getattr(exc, "exit_code", None)
        if type(exc).__name__ == "Exit" and isinstance(code, int):
            return code
        try:
            return report_error(exc, json_output=flags["--json"], debug=debug)
        except BaseException:  # noqa: BLE001
            sys.stderr.write(f"error: internal error: {type(exc).__name__}\n")
            return 3
