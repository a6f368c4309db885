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
        doc = cl.to_dict()
        if pwa_out is not None:
            doc["pwa_out"] = str(pwa_out)
            doc["pwa_variant"] = variant.value
        print_json(doc)
        raise typer.Exit(EXIT_OK)
    if fmt is Format.latex:
        lines = [f"% PPMC-QP derivation, gain set {cl.model.name}; {D.message}"]
        lines += [f"{name} = {tex}" for name, tex in D.latex_forms().items()]
        for name in _MATRICES:
            rows = np.atleast_2d(getattr(cl, name))
            body = r" \\ ".join(" & ".join(f"{x:.6g}" for x in row) for row in rows)
            lines.append(f"{name} = \\begin{{bmatrix}} {body} \\end{{bmatrix}}")
        typer.echo("\n".join(lines))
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
