"""`ppmc-verify derive`: the symbolic KKT derivation (23)-(27), with the gain set's numbers."""

from __future__ import annotations

from enum import Enum
from typing import Any
from pathlib import Path

import typer

from ._app import EXIT_OK, FORCE_OPT, GAINSET_ARG, JSON_OPT, app, console, edge, kv_table, load, print_json


class Format(str, Enum):
    text = "text"
    latex = "latex"
    json = "json"


class Variant(str, Enum):
    literal = "literal"
    restricted = "restricted"


_MATRICES = ("A", "G", "A_bar", "G_bar", "F0", "F1", "F2", "E1", "E2", "E_bar1", "E_bar2")


def _fmt_matrix(a: Any) -> str:
    import numpy as np

    a = np.atleast_2d(a) if a.ndim == 1 else a
    return "\n".join("[" + ", ".join(f"{x:.6g}" for x in row) + "]" for row in a)

_TEX_MATRIX_NAMES = {"A": "A", "G": "G", "A_bar": r"\bar{A}", "G_bar": r"\bar{G}", "F0": "F_0", "F1": "F_1",
                     "F2": "F_2", "E1": "E_1", "E2": "E_2", "E_bar1": r"\bar{E}_1", "E_bar2": r"\bar{E}_2"}
_TEX_SPECIAL = {"\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#", "%": r"\%",
                "_": r"\_", "^": r"\^{}", "~": r"\~{}"}


def _tex_text(text: str) -> str:
    """A user string (the gain-set name) as LaTeX text: every special character escaped."""
    return "".join(_TEX_SPECIAL.get(c, c) for c in str(text))


def tex_number(x: float) -> str:
    """A float in LaTeX math: 6 significant digits, ``1.5\\times10^{-5}`` rather than ``1.5e-05``."""
    text = f"{x:.6g}"
    if "e" in text:
        mant, exp = text.split("e")
        return f"{mant}\\times10^{{{int(exp)}}}"
    return text


def latex_equations(cl: Any) -> list[tuple[str, str, bool]]:
    """(label, LaTeX body, is_matrix) of every displayed equation of ``derive --format latex``."""
    import numpy as np

    out = [(name, f"{name} = {tex}", "\\begin{matrix}" in tex) for name, tex in cl.derivation.latex_forms().items()]
    for name in _MATRICES:
        rows = np.atleast_2d(getattr(cl, name))
        body = r" \\ ".join(" & ".join(tex_number(float(x)) for x in row) for row in rows)
        out.append((name, f"{_TEX_MATRIX_NAMES[name]} = \\begin{{bmatrix}} {body} \\end{{bmatrix}}", True))
    return out


def latex_document(cl: Any) -> str:
    """``derive --format latex``: a complete LaTeX document (article + amsmath) that compiles as is.

    Symbolic forms of (16)-(27) first, then the gain set's numeric matrices; an equation wider
    than the text is broken before a top-level + or - (``multline*``).
    """
    from ppmc_verify.report.figures import split_top_level

    lines = [f"% PPMC-QP derivation (ppmc-verify derive --format latex); {cl.derivation.message}",
             r"\documentclass[a4paper]{article}", r"\usepackage[margin=2cm]{geometry}", r"\usepackage{amsmath,amssymb}",
             r"\begin{document}",
             f"\\section*{{PPMC-QP derivation, gain set {_tex_text(cl.model.name)}}}",
             _tex_text(str(cl.derivation.message)) + ".", ""]
    for label, body, is_matrix in latex_equations(cl):
        parts = split_top_level(body)
        if is_matrix or len(body) <= 110 or len(parts) == 1:
            lines += [r"\[", body, r"\]"]
            continue
        chunks, cur = [], parts[0]
        for p in parts[1:]:  # about 100 characters of source per line
            if len(cur) + len(p) > 100:
                chunks.append(cur.strip())
                cur = p
            else:
                cur += p
        chunks.append(cur.strip())
        lines += [r"\begin{multline*}", " \\\\\n".join(chunks), r"\end{multline*}"]
    lines += [r"\end{document}", ""]
    return "\n".join(lines)



@app.command()
@edge
def derive(
    gainset: Path | None = GAINSET_ARG,
    fmt: Format = typer.Option(Format.text, "--format", help="Output: text, latex or json."),
    json_output: bool = JSON_OPT,
    pwa_out: Path | None = typer.Option(None, "--pwa-out", help="Also write the closed loop (27) as PWA JSON."),
    variant: Variant = typer.Option(
        Variant.restricted, "--variant", help="PWA export: Omega0 'literal' (R^3, as printed) or 'restricted' (R^2 x {0})."
    ),
    force: bool = FORCE_OPT,
) -> None:
    """The KKT derivation of the PPMC-QP (21): law (24), regions (25), closed loop (26)-(27), with proofs."""
    import numpy as np
    from rich.markup import escape

    from ppmc_verify.fileio import atomic_write, check_writable
    from ppmc_verify.theory.model import build_model

    if pwa_out is not None:
        check_writable([pwa_out], force=force)  # refuse before any work
    from ppmc_verify.theory.closedloop import closed_loop  # sympy: imported only when the command runs

    cl = closed_loop(build_model(load(gainset)))
    D = cl.derivation
    if pwa_out is not None:
        atomic_write(pwa_out, cl.pwa(variant.value).to_json(indent=2) + "\n", force=force)
    if json_output or fmt is Format.json:
        doc = {"verdict": "holds" if cl.derivation.all_passed else "fails", **cl.to_dict()}  # the sympy proofs
        if pwa_out is not None:
            doc["pwa_out"] = str(pwa_out)
            doc["pwa_variant"] = variant.value
        print_json(doc)
        raise typer.Exit(EXIT_OK)
    if fmt is Format.latex:
        typer.echo(latex_document(cl))
        raise typer.Exit(EXIT_OK)

    console.print(f"PPMC-QP derivation for gain set [bold]{cl.model.name}[/bold] — {D.message}")
    console.print(f"Interpretation: {cl.interpretation}", markup=False)
    kv_table(console, "Derived forms (symbolic)", ["name", "expression"],
             [[k, v] for k, v in D.symbolic_forms().items()])
    num = [[name, _fmt_matrix(getattr(cl, name))] for name in _MATRICES]
    num += [["sigma1(t)", str(cl.sigma(1))], ["sigma2(t)", str(cl.sigma(2))]]
    kv_table(console, "Numeric matrices (paper names)", ["name", "value"], num)
    kv_table(console, "Checks (proved with sympy)", ["check", "eq.", "result", "detail"],
             [[escape(c.name), escape(c.equation), "[green]pass[/green]" if c.passed else "[red]FAIL[/red]", escape(c.detail)]
              for c in D.checks], markup_cols=(0, 1, 2, 3))
    for diff in D.printed_differences:
        console.print(f"Print differs: {diff}", markup=False)
    if cl.degenerate:
        console.print(f"Remark 1 (degenerate gains): {cl.degenerate_description}", markup=False)
    else:
        console.print("Remark 1: not degenerate (k1 != l1 l2 and k2 != l1 + l2).")
    if pwa_out is not None:
        console.print(f"PWA closed loop ({variant.value}) written to {pwa_out}", markup=False)
