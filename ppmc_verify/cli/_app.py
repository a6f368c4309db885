"""The Typer application and what every command shares: the error edge, JSON output, progress.

The error edge (:class:`EdgeGroup`) is the one place where an exception becomes
what the user sees: one line on stderr (``error: ...``; with ``--json`` also an
object ``{"error": {"kind", "key", "value", "rule", "message", "exit_code"}}`` on
stdout), never a traceback unless ``--debug`` (anywhere on the command line) or
``PPMC_VERIFY_DEBUG=1``.  Exit codes (docs/limits.md):

====  ==============================================================
0     done / every claim holds
1     a claim fails or is not established (a verdict, not an error)
2     bad input or usage (file, key, value, option), an existing output
      without ``--force``, a failed executor (finished sweep points kept)
3     internal error: a bug in ppmc-verify (please report it)
130   interrupted (Ctrl-C); a sweep resumes when run again
====  ==============================================================
"""


from __future__ import annotations

import functools
import json
import math
import os
import re
import shutil
import sys
import textwrap
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import typer
from typer.core import TyperGroup

try:  # typer >= 0.20 vendors click as typer._click; its exceptions are not click's
    from typer import _click as click
except ImportError:  # pragma: no cover - older typer on top of click
    import click  # type: ignore[no-redef]
try:
    from typer.exceptions import Abort as _Abort, Exit as _Exit
except ImportError:  # pragma: no cover - older typer: click's own
    from click.exceptions import Abort as _Abort, Exit as _Exit  # type: ignore[no-redef]

from ppmc_verify.errors import PpmcError

if TYPE_CHECKING:  # rich and the gain-set model (pydantic) are imported when first used
    from rich.console import Console

    from ppmc_verify.theory.gainset import GainSet




def _no_hyphen_breaks() -> None:
    # Click wraps help text with break_on_hyphens=True, which splits flag names
    # ("--observer-" / "current"); a flag name must stay whole.
    import importlib

    # the click typer actually uses (typer._click on typer >= 0.20): a bare `import click` may be another
    # package's dependency, or absent on a fresh install (`pip install .` brings typer, not click)
    ctw = importlib.import_module(f"{click.__name__}._textwrap")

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


PIPED_TABLE_WIDTH = 100
"""The width a table is laid out for when the output is not a terminal and ``COLUMNS`` is unset (issue 24):
a table wider than this is folded into key/value blocks as at 80 columns; prose lines are still kept whole."""


def table_width(out: "Term") -> int:
    """The width :func:`kv_table` fits a table to: the layout width (``COLUMNS`` or the terminal's), else
    :data:`PIPED_TABLE_WIDTH`."""
    w = out.layout_width
    return w if w is not None else PIPED_TABLE_WIDTH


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
        from rich.console import Console
        w = term_width(self._stderr)
        return Console(stderr=self._stderr, highlight=False, width=w if w is not None else 100_000, soft_wrap=w is None)

    @property
    def layout_width(self) -> int | None:
        return self._fixed.width if self._fixed is not None else term_width(self._stderr)

    def print(self, *objects: Any, **kwargs: Any) -> None:
        w = self.layout_width if self._wrap else None
        kwargs.pop("soft_wrap", None)
        if len(objects) == 1 and isinstance(objects[0], str) and kwargs.get("markup", True) is False \
                and self._fixed is None and set(kwargs) <= {"markup", "highlight"}:
            # plain text needs no Rich (~0.1 s of import): written as is, wrapped at spaces
            stream = sys.stderr if self._stderr else sys.stdout
            stream.write(wrap_plain(objects[0], w) + "\n")
            return
        con = self.make()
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
    """A table when it fits the width (:func:`table_width`: 100 columns off a terminal), else each row as a
    stacked block of ``key: value`` pairs.

    The first ``head_cols`` columns name the block; the pairs are packed on lines up to the width and a
    value is never split.  ``markup_cols`` are cells holding Rich markup (a coloured verdict).
    """
    from rich.markup import escape
    from rich.measure import Measurement
    from rich.table import Table
    from rich.text import Text

    width = table_width(out)
    con = out.make()
    table = Table(title=escape(title))
    for h in headers:
        table.add_column(escape(h), justify=(justify or {}).get(h, "left"), no_wrap=True)  # type: ignore[arg-type]
    for r in rows:
        table.add_row(*[c if i in markup_cols else escape(c) for i, c in enumerate(r)])
    if Measurement.get(con, con.options.update_width(1_000_000), table).maximum <= width:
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

EXIT_OK, EXIT_FAIL, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

#: Longest run of non-blank characters an error line shows (a 10 MB value is cut, not echoed).
MAX_TOKEN = 80
#: Longest error line.
MAX_LINE = 600


def shorten(text: str, *, max_token: int = MAX_TOKEN, max_line: int = MAX_LINE) -> str:
    """One line: newlines and control characters folded to spaces, long tokens and the line cut.

    A long token keeps its head and its tail -- a path's directory start and its file name, which is the part a
    user needs to find the file -- around a marker with its length."""
    line = re.sub(r"[\x00-\x1f\x7f]+", " ", str(text)).strip()

    def cut(m: re.Match[str]) -> str:
        tok = m.group(0)
        mark = f"...({len(tok)} chars)..."
        keep = max(2, max_token - len(mark))
        return tok[: keep - keep // 2] + mark + tok[len(tok) - keep // 2:]

    line = re.sub(r"\S{%d,}" % (max_token + 1), cut, line)
    if len(line) > max_line:
        line = line[: max_line - 20] + f"...({len(line)} chars)"
    return line


_KINDS = (
    ("OutputExistsError", "output_exists"),
    ("GainSetError", "gainset"),
    ("ScenarioError", "scenario"),
    ("PwaFormatError", "pwa"),
    ("CertificateFormatError", "certificate"),
    ("ExpressionError", "expression"),
    ("ExecutorError", "executor"),
    ("InputError", "input"),
)

# "<source>: <key> = <value>: <rule>" -- the shape of the project's messages
_KEY_VALUE_RULE = re.compile(r"^(?:(?P<src>.*?): )?(?P<key>[A-Za-z_\-\[][^\s=:]*) = (?P<value>.+?): (?P<rule>.+)$")
_QUOTED_KEY = re.compile(r"(?:unknown|missing) (?:key|option|axis kind) '(?P<key>[^']*)'")


def error_kind(exc: BaseException) -> str:
    """The ``kind`` of an error object: the most specific project class, or usage / internal."""
    if isinstance(exc, click.exceptions.ClickException):
        return "usage"
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    names = {c.__name__ for c in type(exc).__mro__}
    for cls, kind in _KINDS:
        if cls in names:
            return kind
    return "input" if isinstance(exc, PpmcError) else "internal"


def error_object(exc: BaseException, message: str, exit_code: int) -> dict[str, Any]:
    """``{"error": {"kind", "key", "value", "rule", "message", "exit_code"}}`` for ``--json``.

    ``key``/``value``/``rule`` come from the exception's attributes of those names when it
    has them, else from the message's ``key = value: rule`` form; null when neither says.
    """
    key = getattr(exc, "key", None)
    value = getattr(exc, "value", None)
    rule = getattr(exc, "rule", None)
    if isinstance(exc, click.exceptions.ClickException):
        param = getattr(exc, "param", None)
        if param is not None and getattr(param, "opts", None):
            key = param.opts[0]
        rule = rule or shorten(exc.format_message().replace('Value error, ', ''))
    elif key is None:
        m = _KEY_VALUE_RULE.match(message)
        if m:
            key, value, rule = m.group("key"), m.group("value"), m.group("rule")
        else:
            q = _QUOTED_KEY.search(message)
            if q:
                key = q.group("key")
    if value is not None and not isinstance(value, (str, int, float, bool)):
        value = repr(value)
    if isinstance(value, str):
        value = shorten(value)
    return {"error": {"kind": error_kind(exc), "key": key, "value": value,
                      "rule": rule if rule is not None else message, "message": message, "exit_code": exit_code}}


def _usage_line(exc: click.exceptions.ClickException) -> str:
    text = shorten(exc.format_message().replace('Value error, ', ''))
    ctx = getattr(exc, "ctx", None)
    if isinstance(exc, click.exceptions.UsageError) and ctx is not None:
        text += f" (see '{ctx.command_path} --help')"
    return text


def report_error(exc: BaseException, *, json_output: bool, debug: bool) -> int:
    """Print ``exc`` as the one error line (and the JSON object); return the exit code."""
    if isinstance(exc, click.exceptions.ClickException):
        code, line = EXIT_INPUT, _usage_line(exc)
    elif isinstance(exc, KeyboardInterrupt):
        code, line = EXIT_INTERRUPTED, "interrupted"
    elif isinstance(exc, PpmcError):
        code, line = EXIT_INPUT, shorten(str(exc) or type(exc).__name__)
    elif isinstance(exc, RecursionError):  # a nesting no parser bound caught: still the input's fault
        code, line = EXIT_INPUT, "input nested too deeply (RecursionError)"
    elif isinstance(exc, MemoryError):
        code, line = EXIT_INPUT, "out of memory: the input asks for more than this machine has (see docs/limits.md)"
    else:
        code = EXIT_INTERNAL
        line = shorten(f"internal error: {type(exc).__name__}: {exc}") + (
            " -- a bug in ppmc-verify; please report it with the command (--debug shows the traceback)")
    if debug:
        import traceback

        traceback.print_exception(exc, file=sys.stderr)
    if json_output:
        sys.stdout.write(json.dumps(error_object(exc, line, code), indent=2) + "\n")
        sys.stdout.flush()
    err_console.print(f"error: {line}", markup=False, soft_wrap=True, highlight=False)
    return code


def _flag(argv: Sequence[str], name: str) -> bool:
    """Whether ``name`` is on the command line as an option (not after ``--``)."""
    for a in argv:
        if a == "--":
            return False
        if a == name:
            return True
    return False


class EdgeGroup(TyperGroup):
    """The root command group: every exception that reaches it becomes one line and an exit code."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,  # type: ignore[override]
             complete_var: str | None = None, standalone_mode: bool = True, **extra: Any) -> Any:
        argv = list(sys.argv[1:] if args is None else args)
        debug = _flag(argv, "--debug") or os.environ.get("PPMC_VERIFY_DEBUG", "") not in ("", "0")
        if _flag(argv, "--debug"):  # accepted anywhere on the line, not only before the command
            i = argv.index("--debug")
            argv = argv[:i] + argv[i + 1:]
        json_output = _flag(argv, "--json")
        try:
            rv = super().main(args=argv, prog_name=prog_name, complete_var=complete_var, standalone_mode=False, **extra)
            code = rv if isinstance(rv, int) else EXIT_OK
        except _Exit as exc:  # pragma: no cover - typer returns these as codes
            code = exc.exit_code
        except _Abort:
            code = report_error(KeyboardInterrupt(), json_output=json_output, debug=debug)
        except click.exceptions.NoArgsIsHelpError as exc:
            # no arguments: the help (a rich console has printed it already), exit 2 as Click does
            text = exc.format_message()
            if text.strip():
                sys.stdout.write(text.rstrip("\n") + "\n")
            code = EXIT_INPUT
        except SystemExit:
            raise
        except BaseException as exc:  # noqa: BLE001 - this is the edge: nothing passes it as a traceback
            try:
                code = report_error(exc, json_output=json_output, debug=debug)
            except BaseException:  # noqa: BLE001 - the edge itself must never print a traceback
                sys.stderr.write(f"error: internal error: {type(exc).__name__}\n")
                code = EXIT_INTERNAL
        if standalone_mode:
            sys.exit(code)
        return code




app = typer.Typer(
    name="ppmc-verify",
    cls=EdgeGroup,
    help="Verification and certificate checking for PP-CBF prescribed-performance motion control.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # plain Click help: wraps to the terminal, never truncates a flag name, one wrap per paragraph
    rich_markup_mode=None,
)


def edge(fn: F) -> F:
    """Mark a command as going through the error edge (:class:`EdgeGroup` does the work).

    Kept as a decorator so that every command states it; errors propagate to the group,
    which prints one line (and the ``--json`` error object) and sets the exit code.
    """

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def load(gainset: Path | None) -> GainSet:
    """The gain set of a command: the file given, or the embedded default."""
    from ppmc_verify.theory.gainset import load_gainset

    return load_gainset(gainset)


def output_stem(name: str, sha256: str) -> str:
    """The default output name of a gain set: ``<name>-<first 8 hex of its SHA-256>`` (file-safe).

    Two gain sets of one name (a tuned copy) never share a default output; re-running
    one gain set finds its own (refused without --force, or resumed by a sweep).
    """
    safe = "".join(c if (c.isalnum() or c in "-_.") else "_" for c in name).strip("._") or "gainset"
    return f"{safe}-{sha256[:8]}"


def beside_first(given: Sequence[Path | None], defaults: Sequence[str], fallback_dir: Path,
                 stem: str | None = None) -> list[Path]:
    """The output rule of every command: an output not given goes beside the first one given, with its stem.

    ``given`` are the user's paths in the command's order (None: not given), ``defaults`` the
    default file names ``<stem><suffix>``; with nothing given, everything goes to ``fallback_dir``
    under the default names.  ``--html ../r2/r.html`` makes the PDF ``../r2/r.pdf`` and the
    certificate ``../r2/r.certificate.json``.  ``stem`` is the default names' common stem
    (inferred from ``defaults`` when None).
    """
    if stem is None:
        prefix = os.path.commonprefix(list(defaults)) if len(defaults) > 1 else ""
        stem = prefix[: prefix.rindex(".")] if "." in prefix else ""
    suffixes = [d[len(stem):] if stem and d.startswith(stem) else d for d in defaults]
    slot = next((i for i, p in enumerate(given) if p is not None), None)
    if slot is None:
        return [fallback_dir / d for d in defaults]
    anchor = Path(given[slot])  # type: ignore[arg-type]
    own = suffixes[slot]
    new_stem = anchor.name[: -len(own)] if (stem and own and anchor.name.endswith(own) and len(anchor.name) > len(own)) \
        else (anchor.stem if stem else None)
    return [p if p is not None else anchor.parent / ((new_stem + sfx) if new_stem else d)
            for p, d, sfx in zip(given, defaults, suffixes)]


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


def claims_of(verdicts: Any) -> dict[str, str]:
    """The ``claims`` block of a command that decides several claims: claim -> status (docs/json-contract.md)."""
    return {v.claim: v.status.value for v in verdicts}


def show_progress(json_output: bool) -> bool:
    """A progress bar only on a terminal and never with --json."""
    return (not json_output) and sys.stdout.isatty()


def stage_lines(total: int, *, enabled: bool) -> Callable[[str], None]:
    """``done(name)``: one line per finished stage on stderr, ``[3/11] critical rates … 12.4 s`` (the time since the
    previous line), for a log or a pipe where a progress bar cannot be drawn; a no-op unless ``enabled``."""
    import time

    if not enabled:
        return lambda name: None
    state = {"i": 0, "t": time.perf_counter()}

    def done(name: str) -> None:
        now = time.perf_counter()
        state["i"] += 1
        sys.stderr.write(f"[{state['i']}/{total}] {name} … {now - state['t']:.1f} s\n")
        sys.stderr.flush()
        state["t"] = now

    return done


@contextmanager
def progress(enabled: bool, description: str, total: float | None = None) -> Iterator[Callable[..., None]]:
    """Yield ``advance(n=1, stage=None)``: a progress line on stderr when ``enabled``.

    It names the stage under way (``stage``: what starts now), shows steps done of the
    total and the elapsed time -- no time-remaining estimate: the stages differ in
    length by orders of magnitude, so any ETA would be made up.
    """
    if not enabled:
        yield lambda n=1, stage=None: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=err_console.make(), transient=False) as bar:
        task = bar.add_task(description, total=total)

        def advance(n: float = 1, stage: str | None = None) -> None:
            bar.update(task, advance=n, description=f"{description}: {stage}" if stage else description)

        yield advance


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
    debug: bool = typer.Option(
        False, "--debug", help="On an error, also print the traceback (accepted anywhere on the line; "
        "or PPMC_VERIFY_DEBUG=1).  Exit codes: 0 ok, 1 a claim fails, 2 bad input, 3 internal error."
    ),
) -> None:
    """Verification and certificate checking for PP-CBF prescribed-performance motion control."""
