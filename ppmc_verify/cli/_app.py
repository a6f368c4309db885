"""The Typer application and what every command shares: the error edge, JSON output, progress."""

from __future__ import annotations

import functools
import json
import math
import os
import shutil
import sys
import textwrap
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import typer
from rich.console import Console

from ppmc_verify.errors import PpmcError
from ppmc_verify.theory.gainset import GainSet, load_gainset

app = typer.Typer(
    name="ppmc-verify",
    help="Verification and certificate checking for PP-CBF prescribed-performance motion control.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # plain Click help: wraps to the terminal, never truncates a flag name, one wrap per paragraph
    rich_markup_mode=None,
)



def _no_hyphen_breaks() -> None:
    # Click wraps help text with break_on_hyphens=True, which splits flag names
    # ("--observer-" / "current"); a flag name must stay whole.
    import click._textwrap as ctw

    class _Wrapper(ctw.TextWrapper):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            kwargs.setdefault("break_on_hyphens", False)
            super().__init__(*args, **kwargs)

    ctw.TextWrapper = _Wrapper  # type: ignore[misc]


_no_hyphen_breaks()


def term_width(stderr: bool = False) -> int | None:
    """The width to lay out for: ``COLUMNS`` if set, the terminal's if a TTY, else None.

    None (a pipe with no ``COLUMNS``) means unbounded: lines are kept whole so that a
    grep of the output finds a whole row or sentence.
    """
    cols = os.environ.get("COLUMNS", "")
    if cols.isdigit() and int(cols) > 0:
        return int(cols)
    stream = sys.stderr if stderr else sys.stdout
    if stream.isatty():
        return shutil.get_terminal_size().columns
    return None


def wrap_plain(text: str, width: int | None) -> str:
    """Wrap plain text at spaces only (numbers and flag names are never split).

    A line that starts with an indent and/or a bullet ``- `` continues under its text.
    """
    if width is None:
        return text
    out = []
    for line in text.split("\n"):
        if len(line) <= width:
            out.append(line)
            continue
        stripped = line.lstrip(" ")
        lead = len(line) - len(stripped)
        hang = lead + (2 if stripped.startswith("- ") else 2 if lead == 0 else 0)
        out.append(textwrap.fill(line, width=width, subsequent_indent=" " * hang, break_long_words=False,
                                 break_on_hyphens=False, drop_whitespace=True))
    return "\n".join(out)


class Term:
    """A Rich console made at each use, so ``COLUMNS``, ``NO_COLOR`` and the TTY are read when printing.

    ``print`` wraps plain text at spaces to :func:`term_width` (never inside a number);
    with no width (a pipe) lines stay whole.
    """

    def __init__(self, stderr: bool = False, fixed: Console | None = None, wrap: bool = True) -> None:
        self._stderr = stderr
        self._fixed = fixed  # a given console (tests, embedding): its width is the layout width
        self._wrap = wrap  # False: a line is never broken (an error message is one line)

    def make(self) -> Console:
        if self._fixed is not None:
            return self._fixed
        w = term_width(self._stderr)
        return Console(stderr=self._stderr, highlight=False, width=w if w is not None else 100_000, soft_wrap=w is None)

    @property
    def layout_width(self) -> int | None:
        return self._fixed.width if self._fixed is not None else term_width(self._stderr)

    def print(self, *objects: Any, **kwargs: Any) -> None:
        con = self.make()
        w = self.layout_width if self._wrap else None
        kwargs.pop("soft_wrap", None)
        if len(objects) == 1 and isinstance(objects[0], str) and kwargs.get("markup", True) is False:
            con.print(wrap_plain(objects[0], w), soft_wrap=True, **kwargs)
        else:
            con.print(*objects, soft_wrap=w is None, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.make(), name)


console = Term()
err_console = Term(stderr=True, wrap=False)  # errors: one line, whatever the width


def kv_table(out: Term, title: str, headers: list[str], rows: list[list[str]], *, justify: dict[str, str] | None = None,
             markup_cols: tuple[int, ...] = (), head_cols: int = 1) -> None:
    """A table when it fits the width, else each row as a stacked block of ``key: value`` pairs.

    The first ``head_cols`` columns name the block; the pairs are packed on lines up to the width and a
    value is never split.  ``markup_cols`` are cells holding Rich markup (a coloured verdict).
    """
    from rich.markup import escape
    from rich.measure import Measurement
    from rich.table import Table
    from rich.text import Text

    width = out.layout_width
    con = out.make()
    table = Table(title=escape(title))
    for h in headers:
        table.add_column(escape(h), justify=(justify or {}).get(h, "left"), no_wrap=True)  # type: ignore[arg-type]
    for r in rows:
        table.add_row(*[c if i in markup_cols else escape(c) for i, c in enumerate(r)])
    if width is None or Measurement.get(con, con.options.update_width(1_000_000), table).maximum <= width:
        con.print(table)
        return
    con.print(Text(wrap_plain(title, width), style="bold"), soft_wrap=True)
    for r in rows:
        head = Text(", ").join(Text.from_markup(r[i]) if i in markup_cols else Text(r[i]) for i in range(head_cols))
        head.stylize("bold")
        con.print(head, soft_wrap=False)
        line = Text("  ")
        for i, (h, c) in enumerate(zip(headers[head_cols:], r[head_cols:]), start=head_cols):
            cell = Text.from_markup(c) if i in markup_cols else Text(c)
            pair = Text(f"{h}: ") + cell
            if "\n" in c:  # a matrix: one row per line under its name
                if len(line) > 2:
                    con.print(line, soft_wrap=False)
                    line = Text("  ")
                con.print(wrap_plain(f"  {h}:\n" + "\n".join("    " + x for x in c.split("\n")), width),
                          soft_wrap=True, markup=False)
                continue
            if len(pair) + 2 > width:  # a long value (a message) gets its own wrapped lines
                if len(line) > 2:
                    con.print(line, soft_wrap=False)
                    line = Text("  ")
                con.print(wrap_plain("  " + pair.plain, width), soft_wrap=True, markup=False)
                continue
            if len(line) > 2 and len(line) + 3 + len(pair) > width:
                con.print(line, soft_wrap=False)
                line = Text("  ")
            if len(line) > 2:
                line.append(" | ")
            line.append_text(pair)
        if len(line) > 2:
            con.print(line, soft_wrap=False)

F = TypeVar("F", bound=Callable[..., Any])

EXIT_OK, EXIT_FAIL, EXIT_INPUT = 0, 1, 2


def edge(fn: F) -> F:
    """Catch the project's errors at the CLI edge: one line on stderr, exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except PpmcError as exc:
            err_console.print(f"error: {exc}", markup=False, soft_wrap=True)
            raise typer.Exit(EXIT_INPUT) from None

    return wrapper  # type: ignore[return-value]


def load(gainset: Path | None) -> GainSet:
    """The gain set of a command: the file given, or the embedded default."""
    return load_gainset(gainset)


def _jsonable(obj: Any) -> Any:
    # NaN/inf are not JSON numbers: the contract says null where undefined.
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return _jsonable(obj.tolist())
    if hasattr(obj, "value") and isinstance(getattr(obj, "value"), str):
        return obj.value
    return obj


def print_json(data: Any) -> None:
    """Print ``data`` as JSON on stdout (non-finite floats become null)."""
    sys.stdout.write(json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n")


def show_progress(json_output: bool) -> bool:
    """A progress bar only on a terminal and never with --json."""
    return (not json_output) and sys.stdout.isatty()


@contextmanager
def progress(enabled: bool, description: str, total: float | None = None) -> Iterator[Callable[[float], None]]:
    """Yield ``advance(n)``; a Rich progress bar with ETA when ``enabled``."""
    if not enabled:
        yield lambda n=1: None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(
        TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), TimeRemainingColumn(), console=err_console.make()
    ) as bar:
        task = bar.add_task(description, total=total)
        yield lambda n=1: bar.advance(task, n)


GAINSET_ARG = typer.Argument(None, help="Gain-set TOML file; default: the paper's PMSM experiment.", show_default=False)
JSON_OPT = typer.Option(False, "--json", help="Print machine-readable JSON on stdout.")
FORCE_OPT = typer.Option(False, "--force", help="Replace existing output files.")


def _print_version(value: bool) -> None:
    if value:
        from ppmc_verify import __version__

        console.print(f"ppmc-verify {__version__}", markup=False)
        raise typer.Exit(EXIT_OK)


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", is_eager=True, callback=_print_version, help="Show the version and exit."
    ),
) -> None:
    """Verification and certificate checking for PP-CBF prescribed-performance motion control."""
