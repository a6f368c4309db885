"""The Typer application and what every command shares: the error edge, JSON output, progress."""

from __future__ import annotations

import functools
import json
import math
import sys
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
)

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False)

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
        TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), TimeRemainingColumn(), console=err_console
    ) as bar:
        task = bar.add_task(description, total=total)
        yield lambda n=1: bar.advance(task, n)


GAINSET_ARG = typer.Argument(None, help="Gain-set TOML file; default: the paper's PMSM experiment.", show_default=False)
JSON_OPT = typer.Option(False, "--json", help="Print machine-readable JSON (design.md contract).")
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
