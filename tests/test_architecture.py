"""The package's import graph is the pipeline of docs/architecture.md (walked with ast, not imported).

* no stage imports a later one -- every import counts, at module level, inside functions and
  under ``if TYPE_CHECKING:`` alike (a typing-only import is still an arrow a reader follows);
* the module-level import graph has no cycles (no two modules need each other);
* no module imports a ``_private`` name from another module (a private name is private);
* the checker imports nothing from the package but ppmc_verify.errors and ppmc_verify.status;
* the report imports no solver (cvxpy, clarabel) and no LMI stage, and importing it loads none;
* every folder and top-level module is in the stage map (a new one must be placed deliberately);
* docs/architecture.md names every module, and every module it names exists;
* no module is longer than 800 lines.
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
                    "ppmc_verify.safe_expr", "ppmc_verify.fileio", "ppmc_verify.jsoncodec",
                    "ppmc_verify.names")),
    ("theory", ("ppmc_verify.theory",)),
    ("certificate", ("ppmc_verify.certificate",)),  # the file formats: before the synthesis that writes them
    ("lmi", ("ppmc_verify.lmi",)),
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
    """Absolute names of everything ``path`` imports (module level, inside functions, under TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _module(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    found: set[str] = set()

    class Visitor(ast.NodeVisitor):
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


# ---------------------------------------------------------------- the module graph
NAMES = {_module(p): p for p in MODULES}


def _resolve(name: str) -> str | None:
    """The package module an imported name refers to (``a.b.c`` -> module ``a.b.c`` or ``a.b``)."""
    while name:
        if name in NAMES:
            return name
        name = name.rpartition(".")[0]
    return None


def _graph() -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for me, path in NAMES.items():
        deps = {_resolve(n) for n in _imports(path) if n.startswith("ppmc_verify")}
        # a package's __init__ is imported by every submodule's import: not an arrow back to it
        out[me] = {d for d in deps if d is not None and d != me and not me.startswith(d + ".")}
    return out


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (as a path that ends where it starts), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(v: str) -> list[str] | None:
        state[v] = 1
        stack.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                return stack[stack.index(w):] + [w]
            if w not in state:
                found = visit(w)
                if found:
                    return found
        stack.pop()
        state[v] = 2
        return None

    for v in sorted(graph):
        if v not in state:
            found = visit(v)
            if found:
                return found
    return None


def test_the_module_import_graph_has_no_cycles() -> None:
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_cycle_finder_finds_a_cycle() -> None:
    """The test above can fail: a made-up back arrow is found as a cycle."""
    g = _graph()
    g["ppmc_verify.theory.gainset"] = g["ppmc_verify.theory.gainset"] | {"ppmc_verify.sweep.run"}
    assert _cycle(g) is not None
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert _cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]


def _private_imports(path: Path, source: str | None = None) -> list[str]:
    """``from M import _x`` of a private name ``_x`` defined in another module M of the package.

    A private *submodule* (``cli/_app.py``) may be imported by its own package; a dunder is not private.
    """
    me = _module(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8") if source is None else source)
    bad = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = package.split(".")
            base = base[: len(base) - (node.level - 1)]
            mod = ".".join(base + ([node.module] if node.module else []))
        else:
            mod = node.module or ""
        if not mod.startswith("ppmc_verify"):
            continue
        for a in node.names:
            if not a.name.startswith("_") or a.name.startswith("__"):
                continue
            sub = f"{mod}.{a.name}"
            if sub in NAMES:  # a private submodule: only from inside its own package
                if not me.startswith(mod + ".") and me != mod:
                    bad.append(f"{me} imports the private module {sub}")
            elif mod != me:
                bad.append(f"{me} imports the private name {a.name} from {mod} (line {node.lineno})")
    for node in ast.walk(tree):  # `import ppmc_verify.x._y`: a private module from outside its package
        if isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                for i, part in enumerate(parts):
                    if part.startswith("_") and not part.startswith("__") and not me.startswith(".".join(parts[:i]) + "."):
                        bad.append(f"{me} imports the private module {a.name}")
    return bad


def test_no_module_imports_a_private_name_of_another() -> None:
    bad = [b for p in MODULES for b in _private_imports(p)]
    assert not bad, "\n".join(bad)


def test_the_private_name_rule_can_fail() -> None:
    """Made-up imports, judged as if sweep/run.py had them: two private names and a private module."""
    text = ("from ppmc_verify.sweep.journal import _typed\nfrom .evaluators import _one_line\n"
            "from ppmc_verify.cli import _app\nfrom ppmc_verify.sweep.journal import typed_cell, __doc__\n")
    found = _private_imports(PKG / "sweep" / "run.py", text)
    assert len(found) == 3, found
    assert not _private_imports(PKG / "cli" / "certify.py", "from ._app import EXIT_OK\nfrom . import _app\n")


# ---------------------------------------------------------------- size and docs
MAX_LINES = 800


def test_no_module_is_over_800_lines() -> None:
    long = {str(p.relative_to(PKG)): n for p in MODULES if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"split by concern (at most {MAX_LINES} lines): {long}"


def _doc_path(path: Path) -> str:
    return str(path.relative_to(PKG).as_posix())


def _needs_a_line(path: Path) -> bool:
    """Every module; a package ``__init__.py`` only when it defines something (not just re-exports)."""
    if path.name != "__init__.py":
        return True
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return any(isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) for n in tree.body)


DOC_TOKEN = re.compile(r"`((?:[a-z_]+/)?[a-z_0-9]+\.py)`")
NOT_PACKAGE = ("tests/", "docs/", "benchmarks/", "examples/", "scripts/")


def test_architecture_doc_names_every_module() -> None:
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    named = {t for t in DOC_TOKEN.findall(doc) if not t.startswith(NOT_PACKAGE)}
    missing = sorted(_doc_path(p) for p in MODULES if _needs_a_line(p) and _doc_path(p) not in named)
    assert not missing, f"docs/architecture.md does not name these modules (one line each): {missing}"
    gone = sorted(t for t in named if not (PKG / t).is_file())
    assert not gone, f"docs/architecture.md names modules that do not exist: {gone}"
