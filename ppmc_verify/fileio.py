"""Atomic output files: nothing is overwritten without ``force``, nothing is left half-written."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from ppmc_verify.errors import InputError, OutputExistsError


def check_writable(paths: Iterable[str | Path], *, force: bool) -> None:
    """Refuse before any work is done if an output exists and ``force`` is false."""
    for p in paths:
        path = Path(p)
        if path.is_dir():
            raise InputError(f"output '{path}' is a directory; give a file name")
        if path.exists() and not force:
            raise OutputExistsError(f"output '{path}' exists; pass --force to replace it")


def atomic_write(path: str | Path, data: bytes | str, *, force: bool = False) -> Path:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``.

    Raises
    ------
    OutputExistsError
        If ``path`` exists and ``force`` is false.
    """
    path = Path(path)
    check_writable([path], force=force)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        # mkstemp creates 0600; an output file gets the permissions a plain open() would give
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def read_text_file(path: str | Path, *, what: str, error: type[InputError] = InputError) -> str:
    """The UTF-8 text of a user file; every failure is one ``error`` naming the file.

    ``what`` names the kind of file in the message ("gain set", "scenario", ...).
    """
    p = Path(path)
    try:
        return p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise error(f"{what} file '{p}' does not exist") from None
    except IsADirectoryError:
        raise error(f"{what} file '{p}' is a directory, not a file") from None
    except UnicodeDecodeError:
        raise error(f"{p}: not a UTF-8 text file") from None
    except OSError as exc:
        raise error(f"{what} file '{p}' cannot be read ({exc.strerror})") from None


def parse_toml(text: str, *, source: str, error: type[InputError] = InputError) -> dict:
    """Parse TOML text; a syntax error is one ``error`` naming ``source`` and the position."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML ({exc})") from None
