"""Bad gain-set input through the CLI: one class per test, each a real process.

Every bad input must give exit code 2, exactly one line on stderr that names the
key (or file) and the offending value, and no traceback.  And ``ppmc-verify check``
with no argument prints its table with the exit code the library's verdict implies
(those three comparisons with the library run the entry point in this process,
``conftest.cli_in_process``: what they test is the output, and a fresh interpreter
cost ~2 s of imports and LMI set-up each).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ppmc_verify.theory.conditions import check_conditions
from ppmc_verify.theory.gainset import default_gainset, default_gainset_text
from ppmc_verify.pipeline.check import run_check

TEXT = default_gainset_text()
CLI = [sys.executable, "-c", "from ppmc_verify.cli import main; main()"]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120)


def _here(*args: str) -> subprocess.CompletedProcess[str]:
    from conftest import cli_in_process

    return cli_in_process(*args)


def _edit(old: str, new: str) -> str:
    assert old in TEXT, old
    return TEXT.replace(old, new, 1)


# (name, file text, substrings the one-line message must contain: key and value)
CASES = [
    ("unknown key", _edit("k2 = 80\n", "k2 = 80\nk3 = 7\n"), ["controller.k3", "7", "unknown key"]),
    ("missing key", _edit("k2 = 80\n", ""), ["controller.k2", "missing"]),
    ("wrong type", _edit("k1 = 1600\n", "k1 = [1600]\n"), ["controller.k1", "[1600]", "number"]),
    ("nan", _edit("k1 = 1600\n", "k1 = nan\n"), ["controller.k1", "nan", "finite"]),
    ("inf", _edit("delta0 = 8000.0", "delta0 = inf"), ["disturbance.delta0", "inf", "finite"]),
    (
        "p_inf >= p0",
        _edit('p2 = { p0 = "0.4*pi", p_inf = 0.1, a = 6 }', "p2 = { p0 = 0.1, p_inf = 0.2, a = 6 }"),
        ["performance.p2", "0.1", "0.2", "p0 > p_inf"],
    ),
    ("non-positive gain", _edit("k2 = 80\n", "k2 = -80\n"), ["controller.k2", "-80", "greater than 0"]),
    ("L <= 0", _edit("L = 1200\n", "L = 0\n"), ["controller.L", "0", "greater than 0"]),
    ("malformed arithmetic", _edit("k1 = 1600\n", 'k1 = "2*pi +"\n'), ["controller.k1", "2*pi +", "not allowed"]),
    (
        "code in arithmetic",
        _edit("k1 = 1600\n", "k1 = \"__import__('os').system('touch PWNED')\"\n"),
        ["controller.k1", "__import__", "not allowed"],
    ),
    ("not TOML", "this is not [toml\n", ["not valid TOML", "line 1"]),
]


def _assert_one_line_error(proc: subprocess.CompletedProcess[str], needles: list[str], *, json_mode: bool = False) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    if not json_mode:
        assert proc.stdout == ""  # no half-printed table


@pytest.mark.parametrize("name,text,needles", CASES, ids=[c[0] for c in CASES])
def test_bad_gainset_file(tmp_path: Path, name: str, text: str, needles: list[str]) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    proc = subprocess.run([*CLI, "check", str(f)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    _assert_one_line_error(proc, [str(f.name)] + needles)
    assert not (tmp_path / "PWNED").exists()


def test_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    _assert_one_line_error(_run("check", str(missing)), [str(missing), "does not exist"])


def test_json_mode_bad_input_is_still_one_line(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(_edit("L = 1200\n", "L = -1\n"))
    proc = _run("check", str(f), "--json")
    _assert_one_line_error(proc, ["controller.L", "-1"], json_mode=True)
    # --json: the error as an object on stdout, nothing else there (no half-printed table)
    err = json.loads(proc.stdout)["error"]
    assert err["kind"] == "gainset" and err["key"] == "controller.L" and err["value"] == "-1"
    assert "greater than 0" in err["rule"] and err["exit_code"] == 2


def test_check_default_prints_table_and_exit_code_matches_library() -> None:
    expected = 0 if run_check(default_gainset()).success else 1
    proc = _here("check")
    assert proc.returncode == expected, proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in ("(17)", "sigma-sum", "initial", "(28)", "worst t", "margin", "verdict:", "m (smallest admissible"):
        assert needle in proc.stdout, needle
    assert "exact feasibility condition" in proc.stdout and "limit as t -> inf" in proc.stdout


def test_check_json_matches_library() -> None:
    # `check` presents run_check: the gain conditions joined with the (29) LMI rows, and the two theorems' verdicts
    res = run_check(default_gainset())
    rep = res.table
    proc = _here("check", "--json")
    assert proc.returncode == (0 if res.success else 1)
    data = json.loads(proc.stdout)
    assert data["verdict"] == ("holds" if res.success else "fails") and data["gainset"] == "paper-pmsm"
    # the paper's configuration: Theorem 1 holds, Theorem 2 fails ((28) has a negative margin, a witness)
    assert [(v["claim"], v["status"]) for v in data["verdicts"]] == [("Theorem 1", "holds"), ("Theorem 2", "fails")]
    assert proc.returncode == 1
    assert data["m"] == pytest.approx(rep.m) and len(data["P_G"]) == 2
    assert [c["equation"] for c in data["conditions"]] == [r.equation for r in rep.rows]
    for c, r in zip(data["conditions"], rep.rows):
        assert c["holds"] == r.holds
        assert c["margin"] == pytest.approx(r.margin)
        # worst t is null in JSON when it is the limit t -> inf or does not apply (the (29) rows)
        assert (c["worst_t"] is None) == (r.worst_t is None or r.worst_t_is_limit)


def test_example_file_through_cli() -> None:
    example = Path(__file__).resolve().parents[1] / "examples" / "paper-pmsm.toml"
    proc = _here("check", str(example), "--json")
    assert proc.returncode == 1 and json.loads(proc.stdout)["gainset"] == "paper-pmsm"  # Theorem 2 fails


def test_render_report_shows_appended_rows() -> None:
    # the LMI stage appends rows of its own; the renderer shows whatever rows it is given
    import io

    from rich.console import Console

    from ppmc_verify.cli.check import render_report
    from ppmc_verify.theory.conditions import ConditionResult
    from ppmc_verify.status import Status

    rep = check_conditions(default_gainset(), fixes=False)
    rep2 = rep.with_rows([ConditionResult(equation="(29)", name="LMIs (29b), entrywise multipliers", status=Status.HOLDS)])
    buf = io.StringIO()
    render_report(rep2, Console(file=buf, width=160))
    text = buf.getvalue()
    assert "LMIs (29b), entrywise multipliers" in text and "(29)" in text
    assert f"verdict: {rep2.verdict}" in text
