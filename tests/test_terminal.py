"""The terminal output at 80 columns: no line over the width, numbers never split, help that fits, NO_COLOR.

The CLI is driven in-process (CliRunner sets COLUMNS in the environment, which the output
layer reads at print time).  The expensive stage of `check` and `simulate` is computed once
per test and replayed for the second width, so the two layouts print the same numbers.
"""

from __future__ import annotations

import functools
import re

import pytest
from typer.testing import CliRunner

from ppmc_verify.cli import app

COMMANDS = ["", "check", "derive", "certify", "check-cert", "simulate", "report", "sweep"]
# a run of digits, dots and exponent marks: whatever a number split at a line end leaves must still parse
LOOSE_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d*)?(?![\w.])")
NUMBER = re.compile(r"(?<![\w.])-?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?(?![\w.])")


def _run(args: list[str], columns: int | None, **env: str) -> str:
    full_env = {"COLUMNS": str(columns) if columns else "", "NO_COLOR": "", **env}
    res = CliRunner().invoke(app, args, env=full_env)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.output
    return res.output


def _assert_fits(text: str, width: int = 80) -> None:
    long = [line for line in text.splitlines() if len(line.rstrip()) > width]
    assert not long, f"{len(long)} lines over {width} columns, first: {long[0]!r}"


def _assert_numbers(narrow: str, wide: str) -> None:
    for tok in LOOSE_NUMBER.findall(narrow):
        float(tok)  # raises on a split number like '7.6848e+'
    missing = set(NUMBER.findall(narrow)) - set(NUMBER.findall(wide))
    assert not missing, f"numbers at 80 columns that the unwrapped output does not print: {sorted(missing)}"


@pytest.mark.parametrize("command", COMMANDS)
def test_help_fits_80_columns(command: str) -> None:
    text = _run([command, "--help"] if command else ["--help"], 80)
    _assert_fits(text)
    assert "<bool>" not in text and "…" not in text  # no flag metavar, nothing truncated
    assert "\\[" not in text  # no markup escapes left over
    assert "design.md" not in text


def test_help_keeps_flag_names_whole() -> None:
    text = _run(["simulate", "--help"], 80)
    assert "--current-bound-in-qp / --no-current-bound-in-qp" in text
    assert "--observer-current" in text


def _cached(monkeypatch: pytest.MonkeyPatch, module: str, name: str) -> None:
    import importlib

    mod = importlib.import_module(module)
    fn = getattr(mod, name)
    cache: dict = {}

    @functools.wraps(fn)
    def once(*args, **kwargs):
        if "r" not in cache:
            cache["r"] = fn(*args, **kwargs)
        return cache["r"]

    monkeypatch.setattr(mod, name, once)


def test_check_at_80_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    _cached(monkeypatch, "ppmc_verify.pipeline.check", "run_check")
    narrow = _run(["check"], 80)
    wide = _run(["check"], 400)
    piped = _run(["check"], None)
    _assert_fits(narrow)
    _assert_numbers(narrow, wide)
    # COLUMNS is honoured: a wide layout keeps the table; at 80 columns it folds into key/value blocks
    assert "┃ condition" in wide and "margin: " in narrow
    # Off a terminal with no COLUMNS, tables are laid out for 100 columns (issue 24: "Tables default to 100
    # columns when not on a terminal"; this replaces the former rule that a pipe keeps every table whole):
    # the conditions table is wider, so it is folded as at 80 columns, and no folded row is over 100 columns.
    # Prose lines (notes, interpretation) stay whole in a pipe, so only the table's part is measured.
    assert "┃ condition" not in piped and "margin: " in piped
    table_part = piped.split("\n* not counted")[0]
    _assert_fits(table_part, 100)
    _assert_numbers(piped, wide)
    assert "7.6848e+10" in narrow  # the number the issue saw split as '7.6848e+1' / '0'
    assert "-4.53254e-16" not in narrow  # round-off of e'(0) printed as 0


def test_simulate_at_80_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    _cached(monkeypatch, "ppmc_verify.sim.simulate", "run_cases")
    args = ["simulate", "--case", "II", "--controller", "ppmc"]
    narrow = _run(args, 80)
    wide = _run(args, 400)
    _assert_fits(narrow)
    _assert_numbers(narrow, wide)
    # the unsaturated command and the applied current are two labelled columns
    assert "max|i*| cmd [A]: 127.6" in narrow and "max|i| applied [A]: 10" in narrow


def test_kv_table_folds_and_never_splits_numbers() -> None:
    import io

    from rich.console import Console

    from ppmc_verify.cli._app import Term, kv_table

    rows = [["row-%d" % i, "1.234567890123e+100", "-9.87654321e-05", "x" * 30, "a b c " * 12] for i in range(3)]
    buf = io.StringIO()
    kv_table(Term(fixed=Console(file=buf, width=40, no_color=True)), "a title", ["name", "big", "small", "word", "text"], rows)
    text = buf.getvalue()
    _assert_fits(text, 40)
    assert text.count("1.234567890123e+100") == 3 and text.count("-9.87654321e-05") == 3
    buf = io.StringIO()
    kv_table(Term(fixed=Console(file=buf, width=400, no_color=True)), "a title", ["name", "big"], [r[:2] for r in rows])
    assert "┃ name" in buf.getvalue()  # fits: a real table


def test_no_color_is_honoured() -> None:
    coloured = _run(["check", "--no-lmi"], 80, FORCE_COLOR="1", TTY_COMPATIBLE="1")
    assert "\x1b[3" in coloured  # the verdict column is coloured on a colour terminal ...
    plain = _run(["check", "--no-lmi"], 80, FORCE_COLOR="1", TTY_COMPATIBLE="1", NO_COLOR="1")
    assert "\x1b[3" not in plain  # ... and not under NO_COLOR


def test_cli_imports_without_the_standalone_click_package() -> None:
    """A fresh `pip install .` brings typer (which vendors click from 0.20 on) but not click itself: the CLI must
    not import it.  A finder that refuses the top-level `click` stands in for the clean environment."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'click' or name.startswith('click.'):\n"
        "            raise ImportError('no click here')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import typer\n"
        "if not hasattr(typer, '_click'):\n"
        "    print('SKIP old typer'); raise SystemExit(0)\n"
        "import ppmc_verify.cli._app as a\n"
        "import importlib\n"
        "ctw = importlib.import_module(a.click.__name__ + '._textwrap')\n"
        "w = ctw.TextWrapper(width=10)\n"
        "assert w.break_on_hyphens is False, 'the hyphen patch is not on the click typer uses'\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() in ("ok", "SKIP old typer")


def test_error_lines_keep_a_long_paths_file_name_and_cut_huge_values() -> None:
    """``shorten`` (every one-line error): a path longer than a token's limit keeps its file name, which the user
    needs to find the file (the old cut kept only the first 60 characters, so a deep temporary directory hid
    ``bad.toml``); a 10 MB value is cut to the limit with its length named; control characters never split the
    line; the line itself is bounded."""
    from ppmc_verify.cli._app import MAX_LINE, MAX_TOKEN, shorten

    path = "/tmp/pytest-of-root/pytest-9333/popen-gw0/test_bad_gainset_file_not_TOML_0/bad.toml"
    msg = shorten(f"error: {path}: not valid TOML (Expected '=' after a key)")
    assert "bad.toml:" in msg and msg.startswith("error: /tmp/pytest") and f"({len(path) + 1} chars)" in msg
    assert max(len(t) for t in msg.split()) <= MAX_TOKEN
    huge = "x" * 10_000_000
    out = shorten(f"error: value = {huge} is not a number\nsecond\x00line")
    assert "(10000000 chars)" in out and len(out) < 200 and "\n" not in out and "\x00" not in out
    assert out.endswith("is not a number second line")
    assert max(len(t) for t in out.split()) <= MAX_TOKEN
    short = "error: k1 = -1 must be > 0"
    assert shorten(short) == short  # nothing cut when nothing is long
    many = " ".join(["word"] * 1000)
    assert len(shorten(many)) <= MAX_LINE
