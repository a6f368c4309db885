"""The package's import graph is the pipeline of docs/architecture.md (walked with ast, not imported).

* no stage imports a later one (imports under ``if TYPE_CHECKING:`` are typing only and skipped);
* the checker imports nothing from the package but ppmc_verify.errors and ppmc_verify.status;
* the report imports no solver (cvxpy, clarabel) and no LMI stage, and importing it loads none;
* every folder and top-level module is in the stage map (a new one must be placed deliberately).
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "ppmc_verify"

# The stage map, in pipeline order (docs/architecture.md).  A module may import its own stage,
# an earlier stage, and the trusted checker.
STAGES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundation", ("ppmc_verify", "ppmc_verify.errors", "ppmc_verify.status", "ppmc_verify.numfmt",
                    "ppmc_verify.safe_expr", "ppmc_verify.fileio")),
    ("theory", ("ppmc_verify.theory",)),
    ("lmi", ("ppmc_verify.lmi",)),
    ("certificate", ("ppmc_verify.certificate",)),
    ("sim", ("ppmc_verify.sim",)),
    ("sampled", ("ppmc_verify.sampled", "ppmc_verify.interop")),
    ("verdicts", ("ppmc_verify.verdicts",)),
    ("pipeline", ("ppmc_verify.pipeline",)),
    ("report", ("ppmc_verify.report",)),
    ("sweep", ("ppmc_verify.sweep",)),
    ("cli", ("ppmc_verify.cli",)),
)
CHECKER = "ppmc_verify.checker"
SOLVERS = ("cvxpy", "clarabel")


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Absolute names of everything ``path`` imports at run time (module level and inside functions)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _module(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    found: set[str] = set()

    class Visitor(ast.NodeVisitor):
        def visit_If(self, node: ast.If) -> None:
            t = node.test
            if (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"):
                for n in node.orelse:
                    self.visit(n)
                return
            self.generic_visit(node)

        def visit_Import(self, node: ast.Import) -> None:
            found.update(a.name for a in node.names)

        def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.add(mod)
            found.update(f"{mod}.{a.name}" for a in node.names)

    Visitor().visit(tree)
    return found


def _stage(name: str) -> int | None:
    """Index of the stage ``name`` belongs to (the longest matching prefix); None for the checker."""
    if name == CHECKER or name.startswith(CHECKER + "."):
        return None
    best, idx = -1, None
    for i, (_, prefixes) in enumerate(STAGES):
        for p in prefixes:
            if (name == p or name.startswith(p + ".")) and len(p) > best:
                best, idx = len(p), i
    return idx


MODULES = sorted(PKG.rglob("*.py"))


def test_every_module_is_in_the_stage_map() -> None:
    unplaced = [_module(p) for p in MODULES if _module(p) != CHECKER and not _module(p).startswith(CHECKER + ".")
                and _stage(_module(p)) in (None, 0) and _module(p) not in STAGES[0][1]]
    assert not unplaced, f"place these in STAGES and docs/architecture.md: {unplaced}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: _module(p))
def test_no_stage_imports_a_later_one(path: Path) -> None:
    me = _module(path)
    mine = _stage(me)
    for name in sorted(_imports(path)):
        if not name.startswith("ppmc_verify"):
            continue
        if me.startswith(CHECKER):
            ok = name.startswith(CHECKER) or name in ("ppmc_verify.errors", "ppmc_verify.status") or name.startswith(
                ("ppmc_verify.errors.", "ppmc_verify.status."))
            assert ok, f"the trusted checker {me} imports {name}"
            continue
        theirs = _stage(name)
        if theirs is None:  # the checker: the trusted core any stage may call
            continue
        if name == "ppmc_verify" or name.startswith("ppmc_verify.__"):  # the package root (__version__)
            continue
        assert theirs <= mine, f"{me} ({STAGES[mine][0]}) imports {name} of the later stage {STAGES[theirs][0]}"


def test_report_imports_no_solver_and_no_lmi() -> None:
    for path in sorted((PKG / "report").rglob("*.py")):
        bad = [n for n in _imports(path) if n.split(".")[0] in SOLVERS or n.startswith("ppmc_verify.lmi")]
        assert not bad, f"{_module(path)} imports {bad}"
    # at run time too: importing the report and the verdicts loads no solver and no LMI stage
    code = ("import sys, ppmc_verify.report, ppmc_verify.verdicts; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('cvxpy', 'clarabel') or m.startswith('ppmc_verify.lmi')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_architecture_doc_names_every_stage_folder() -> None:
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    for folder in sorted(p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").exists()):
        assert re.search(rf"`{folder}/`", doc), f"docs/architecture.md does not describe {folder}/"
    assert "verdicts.py" in doc and "trust boundary" in doc.lower()
