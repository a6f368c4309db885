"""Gain-space sweeps: certification maps over a grid or a random sample of gain sets.

The run loop (:func:`run_sweep`) and the evaluation of one block of points (:func:`evaluate_chunk`).

A sweep varies any subset of the numeric keys of a gain set (k1, k2, l1, l2, L
of (8), (13), (22); delta0, delta1 of Assumption 1; p0, p_inf, a of the
performance functions (7); plant and implementation keys) -- and, for
simulations, the parameters of the load scenario -- and evaluates at every
point what the spec asks for:

* ``conditions`` -- the Theorem 1/2 verdicts and margins ((17) i=1,2,
  sigma-sum, (28) i=1,2, the smallest m, x(0) in C-bar) through the vectorised
  :func:`ppmc_verify.theory.conditions.check_conditions_batch` (:func:`~ppmc_verify.sweep.evaluators.conditions_evaluator`);
* ``lmi`` -- LMI certification of (29) per variant, every certificate checked
  exactly in rational arithmetic by the stage; one compiled cvxpy problem per
  structure and worker process (:func:`~ppmc_verify.sweep.evaluators.lmi_evaluator`);
* ``simulation`` -- the metrics of :func:`ppmc_verify.sim.simulate.simulate`, or of
  ``simulate_batch`` when every axis can be batched (:func:`~ppmc_verify.sweep.evaluators.simulation_evaluator`).

Table columns: ``point_id``, one column per axis (its dotted key), ``status``
(``ok`` | ``invalid`` -- the point's gain set breaks a rule, named in
``message`` -- | ``error`` -- a stage raised, named in ``message``), then the
evaluators' ``cond.*``, ``lmi.*``, ``sim.*`` columns.  Floats are written with
``repr`` (they read back exactly), booleans as true/false, undefined as empty.

Determinism
-----------
Points are generated from the spec alone: the grid axes form a Cartesian
product (in the spec's order, the last axis fastest), each grid point is
repeated ``samples`` times when random axes exist, and point ``id`` draws its
random values from ``numpy.random.SeedSequence(seed, spawn_key=(id,))``.  The
result of a point therefore never depends on which worker computed it or when.
Work is cut into fixed blocks of ``chunk_size`` consecutive ids.

Resumable output
----------------
The output CSV is also the journal: its first line records the SHA-256 of
the spec and the base gain set, then each finished block is appended with its
point ids and flushed (a killed process loses no finished block); it is ``fsync``-ed at most
once a second and at the end (``FSYNC_INTERVAL``), which bounds what a power loss can take.  Restarted with the same output, a sweep
reads what is there (dropping a torn last line), skips the ids already
present and computes only the rest; a file of a different spec is refused.
When every point is present the file is rewritten atomically in id order, so
an interrupted-and-resumed sweep ends with byte-for-byte the same table as an
uninterrupted one.

The spec format: :mod:`ppmc_verify.sweep.spec`; points: :mod:`~ppmc_verify.sweep.points`;
the journal: :mod:`~ppmc_verify.sweep.journal`; evaluators: :mod:`~ppmc_verify.sweep.evaluators`;
maps: :mod:`~ppmc_verify.sweep.maps`.
"""

from __future__ import annotations

import functools
import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ppmc_verify.errors import GainSetError, InputError
from ppmc_verify.theory.gainset import GainSet, default_gainset
from ppmc_verify.sweep.evaluators import columns_of, get_evaluator, one_line
from ppmc_verify.sweep.journal import (SweepTable, block_text, close_journal, csv_text, format_cell, header_line, open_locked,
                                       prepare_output, row_is_valid, table_text, typed_cell)
from ppmc_verify.sweep.points import Point, point_gainset, point_values
from ppmc_verify.sweep.spec import STATUS_ERROR, STATUS_INVALID, STATUS_OK, SweepSpec


FSYNC_INTERVAL = 1.0
"""Seconds between fsyncs of the journal (and one at the end)."""


@dataclass(frozen=True)
class ChunkTask:
    """A block of points to evaluate (picklable; sent to workers)."""

    spec: SweepSpec
    gainset: dict[str, Any]
    points: tuple[Point, ...]
    columns: tuple[str, ...]


_GAINSET_CACHE: dict[str, GainSet] = {}


def _base_gainset(data: dict[str, Any]) -> GainSet:
    from ppmc_verify.theory.gainset import gainset_from_dict, gainset_sha256

    key = gainset_sha256(data)
    gs = _GAINSET_CACHE.get(key)
    if gs is None:
        gs = _GAINSET_CACHE[key] = gainset_from_dict(data, source="sweep base gain set")
    return gs


def evaluate_chunk(task: ChunkTask) -> list[list[str]]:
    """Evaluate a block of points; one CSV row (list of strings) per point, in id order.

    A point whose gain set breaks a rule gets status ``invalid``; an
    evaluator error on one point gets status ``error`` with the message --
    neither stops the sweep.
    """
    spec = task.spec
    base = _base_gainset(task.gainset)
    rows: dict[int, dict[str, Any]] = {}
    valid: list[tuple[Point, GainSet]] = []
    for p in task.points:
        row: dict[str, Any] = {"point_id": p.id, "status": STATUS_OK, "message": ""}
        row.update(dict(zip(spec.keys, p.values)))
        rows[p.id] = row
        try:
            valid.append((p, point_gainset(base, spec, p)))
        except GainSetError as exc:
            row["status"], row["message"] = STATUS_INVALID, one_line(exc)
    for kind in spec.compute:
        ev = get_evaluator(kind, spec)
        live = [(p, g) for p, g in valid if rows[p.id]["status"] == STATUS_OK]
        if not live:
            continue
        kw = {"base": base} if ev.wants_base else {}
        try:
            results = ev.evaluate([g for _, g in live], spec, [p for p, _ in live], **kw)
            pairs = list(zip(live, results, strict=True))
        except Exception:  # noqa: BLE001 - a batch failure: retry point by point to isolate it
            pairs = []
            for p, g in live:
                try:
                    pairs.append(((p, g), ev.evaluate([g], spec, [p], **kw)[0]))
                except Exception as exc1:  # noqa: BLE001 - recorded in the table, never silently dropped
                    rows[p.id]["status"], rows[p.id]["message"] = STATUS_ERROR, f"{kind}: {one_line(exc1)}"
        for (p, _), res in pairs:
            rows[p.id].update(res)
    return [[format_cell(rows[p.id].get(c)) for c in task.columns] for p in sorted(task.points, key=lambda q: q.id)]


@dataclass(frozen=True, kw_only=True)
class SweepResult:
    """Outcome of :func:`run_sweep` (scipy-style ``success`` / ``status`` / ``message``)."""

    spec: SweepSpec
    path: Path | None
    spec_sha256: str
    gainset_name: str
    columns: tuple[str, ...]
    n_points: int
    n_computed: int
    n_resumed: int
    n_ok: int
    n_invalid: int
    n_error: int
    elapsed: float
    executor: str
    complete: bool
    n_rejected: int = 0
    """Rows of the existing file that failed validation (digest, point id, axis values, status) and were recomputed."""
    rows_text: tuple[tuple[str, ...], ...] = field(repr=False, compare=False, default=())

    @functools.cached_property
    def table(self) -> SweepTable:
        """The rows in id order, typed (built on first access)."""
        return SweepTable(self.columns, tuple(tuple(typed_cell(x) for x in r) for r in self.rows_text))

    @property
    def status(self) -> str:
        return "complete" if self.complete else "interrupted"

    @property
    def success(self) -> bool:
        return self.complete

    @property
    def message(self) -> str:
        msg = (
            f"{self.n_points} points ({self.n_resumed} from the existing file, {self.n_computed} computed): "
            f"{self.n_ok} ok, {self.n_invalid} invalid gain sets, {self.n_error} evaluation errors"
        )
        if self.elapsed > 0 and self.n_computed:
            msg += f"; {self.n_computed / self.elapsed:.3g} points/s on {self.executor}"
        if self.n_rejected:
            msg += (f"; {self.n_rejected} rows of the existing file failed validation (corrupted or edited) "
                    "and were recomputed")
        return msg

    @property
    def points_per_second(self) -> float:
        return self.n_computed / self.elapsed if self.elapsed > 0 else math.nan

    def summary(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {
            "name": self.spec.name,
            "status": self.status,
            "message": self.message,
            "output": None if self.path is None else str(self.path),
            "spec_sha256": self.spec_sha256,
            "gainset": self.gainset_name,
            "compute": list(self.spec.compute),
            "axes": [a.as_dict() for a in self.spec.axes],
            "seed": self.spec.seed,
            "n_points": self.n_points,
            "n_computed": self.n_computed,
            "n_resumed": self.n_resumed,
            "n_ok": self.n_ok,
            "n_invalid": self.n_invalid,
            "n_error": self.n_error,
            "n_rejected": self.n_rejected,
            "elapsed_s": self.elapsed,
            "points_per_second": self.points_per_second,
            "executor": self.executor,
            "columns": list(self.columns),
        }


def run_sweep(
    spec: SweepSpec,
    gainset: GainSet | None = None,
    *,
    out: str | Path | None = None,
    executor: Any = None,
    resume: bool = True,
    force: bool = False,
    progress: Callable[[int], None] | None = None,
    on_block: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run a sweep, appending finished blocks to ``out`` and resuming from it.

    Parameters
    ----------
    spec
        The validated spec (:func:`load_sweep_spec`).
    gainset
        The base gain set every point modifies (default: the embedded one).
    out
        Output CSV; ``None`` keeps the table in memory only (no resume).
        A ``.parquet`` name writes Parquet at the end (needs pyarrow), with
        the CSV journal beside it as ``NAME.parquet.partial.csv``.
    executor
        :mod:`ppmc_verify.sweep.executors` object; default: in-process serial.
    resume, force
        With an existing ``out`` of the same spec: continue it (``resume``),
        or start over (``force``).  A file of another spec is refused unless
        ``force``.
    progress
        Called with the number of points computed, after each block (points
        resumed from ``out`` are not reported: :func:`count_done` gives them).
    on_block
        Called with ``(points_done, n_points)`` after each block is on disk
        (tests use it to interrupt a sweep).

    Returns
    -------
    SweepResult
        ``complete`` is true when every point is in the table.
    """
    from ppmc_verify.sweep.executors import SerialExecutor

    gs = gainset or default_gainset()
    spec_hash = spec.sha256(gs)
    columns = columns_of(spec)
    executor = executor or SerialExecutor()
    final_path = Path(out) if out is not None else None
    parquet = final_path is not None and final_path.suffix.lower() == ".parquet"
    if parquet:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise InputError(f"--out '{final_path}': Parquet output needs pyarrow (pip install pyarrow); use a .csv name") from None
    journal = final_path.with_name(final_path.name + ".partial.csv") if parquet and final_path else final_path

    done: dict[int, list[str]] = {}
    n_rejected = 0
    fh = None
    if journal is not None:
        if parquet and final_path is not None and final_path.exists() and not force:
            raise InputError(f"--out '{final_path}' exists; pass --force to replace it")
        if journal.is_dir():
            raise InputError(f"--out '{journal}' is a directory; give a file name")
        from ppmc_verify.fileio import check_output_directory

        check_output_directory(journal)  # a parent that is a file, a read-only directory: one line
        journal.parent.mkdir(parents=True, exist_ok=True)
        existed = journal.exists()
        fh = open_locked(journal)
        try:
            fh.seek(0)
            ex = prepare_output(journal, spec, spec_hash, resume=resume, force=force, raw=fh.read())
            if ex is not None and ex.columns and ex.columns != columns:
                raise InputError(f"--out '{journal}': its columns differ from this version's; use another --out or --force")
        except BaseException:
            close_journal(fh)
            if not existed:
                journal.unlink(missing_ok=True)
            raise
        # "a+b": every write appends, after the truncation below (to the last complete line).
        if ex is None or not ex.columns:
            fh.truncate(0)
            fh.write((header_line(spec_hash, spec) + csv_text([columns])).encode("utf-8"))
        else:
            done = {i: r for i, r in ex.rows.items() if row_is_valid(spec, columns, r)}
            n_rejected = ex.rejected + (len(ex.rows) - len(done))
            fh.truncate(ex.good_bytes)
            if not ex.header.get("journal") and len(done) < spec.n_points:
                # a finished table (or an earlier version's file) continues as a journal:
                # its trusted rows become one block with a digest, the header says so
                fh.truncate(0)
                fh.write((header_line(spec_hash, spec) + csv_text([columns])).encode("utf-8"))
                if done:
                    fh.write(block_text(done[i] for i in sorted(done)).encode("utf-8"))
        fh.flush()
        os.fsync(fh.fileno())
    n_resumed = len(done)

    bs = spec.block_size
    normalised = gs.normalised()

    def blocks() -> Iterator[ChunkTask]:
        # generated as the executor asks for them: a 1e6-point sweep never holds 1e6 Points
        for start in range(0, spec.n_points, bs):
            ids = [i for i in range(start, min(start + bs, spec.n_points)) if i not in done]
            if ids:
                yield ChunkTask(spec=spec, gainset=normalised, points=tuple(Point(i, point_values(spec, i)) for i in ids),
                                columns=columns)

    tasks = blocks()

    t0 = time.perf_counter()
    n_computed = 0
    complete = False
    try:
        last_sync = time.monotonic()
        for rows in executor.imap_unordered(evaluate_chunk, tasks):
            if fh is not None:
                fh.write(block_text(rows).encode("utf-8"))
                fh.flush()  # a killed process loses nothing flushed (the page cache keeps it)
                # fsync (power loss) at most once a second: per block it cost more than the conditions themselves
                if time.monotonic() - last_sync >= FSYNC_INTERVAL:
                    os.fsync(fh.fileno())
                    last_sync = time.monotonic()
            for r in rows:
                done[int(r[0])] = r
            n_computed += len(rows)
            if progress:
                progress(len(rows))
            if on_block:
                on_block(len(done), spec.n_points)
        complete = len(done) == spec.n_points
    finally:
        if fh is not None:
            try:
                fh.flush()
                os.fsync(fh.fileno())
            finally:
                close_journal(fh)
    elapsed = time.perf_counter() - t0

    ordered = [done[i] for i in sorted(done)]
    if complete and journal is not None and final_path is not None:
        text = table_text(spec_hash, spec, columns, ordered)
        if parquet:
            _write_parquet(final_path, columns, ordered)
            journal.unlink(missing_ok=True)
        elif journal.read_text(encoding="utf-8") != text:
            from ppmc_verify.fileio import atomic_write

            atomic_write(journal, text, force=True)
    status_j = columns.index("status")
    statuses = [r[status_j] for r in ordered]
    return SweepResult(
        spec=spec,
        path=final_path,
        spec_sha256=spec_hash,
        gainset_name=gs.name,
        columns=columns,
        n_points=spec.n_points,
        n_computed=n_computed,
        n_resumed=n_resumed,
        n_ok=statuses.count(STATUS_OK),
        n_invalid=statuses.count(STATUS_INVALID),
        n_error=statuses.count(STATUS_ERROR),
        elapsed=elapsed,
        executor=getattr(executor, "description", type(executor).__name__),
        complete=complete,
        n_rejected=n_rejected,
        rows_text=tuple(tuple(r) for r in ordered),
    )


def _write_parquet(path: Path, columns: Sequence[str], rows: Sequence[Sequence[str]]) -> None:  # pragma: no cover - needs pyarrow
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = {c: [typed_cell(r[j]) for r in rows] for j, c in enumerate(columns)}
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(pa.table(data), tmp)
    os.replace(tmp, path)
