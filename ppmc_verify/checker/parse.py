"""Reading hostile certificate files: one read, documented limits, one-line refusals.

Every refusal is a :class:`~ppmc_verify.errors.CertificateFormatError` (the CLI prints its one
line and exits with 2).  The limits bound the checker's work (exact arithmetic grows with the
digits and the dimension); ``benchmarks/bench_checker.py`` measures the time at the limits and
``docs/certificate-format.md`` states them.
"""

from __future__ import annotations

import json
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

from ppmc_verify.checker.exact import Matrix
from ppmc_verify.errors import CertificateFormatError

MAX_FILE_BYTES = 1_000_000
"""Largest certificate or system file read (bytes)."""
MAX_N = 8
"""Largest state dimension n of a PWA system (the PPMC loop has n = 3)."""
MAX_MODES = 16
"""Most modes of a PWA system."""
MAX_ROWS = 16
"""Most rows of one mode's E (region) or F (Lyapunov factor) matrix."""
MAX_DIGITS = 100
"""Most decimal digits of one number (numerator and denominator each)."""
MAX_NAME = 64
"""Longest mode / system name (characters, printable only)."""
MAX_PATH_SHOWN = 240
"""Longest file path a message shows whole (a name is cut at 80; a path's end is the file's name)."""

_DIGIT_CAP = 10 ** MAX_DIGITS
LIMITS = {"file_bytes": MAX_FILE_BYTES, "n": MAX_N, "modes": MAX_MODES, "rows": MAX_ROWS,
          "digits": MAX_DIGITS, "name_chars": MAX_NAME}

_RATIONAL = re.compile(r"([+-]?)(\d+)(?:\.(\d+)|/(\d+))?")  # "p/q" or "d.ddd" (not both: "1.5/3" is refused)


def safe(text: Any, limit: int = 80) -> str:
    """``text`` for a terminal: backslashes and every non-printable character escaped, long strings cut.

    Names come from files; printed raw, an escape sequence could rewrite the visible verdict.
    """
    s = str(text)
    parts = []
    for c in s[:limit]:
        if c == "\\":
            parts.append("\\\\")
        elif c.isprintable():
            parts.append(c)
        else:
            parts.append(c.encode("unicode_escape").decode("ascii"))
    return "".join(parts) + ("..." if len(s) > limit else "")


def safe_path(path: Any) -> str:
    """A file path for a message: :func:`safe`, cut only past :data:`MAX_PATH_SHOWN` (its end is the file's name)."""
    return safe(path, MAX_PATH_SHOWN)


def frac(x: Any, where: str = "value") -> Fraction:
    """An exact rational from a JSON number or a ``"p/q"`` / ``"d.ddd"`` string (never evaluated as code).

    Strings: ``[+-]digits[.digits]`` or ``[+-]digits/digits``, at most :data:`MAX_DIGITS` digits per part, no
    exponent (``"1e999999999"`` would be a denial of service).  JSON floats are binary64 values
    (read exactly as such) and count by their exact rational: numerator and denominator at most
    :data:`MAX_DIGITS` digits each, like every other number; JSON integers are exact.
    """
    if isinstance(x, bool) or not isinstance(x, (int, float, str)):
        raise CertificateFormatError(f"{where} = {safe(repr(x), 40)}: must be a number or a 'p/q' string")
    if isinstance(x, str):
        m = _RATIONAL.fullmatch(x.strip())
        if not m:
            raise CertificateFormatError(f"{where} = {safe(repr(x), 40)}: not a rational 'p/q' string")
        if any(g is not None and len(g) > MAX_DIGITS for g in m.groups()[1:]):
            raise CertificateFormatError(f"{where}: more than {MAX_DIGITS} digits (limit)")
        if m.group(4) is not None and int(m.group(4)) == 0:
            raise CertificateFormatError(f"{where} = {safe(repr(x), 40)}: zero denominator")
    elif isinstance(x, int) and len(str(abs(x))) > MAX_DIGITS:
        raise CertificateFormatError(f"{where}: more than {MAX_DIGITS} digits (limit)")
    try:
        q = Fraction(x)
    except (ValueError, ZeroDivisionError, OverflowError):
        raise CertificateFormatError(f"{where} = {safe(repr(x), 40)}: not a finite rational ('p/q')") from None
    if isinstance(x, float) and (abs(q.numerator) >= _DIGIT_CAP or q.denominator >= _DIGIT_CAP):
        # a binary64 value is the rational m 2^e: 1e300 has 301 digits, 1e-300 a 301-digit denominator
        raise CertificateFormatError(f"{where} = {x!r}: as an exact rational this float has more than {MAX_DIGITS} "
                                     "digits (limit; |x| about 1e-84 .. 1e100, or write 'p/q')")
    return q


def fmatrix(rows: Any, where: str, *, max_rows: int | None = None, max_cols: int | None = None) -> Matrix:
    """An exact matrix (list of equal-length rows)."""
    if not isinstance(rows, list) or not all(isinstance(r, list) for r in rows):
        raise CertificateFormatError(f"{where}: must be a matrix (list of rows)")
    if rows and len({len(r) for r in rows}) != 1:
        raise CertificateFormatError(f"{where}: rows of unequal length")
    if max_rows is not None and len(rows) > max_rows:
        raise CertificateFormatError(f"{where}: {len(rows)} rows, more than the limit {max_rows}")
    if max_cols is not None and rows and len(rows[0]) > max_cols:
        raise CertificateFormatError(f"{where}: {len(rows[0])} columns, more than the limit {max_cols}")
    return [[frac(x, f"{where}[{i}][{j}]") for j, x in enumerate(r)] for i, r in enumerate(rows)]


def name(x: Any, where: str) -> str:
    """A printable name of at most :data:`MAX_NAME` characters."""
    if not isinstance(x, str) or not x or len(x) > MAX_NAME or not x.isprintable():
        raise CertificateFormatError(f"{where} = {safe(repr(x), 40)}: must be a non-empty printable string "
                                     f"of at most {MAX_NAME} characters")
    return x


# ---------------------------------------------------------------- JSON
def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise CertificateFormatError(f"duplicate key {safe(repr(k), 40)} in one JSON object")
        out[k] = v
    return out


def _int(s: str) -> int:
    if len(s.lstrip("-")) > MAX_DIGITS:
        raise CertificateFormatError(f"a JSON integer has more than {MAX_DIGITS} digits (limit)")
    return int(s)


def _float(s: str) -> float:
    if len(s) > MAX_DIGITS + 8:
        raise CertificateFormatError(f"a JSON number has more than {MAX_DIGITS} digits (limit)")
    v = float(s)
    if v in (float("inf"), float("-inf")):
        raise CertificateFormatError(f"JSON number {safe(s, 40)} is outside the binary64 range")
    if v == 0.0 and any(c in "123456789" for c in s.split("e")[0].split("E")[0]):
        raise CertificateFormatError(f"JSON number {safe(s, 40)} underflows to 0 in binary64")
    return v


def _constant(s: str) -> Any:
    raise CertificateFormatError(f"JSON constant {s} is not allowed (numbers must be finite)")


def parse_json(text: str | bytes, what: str = "certificate") -> Any:
    """Parse JSON strictly: no duplicate keys, no NaN/Infinity, digit limits, size limit."""
    if isinstance(text, bytes):
        if len(text) > MAX_FILE_BYTES:
            raise CertificateFormatError(f"{what}: {len(text)} bytes, more than the limit {MAX_FILE_BYTES}")
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise CertificateFormatError(f"{what}: not UTF-8 text") from None
    elif len(text.encode("utf-8")) > MAX_FILE_BYTES:
        raise CertificateFormatError(f"{what}: more than the limit of {MAX_FILE_BYTES} bytes")
    try:
        return json.loads(text, object_pairs_hook=_pairs, parse_int=_int, parse_float=_float, parse_constant=_constant)
    except json.JSONDecodeError as exc:
        raise CertificateFormatError(f"{what}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise CertificateFormatError(f"{what}: JSON nested too deeply") from None


def read_json(path: str | Path, what: str = "certificate") -> Any:
    """Read ``path`` once (at most :data:`MAX_FILE_BYTES` + 1 bytes) and parse it strictly."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise CertificateFormatError(f"{what} '{safe_path(p)}' does not exist") from None
    except OSError as exc:
        raise CertificateFormatError(f"{what} '{safe_path(p)}' cannot be read ({safe(exc.strerror or exc)})") from None
    if len(data) > MAX_FILE_BYTES:
        raise CertificateFormatError(f"{what} '{safe_path(p)}': larger than the limit of {MAX_FILE_BYTES} bytes")
    try:
        return parse_json(data, what)
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{safe_path(p)}: {exc}") from None
