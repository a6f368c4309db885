"""`derive --format latex` is a LaTeX document that compiles as is.

No LaTeX engine is installed here, so every displayed equation is parsed by matplotlib's
mathtext (a LaTeX math subset: an unknown command or an unbalanced brace fails), matrix
environments cell by cell (mathtext has no matrices), and the document structure is
checked; with a LaTeX engine present the document is compiled too.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import pytest
from matplotlib.font_manager import FontProperties
from matplotlib.mathtext import MathTextParser
from typer.testing import CliRunner

from ppmc_verify.cli import app

_PARSER = MathTextParser("path")


def _parses(tex: str) -> None:
    _PARSER.parse(f"${tex}$", dpi=72, prop=FontProperties(size=10))  # raises ValueError on bad input


def _displays(doc: str) -> list[str]:
    out = re.findall(r"\\\[\n(.*?)\n\\\]", doc, flags=re.S)
    out += [m.replace("\\\\\n", " ") for m in re.findall(r"\\begin\{multline\*\}\n(.*?)\n\\end\{multline\*\}", doc, flags=re.S)]
    return out


def _check_math(body: str) -> None:
    m = re.search(r"(?:\\left\[)?\\begin\{(b?matrix)\}(.*?)\\end\{\1\}(?:\\right\])?", body, flags=re.S)
    if m is None:
        _parses(body)
        return
    _parses(body[: m.start()] + " M " + body[m.end():])  # the equation around the matrix
    rows = [r for r in m.group(2).split(r"\\")]
    widths = {len(r.split("&")) for r in rows}
    assert len(widths) == 1, f"ragged matrix: {body[:80]}"
    for r in rows:
        for cell in r.split("&"):
            _parses(cell.strip() or "0")


@pytest.fixture(scope="module")
def document() -> str:
    res = CliRunner().invoke(app, ["derive", "--format", "latex"])
    assert res.exit_code == 0, res.output
    return res.output


def test_latex_document_structure(document: str) -> None:
    lines = document.strip().splitlines()
    assert lines[1].startswith(r"\documentclass") and lines[-1] == r"\end{document}"
    assert r"\usepackage{amsmath" in document and r"\begin{document}" in document
    begins = Counter(re.findall(r"\\begin\{([^}]+)\}", document))
    ends = Counter(re.findall(r"\\end\{([^}]+)\}", document))
    assert begins == ends
    assert document.count(r"\[") == document.count(r"\]")
    assert "e+" not in document and "e-0" not in document  # numbers as 10^{k}, not 1e-05


def test_every_equation_parses(document: str) -> None:
    eqs = _displays(document)
    assert len(eqs) >= 30  # the derived forms and the numeric matrices
    for body in eqs:
        _check_math(body)
    assert any(r"\bar{E}_1 = \begin{bmatrix}" in e for e in eqs)  # paper names, not E_bar1


def test_the_checker_of_this_test_rejects_bad_latex() -> None:
    with pytest.raises(ValueError):
        _check_math(r"x = \frac{a}{")  # unbalanced
    with pytest.raises(ValueError):
        _check_math(r"x = \nosuchcommand{a}")
    with pytest.raises(AssertionError):
        _check_math(r"A = \begin{bmatrix} 1 & 2 \\ 3 \end{bmatrix}")


def test_user_text_is_escaped(tmp_path: Path) -> None:
    src = (Path(__file__).resolve().parents[1] / "examples" / "paper-pmsm.toml").read_text()
    f = tmp_path / "g.toml"
    f.write_text(re.sub(r'^name = ".*"', 'name = "a_b%c&d#{x}^~$"', src, count=1, flags=re.M))
    res = CliRunner().invoke(app, ["derive", str(f), "--format", "latex"])
    assert res.exit_code == 0, res.output
    section = next(line for line in res.output.splitlines() if line.startswith(r"\section*"))
    assert r"a\_b\%c\&d\#\{x\}\^{}\~{}\$" in section


@pytest.mark.skipif(not (shutil.which("pdflatex") or shutil.which("lualatex")), reason="no LaTeX engine installed")
def test_compiles_with_latex(document: str, tmp_path: Path) -> None:
    engine = shutil.which("pdflatex") or shutil.which("lualatex")
    (tmp_path / "d.tex").write_text(document)
    proc = subprocess.run([engine, "-interaction=nonstopmode", "-halt-on-error", "d.tex"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:]
