"""docs/api.md: every ``python`` block runs, in order, in one namespace (the examples stay true)."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _blocks() -> list[str]:
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_api_doc_has_an_example_per_task() -> None:
    code = "\n".join(_blocks())
    for needle in ("load_gainset", "with_updates", "check_conditions", "run_check", "derive()", "certify(",
                   "check_file", "simulate(", "build_report", "mode_statespace", "sampled_loop_statespace",
                   "gainset_from_statespace"):
        assert needle in code, needle


def test_api_doc_examples_run(capsys) -> None:
    from conftest import shared_sampled_analyses

    ns: dict = {}
    cwd = os.getcwd()
    os.chdir(ROOT)  # the examples use repository-relative paths (examples/paper-pmsm.toml)
    try:
        # two examples build the same partial report (build_report, then run_pipeline): that the examples run and
        # say what they say is tested, so the sampled analyses in them are computed once per session
        with shared_sampled_analyses():
            for i, block in enumerate(_blocks()):
                exec(compile(block, f"docs/api.md block {i + 1}", "exec"), ns)  # our own documentation, not user text
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    assert "Input should be greater than 0" in out  # the refused k1 = -5


def test_report_time_claims_cite_the_benchmarks() -> None:
    """Issue 25: README said about 5 min, docs/api.md 20-30 s (measured: 97 s idle). Both now cite the measurements."""
    bench = (ROOT / "benchmarks" / "README.md").read_text(encoding="utf-8")
    headings = re.findall(r"^#+ (.+?)(?: \(|$)", bench, flags=re.M)
    for doc in ("README.md", "docs/api.md"):
        text = (ROOT / doc).read_text(encoding="utf-8")
        flat = " ".join(text.split())
        assert "about 5 minutes" not in flat and "20–30 s" not in flat, doc
        m = re.search(r"measured in benchmarks/README\.md[ ,(]+sections? ((?:\"[^\"]+\"(?: and )?)+)", flat)
        assert m, f"{doc}: the report's time is not cited from benchmarks/README.md"
        for name in re.findall(r"\"([^\"]+)\"", m.group(1)):
            assert any(h.startswith(name) for h in headings), (doc, name)
