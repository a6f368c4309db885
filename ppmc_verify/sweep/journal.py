"""The sweep journal: the output CSV, its header and lock, reading it back (a torn last line dropped) and the table.

See :mod:`ppmc_verify.sweep.run` (Resumable output) for how the run loop uses it.

Validation on resume: while a sweep runs, each block is appended together with a line
``# block rows=N sha256=H`` (H: the first 16 hex digits of the SHA-256 of the block's
row text), and the header says ``journal=blocks``; the finished table is rewritten
without those lines and with ``rows_sha256=`` (of all row lines) in its header.  On
resume a row counts only when its block's digest (or the table's) matches and it
names a point of the spec with that point's axis values and a known status;
everything else is recomputed, and the result says how many rows were.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ppmc_verify.errors import InputError
from ppmc_verify.theory.gainset import GainSet, default_gainset
from ppmc_verify.sweep.spec import SWEEP_FORMAT, SWEEP_FORMAT_VERSION, SweepSpec


def _fmt_float(v: Any) -> str:
    f = float(v)
    return "nan" if f != f else repr(f)


# the common cell types by exact type (one dict look-up instead of an isinstance chain per cell)
_FAST_FMT: dict[type, Any] = {
    float: _fmt_float, np.float64: _fmt_float, bool: lambda v: "true" if v else "false",
    np.bool_: lambda v: "true" if v else "false", int: lambda v: str(v), np.int64: lambda v: str(int(v)),
    type(None): lambda v: "",
}


def format_cell(v: Any) -> str:
    """The journal's text of one cell (round-trips through :func:`typed_cell`)."""
    fast = _FAST_FMT.get(type(v))
    if fast is not None:
        return fast(v)
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isnan(f):
            return "nan"
        return repr(f)
    s = str(getattr(v, "value", v)) if not isinstance(v, str) else v
    return s.replace("\r", " ").replace("\n", " ")


def header_line(spec_hash: str, spec: SweepSpec, *, rows_sha256: str | None = None) -> str:
    """The first line: the journal's (``journal=blocks``) or, with ``rows_sha256``, the finished table's."""
    tail = f" rows_sha256={rows_sha256}" if rows_sha256 is not None else " journal=blocks"
    name = "".join(c if c.isprintable() and not c.isspace() else "_" for c in spec.name)
    return f"# {SWEEP_FORMAT} version={SWEEP_FORMAT_VERSION} spec_sha256={spec_hash} name={name} points={spec.n_points}{tail}\n"


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def block_text(rows: Iterable[Sequence[str]]) -> str:
    """A block as appended to the journal: its CSV rows and the digest line that vouches for them."""
    text = csv_text(rows)
    return text + f"# block rows={text.count(chr(10))} sha256={_digest(text)[:16]}\n"


def table_text(spec_hash: str, spec: SweepSpec, columns: Sequence[str], ordered: Sequence[Sequence[str]]) -> str:
    """The finished table: header with the digest of its rows, columns, rows in id order."""
    body = csv_text(ordered)
    return header_line(spec_hash, spec, rows_sha256=_digest(body)) + csv_text([columns]) + body


def _parse_header(line: str) -> dict[str, str]:
    if not line.startswith(f"# {SWEEP_FORMAT} "):
        return {}
    out = {}
    for tok in line[2:].split()[1:]:
        if "=" in tok:
            k, v = tok.split("=", 1)
            out[k] = v
    return out


@dataclass
class _Existing:
    header: dict[str, str]
    columns: tuple[str, ...]
    rows: dict[int, list[str]]
    good_bytes: int
    sorted_complete: bool
    rejected: int = 0
    """Rows dropped because their block's (or the table's) digest did not match."""
    legacy: bool = False
    """A file of an earlier version without digests: rows are checked one by one only."""


def _read_existing(path: Path, raw: bytes | None = None) -> _Existing | None:
    """Parse a (possibly torn) sweep file (or its bytes); ``None`` if absent or empty."""
    if raw is None:
        if not path.exists() or path.stat().st_size == 0:
            return None
        raw = path.read_bytes()
    if not raw:
        return None
    # A torn last line (killed mid-write) is dropped; everything before the last newline stands.
    cut = raw.rfind(b"\n") + 1
    text = raw[:cut].decode("utf-8", errors="replace")
    lines = [ln + "\n" for ln in text.split("\n")[:-1]]  # "\n" only: a message may hold U+2028
    if not lines:
        return _Existing({}, (), {}, 0, False)
    header = _parse_header(lines[0])
    if not header:
        return _Existing({}, (), {}, cut, False)
    if len(lines) < 2:
        return _Existing(header, (), {}, cut, False)
    columns = tuple(next(csv.reader([lines[1]])))
    rows: dict[int, list[str]] = {}
    order: list[int] = []
    rejected = 0
    journal = header.get("journal") == "blocks"
    table_sha = header.get("rows_sha256")
    legacy = not journal and table_sha is None

    def accept(block: list[tuple[str, list[str]]]) -> None:
        for _, fields in block:
            try:
                pid = int(fields[0])
            except ValueError:
                continue
            if pid not in rows:
                rows[pid] = fields
                order.append(pid)

    pending: list[tuple[str, list[str]]] = []
    for ln in lines[2:]:
        if ln.startswith("#"):
            if journal and ln.startswith("# block "):
                tok = dict(t.split("=", 1) for t in ln[2:].split()[1:] if "=" in t)
                text = "".join(raw_ln for raw_ln, _ in pending)
                if tok.get("sha256") == _digest(text)[:16] and tok.get("rows") == str(len(pending)):
                    accept(pending)
                else:
                    rejected += len(pending)
                pending = []
            continue
        fields = next(csv.reader([ln]), None)
        if not fields or len(fields) != len(columns):
            rejected += 1 if fields else 0
            continue
        pending.append((ln, fields))
    if journal:
        rejected += len(pending)  # rows after the last digest line: a block torn while written
    elif table_sha is not None:
        if table_sha == _digest("".join(raw_ln for raw_ln, _ in pending)):
            accept(pending)
        else:
            rejected += len(pending)  # modified after it was written: no row can be trusted
    else:
        accept(pending)
    return _Existing(header, columns, rows, cut, order == sorted(order), rejected, legacy)


def row_is_valid(spec: SweepSpec, columns: Sequence[str], fields: Sequence[str]) -> bool:
    """A journal row names a point of ``spec`` with that point's axis values and a known status."""
    from ppmc_verify.sweep.points import point_values
    from ppmc_verify.sweep.spec import STATUS_ERROR, STATUS_INVALID, STATUS_OK

    if len(fields) != len(columns) or columns[0] != "point_id":
        return False
    try:
        pid = int(fields[0])
    except ValueError:
        return False
    if not 0 <= pid < spec.n_points or fields[0] != str(pid):
        return False
    index = {c: j for j, c in enumerate(columns)}
    for key, value in zip(spec.keys, point_values(spec, pid)):
        j = index.get(key)
        if j is None or fields[j] != format_cell(value):
            return False
    j = index.get("status")
    return j is not None and fields[j] in (STATUS_OK, STATUS_INVALID, STATUS_ERROR)


def csv_text(rows: Iterable[Sequence[str]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


@dataclass(frozen=True)
class SweepTable:
    """A sweep table read back from CSV: columns and typed values (floats, bools, strings)."""

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]

    def column(self, name: str) -> list[Any]:
        j = self.columns.index(name)
        return [r[j] for r in self.rows]

    def as_dicts(self) -> list[dict[str, Any]]:
        return [dict(zip(self.columns, r)) for r in self.rows]

    def array(self, name: str) -> np.ndarray:
        """A numeric column as floats (empty / non-numeric -> NaN, true/false -> 1/0)."""
        out = []
        for v in self.column(name):
            if isinstance(v, bool):
                out.append(float(v))
            elif isinstance(v, (int, float)):
                out.append(float(v))
            else:
                out.append(math.nan)
        return np.array(out, dtype=float)


def typed_cell(s: str) -> Any:
    if s == "":
        return None
    if s == "true":
        return True
    if s == "false":
        return False
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        return s


def read_sweep_table(path: str | Path) -> SweepTable:
    """Read a sweep CSV (finished or partial) into a :class:`SweepTable`."""
    ex = _read_existing(Path(path))
    if ex is None or not ex.header:
        raise InputError(f"'{path}' is not a ppmc-verify sweep table (first line must be '# {SWEEP_FORMAT} ...')")
    ids = sorted(ex.rows)
    return SweepTable(ex.columns, tuple(tuple(typed_cell(x) for x in ex.rows[i]) for i in ids))


def prepare_output(
    path: Path, spec: SweepSpec, spec_hash: str, *, resume: bool, force: bool, raw: bytes | None = None
) -> _Existing | None:
    """Decide what to do with an existing output before any work.

    Returns the parsed file when resuming, ``None`` when starting afresh.

    Raises
    ------
    InputError
        If the file belongs to another spec / gain set (and not ``force``), is not
        a sweep table, or exists while ``resume`` is false and ``force`` is false.
    """
    if path.is_dir():
        raise InputError(f"--out '{path}' is a directory; give a file name")
    ex = _read_existing(path, raw)
    if ex is None or force:
        return None
    if not resume:
        raise InputError(f"--out '{path}' exists; pass --resume to continue it or --force to replace it")
    if not ex.header:
        raise InputError(f"--out '{path}' exists and is not a ppmc-verify sweep table; pass --force to replace it")
    if ex.header.get("spec_sha256") != spec_hash:
        raise InputError(
            f"--out '{path}' was written by another spec or gain set (spec_sha256 {ex.header.get('spec_sha256', '?')[:12]}... "
            f"!= {spec_hash[:12]}...); refusing to mix results: use another --out or --force"
        )
    return ex


def count_done(spec: SweepSpec, gainset: GainSet | None, out: str | Path | None) -> int:
    """How many points of ``spec`` an existing ``out`` already holds (0 if none or not ours).

    For progress bars: the ETA should count only the points still to compute.
    """
    if out is None:
        return 0
    p = Path(out)
    if p.suffix.lower() == ".parquet":
        p = p.with_name(p.name + ".partial.csv")
    try:
        ex = _read_existing(p)
    except OSError:
        return 0
    if ex is None or ex.header.get("spec_sha256") != spec.sha256(gainset or default_gainset()):
        return 0
    return sum(1 for i in ex.rows if 0 <= i < spec.n_points)


def open_locked(path: Path) -> Any:
    """Open the journal (binary, append) under an exclusive POSIX record lock.

    Two sweeps on one file would interleave their rows.  ``fcntl.lockf`` locks
    belong to this process and are *not* inherited by forked workers (a ``flock``
    would be, and a worker that starts late would keep the file locked after the
    sweep).  The price of POSIX locks: closing *any* descriptor of the file in this
    process drops the lock, so while it is held the journal is read and written
    through this handle only.
    """
    fh = open(path, "a+b")
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return fh
    try:
        fcntl.lockf(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise InputError(f"--out '{path}' is being written by another running sweep; wait for it or use another --out") from None
    return fh


def close_journal(fh: Any) -> None:
    fh.close()
