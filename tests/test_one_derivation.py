"""One trusted derivation of the PPMC loop (27): the checker's (checker/system.py).

Every command rests its (29) verdict on :func:`ppmc_verify.checker.system.ppmc_system`
(``check`` through lmi/ppmc.py, ``certify`` and ``check-cert`` through the written file).  The
synthesis side's former copy of the derivation lives on here only, as the independent
cross-check: both must give the same exact system for every variant and gain set.
"""

from __future__ import annotations

import ast
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from ppmc_verify.checker import system as cks
from ppmc_verify.lmi.exact import ExactMode, ExactSystem, frac
from ppmc_verify.theory.gainset import default_gainset

PKG = Path(__file__).resolve().parents[1] / "ppmc_verify"


# ---------------------------------------------------------------- the duplicate (formerly lmi/exact.py)
def dup_ppmc_matrices(gainset: dict[str, Any]) -> dict[str, Any]:
    """The matrices of (26)-(27) and Theorem 2, re-derived in Fractions from the gains.

    A, G (26); A_bar, G_bar (27); F0, F1 = F2 with l^T = [l1 l2, l1 + l2]
    (interpretation 5); E1 = [l1 l2 - k1, l1 + l2 - k2] = -E2 (25); E_bar_i of Theorem 2.
    """
    try:
        c = gainset["controller"]
        k1, k2, l1, l2 = (frac(c[k]) for k in ("k1", "k2", "l1", "l2"))
    except (KeyError, TypeError):
        raise ValueError("gainset: needs controller.k1, k2, l1, l2") from None
    o, z = Fraction(1), Fraction(0)
    a, b = l1 * l2, l1 + l2
    E1 = [a - k1, b - k2]
    E2 = [-E1[0], -E1[1]]
    return {
        "A": [[z, o], [-k1, -k2]],
        "G": [[z, o], [-a, -b]],
        "A_bar": [[z, o, z], [-k1, -k2, z], [z, z, z]],
        "G_bar": [[z, o, z], [-a, -b, o], [z, z, z]],
        "F0": [[-k1, -k2, z], [o, z, z], [z, o, z]],
        "F1": [[-a, -b, o], [o, z, z], [z, o, z]],
        "F2": [[-a, -b, o], [o, z, z], [z, o, z]],
        "E1": E1,
        "E2": E2,
        "E_bar1": [[-E1[0], -E1[1], o], [z, z, -o]],
        "E_bar2": [[-E2[0], -E2[1], -o], [z, z, o]],
    }


def dup_ppmc_system(gainset: dict[str, Any], variant: str) -> ExactSystem:
    """The PPMC closed loop (27) as a PWA system for ``variant`` (interpretations 4, 6).

    xbar = [x1, x2, s] with s = -sigma_1 in Omega_1, s = sigma_2 in Omega_2 and
    s = 0 in Omega_0; the boundaries are E_1^T x + sigma_1 = 0 (h = [E_1, -1])
    and E_2^T x + sigma_2 = 0 (h = [E_2, 1]).  "literal": Omega_0 in R^3 as
    printed; otherwise Omega_0 restricted to R^2 x {0}.  "common": one
    quadratic form in x for all modes (F_j = [I_2 0]).
    """
    m = dup_ppmc_matrices(gainset)
    o, z = Fraction(1), Fraction(0)
    S0 = None if variant == "literal" else [[o, z], [z, o], [z, z]]
    if variant == "common":
        F0 = F1 = F2 = [[o, z, z], [z, o, z]]
    else:
        F0, F1, F2 = m["F0"], m["F1"], m["F2"]
    E1, E2 = m["E1"], m["E2"]
    return ExactSystem(
        name="ppmc",
        modes=(
            ExactMode("Omega0", m["A_bar"], F0, [], S0),
            ExactMode("Omega1", m["G_bar"], F1, m["E_bar1"]),
            ExactMode("Omega2", m["G_bar"], F2, m["E_bar2"]),
        ),
        boundaries=((0, 1, [E1[0], E1[1], -o]), (0, 2, [E2[0], E2[1], o])),
        jump_coordinate=2,
    )


# ---------------------------------------------------------------- the tests
GAINS = [{}, {"controller.k1": 900.0, "controller.k2": 60.0}, {"controller.l1": 0.1, "controller.l2": 3.3},
         {"controller.k1": 100000.0}, {"controller.k1": 1234.5, "controller.l2": 0.07}]


@pytest.mark.parametrize("variant", ["literal", "restricted-pd", "restricted-jr", "common"])
@pytest.mark.parametrize("updates", GAINS)
def test_the_checker_and_the_duplicate_derivation_agree(updates: dict[str, float], variant: str) -> None:
    gs = (default_gainset().with_updates(**updates) if updates else default_gainset()).normalised()
    mine, theirs = dup_ppmc_system(gs, variant), cks.ppmc_system(gs, variant)
    assert theirs.name == mine.name and theirs.jump_coordinate == mine.jump_coordinate
    assert [tuple(b) for b in theirs.boundaries] == [tuple(b) for b in mine.boundaries]
    assert len(theirs.modes) == len(mine.modes) == 3
    for a, b in zip(theirs.modes, mine.modes):
        assert (a.name, a.A, a.F, a.E, a.S) == (b.name, b.A, b.F, b.E, b.S), (variant, a.name)
    assert cks.ppmc_matrices(gs) == dup_ppmc_matrices(gs)


def test_the_cross_check_can_fail() -> None:
    """A changed gain changes both systems: the comparison above is not vacuous."""
    gs = default_gainset().normalised()
    other = default_gainset().with_updates(**{"controller.k2": 61.0}).normalised()
    assert cks.ppmc_system(gs, "restricted-jr").modes[0].A != dup_ppmc_system(other, "restricted-jr").modes[0].A


def test_only_the_checker_derives_the_ppmc_loop() -> None:
    """No module outside checker/ defines its own exact PPMC derivation (ppmc_system / ppmc_matrices)."""
    found = []
    for path in sorted(PKG.rglob("*.py")):
        if "checker" in path.relative_to(PKG).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and node.name in ("ppmc_system", "ppmc_matrices"):
                found.append(f"{path.relative_to(PKG)}:{node.lineno} {node.name}")
    assert not found, found


def test_check_synthesis_is_checked_against_the_checkers_system(monkeypatch: pytest.MonkeyPatch) -> None:
    """lmi/ppmc.py (the LMI stage of `check`) hands the checker's system to the synthesis."""
    from ppmc_verify import lmi
    from ppmc_verify.lmi import ppmc as lp
    from ppmc_verify.theory.model import build_model

    seen: list[Any] = []

    def spy(pwa: Any, **kw: Any) -> Any:
        seen.append(kw["exact"])
        raise RuntimeError("stop")  # no solve needed

    monkeypatch.setattr(lp, "synthesize", spy)
    m = build_model(default_gainset())
    with pytest.raises(RuntimeError):
        lmi.synthesize_ppmc(m, "restricted-jr")
    assert isinstance(seen[0], cks.ExactSystem)
    assert seen[0] == cks.ppmc_system(default_gainset().normalised(), "restricted-jr")
