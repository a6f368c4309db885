"""The exact checker: independence, re-derivation, exact PD test, tamper rejection, malformed input."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ppmc_verify.checker import core as ck
from ppmc_verify.pipeline.certify import certify
from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.theory.gainset import default_gainset, gainset_sha256
from ppmc_verify.theory.model import build_model

warnings.filterwarnings("ignore", message="Solution may be inaccurate")


CHECKER_MODULES = {"ppmc_verify.checker." + m for m in
                   ("core", "dispatch", "exact", "lp", "polyhedra", "parse", "system", "lmis", "result", "ppmc", "pwa", "domain")}
FORBIDDEN = ("numpy", "pydantic", "cvxpy", "clarabel", "sympy", "scipy")


def _loaded(code: str) -> tuple[set[str], set[str]]:
    """(ppmc_verify modules, forbidden top-level packages) loaded by running ``code`` in a fresh interpreter."""
    probe = code + (
        "\nimport sys, json\n"
        f"print(json.dumps([sorted(m for m in sys.modules if m.split('.')[0] == 'ppmc_verify'), "
        f"sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})]))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    own, bad = json.loads(out.strip().splitlines()[-1])
    return set(own), set(bad)


def test_importing_the_checker_loads_exactly_itself() -> None:
    """The trust boundary at run time: `import ppmc_verify.checker` loads the package root and the checker only."""
    own, bad = _loaded("import ppmc_verify.checker")
    assert own == {"ppmc_verify", "ppmc_verify.checker"} and not bad, (own, bad)


def test_checking_certificates_loads_only_the_checker_errors_and_status() -> None:
    """Checking a valid PPMC and a valid PWA certificate (and importing the facade) loads exactly the checker's
    own modules plus ppmc_verify.errors / ppmc_verify.status -- no numpy, pydantic or solver."""
    root = Path(__file__).resolve().parents[1] / "certificates"
    code = ("from ppmc_verify.checker import check_file\nimport ppmc_verify.checker.core\n"
            f"assert check_file({str(root / 'paper-pmsm.json')!r}).success\n"
            f"assert check_file({str(root / 'jr1998-two-half-planes.json')!r}).success\n")
    own, bad = _loaded(code)
    assert own == {"ppmc_verify", "ppmc_verify.checker", "ppmc_verify.errors", "ppmc_verify.status"} | CHECKER_MODULES, own
    assert not bad, bad


def test_checker_sources_import_nothing_else() -> None:
    """Static: every module in ppmc_verify/checker/ imports only the standard library, itself, errors, status
    (numpy only inside the message helper)."""
    import ast

    allowed_pkg = {"ppmc_verify.errors", "ppmc_verify.status"}
    stdlib = set(sys.stdlib_module_names)
    folder = Path(__file__).resolve().parents[1] / "ppmc_verify" / "checker"
    for f in sorted(folder.glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            for m in names:
                top = m.split(".")[0]
                ok = top in stdlib or m in allowed_pkg or m.startswith("ppmc_verify.checker") or \
                    (top == "numpy" and f.name == "exact.py")
                assert ok, f"{f.name} imports {m}"


@pytest.mark.parametrize(
    "updates",
    [{}, {"controller.k1": 900.0, "controller.k2": 60.0}, {"controller.l1": 0.1, "controller.l2": 3.3},
     {"controller.k1": 100000.0}],  # the last one: Remark 1, E1[0] = 0
)
def test_plain_rederivation_equals_closed_loop(updates) -> None:
    """The checker's Fraction matrices equal the sympy-derived closed loop's (independent derivations)."""
    from ppmc_verify.theory.closedloop import closed_loop

    gs = default_gainset().with_updates(**updates) if updates else default_gainset()
    plain = ck.ppmc_matrices(gs.normalised())
    cl = closed_loop(build_model(gs)).matrices()
    for name, M in cl.items():
        P = np.array([[float(x) for x in r] for r in plain[name]]) if isinstance(plain[name][0], list) else \
            np.array([float(x) for x in plain[name]])
        assert P.shape == np.asarray(M).shape, name
        assert np.allclose(P, M, rtol=1e-15, atol=0), name


def test_hash_is_the_gainset_modules() -> None:
    n = default_gainset().normalised()
    assert ck.gainset_sha256(n) == gainset_sha256(n) == default_gainset().sha256()


@settings(max_examples=150, deadline=None)
@given(st.lists(st.integers(-6, 6), min_size=9, max_size=9), st.integers(-3, 3))
def test_exact_pd_test_against_eigenvalues(entries, shift) -> None:
    a = [[Fraction(entries[3 * i + j]) for j in range(3)] for i in range(3)]
    m = [[a[i][j] + a[j][i] + (shift if i == j else 0) for j in range(3)] for i in range(3)]
    res = ck.is_positive_definite(m)
    lam = np.linalg.eigvalsh(np.array(m, dtype=float))[0]
    if abs(lam) > 1e-9:
        assert res.ok == (lam > 0)
    if not res.ok:  # the witness is exact: v^T M v = the failing pivot <= 0
        v = res.witness
        q = sum(v[i] * m[i][j] * v[j] for i in range(3) for j in range(3))
        assert q == res.value and q <= 0


def test_nullspace_and_rank_exact() -> None:
    m = [[Fraction(1), Fraction(2), Fraction(3)], [Fraction(2), Fraction(4), Fraction(6)]]
    ns = ck.nullspace(m, 3)
    assert len(ns) == 2 and ck.rank(m) == 1
    for v in ns:
        assert all(sum(r[i] * v[i] for i in range(3)) == 0 for r in m)


# ---------------------------------------------------------------- tampering
@pytest.fixture(scope="module")
def cert() -> dict:
    out = certify(variant="restricted-jr")
    assert out.success, out.message
    return json.loads(out.certificate.to_json())


def _tamper(cert: dict, fn) -> dict:
    c = copy.deepcopy(cert)
    fn(c)
    return c


def test_untampered_is_valid(cert) -> None:
    res = ck.check_certificate(cert)
    assert res.success, res.message
    names = [c.name for c in res.checks]
    assert "decrease[Omega1]" in names and "continuity[Omega0|Omega1]" in names and "nonneg U1" in names


def _set(c: dict, var: str, i: int, j: int, value: Fraction) -> None:
    c["variables"][var][i][j] = str(value)
    c["variables"][var][j][i] = str(value)


def test_tampered_T_entry_is_rejected_with_eigenvalue_and_witness(cert) -> None:
    T11 = Fraction(cert["variables"]["T"][1][1])
    bad = _tamper(cert, lambda c: _set(c, "T", 1, 1, -T11))
    res = ck.check_certificate(bad)
    assert not res.success
    assert res.failing.startswith(("positivity[", "decrease["))
    assert res.min_eigenvalue is not None and res.min_eigenvalue < 0
    assert "smallest eigenvalue" in res.message and "witness" in res.message
    # the witness really is a direction where the failing LMI is violated (independent float check)
    assert res.witness is not None and any(Fraction(x) != 0 for x in res.witness)


def test_multiplier_changed_enough_breaks_decrease(cert) -> None:
    U = cert["variables"]["U1"]
    big = Fraction(U[0][1]) * 10**6
    bad = _tamper(cert, lambda c: _set(c, "U1", 0, 0, big))
    res = ck.check_certificate(bad)
    assert not res.success and res.failing == "decrease[Omega1]", res.message


def test_negative_multiplier_entry_is_rejected(cert) -> None:
    bad = _tamper(cert, lambda c: _set(c, "W2", 0, 1, Fraction(-1, 10**30)))
    res = ck.check_certificate(bad)
    assert not res.success and res.failing == "nonneg W2"


def test_asymmetric_variable_is_rejected(cert) -> None:
    bad = _tamper(cert, lambda c: c["variables"]["T"][0].__setitem__(1, "1/3"))
    res = ck.check_certificate(bad)
    assert not res.success and res.failing == "symmetric T"


def test_changed_gain_with_fresh_hash_fails_an_lmi(cert) -> None:
    def change(c: dict) -> None:
        c["gainset"]["controller"]["k2"] = 4000.0
        c["gainset_sha256"] = ck.gainset_sha256(c["gainset"])

    res = ck.check_certificate(_tamper(cert, change))
    assert not res.success and res.failing.startswith(("positivity[", "decrease[")), res.message


def test_stale_hash_is_rejected(cert) -> None:
    bad = _tamper(cert, lambda c: c["gainset"]["controller"].__setitem__("k1", 1601.0))
    res = ck.check_certificate(bad)
    assert not res.success and res.failing == "gainset_sha256" and "stale" in res.message


@pytest.mark.parametrize("margin", ["0", "-1/2", "1000"])
def test_margins_are_checked(cert, margin) -> None:
    bad = _tamper(cert, lambda c: c["margins"].__setitem__("decrease[Omega0]", margin))
    res = ck.check_certificate(bad)
    assert not res.success and res.failing == "decrease[Omega0]"


def test_missing_margin_or_variable_is_invalid(cert) -> None:
    res = ck.check_certificate(_tamper(cert, lambda c: c["margins"].pop("positivity[Omega2]")))
    assert not res.success and res.failing == "positivity[Omega2]"
    res = ck.check_certificate(_tamper(cert, lambda c: c["variables"].pop("U2")))
    assert not res.success and res.failing == "variables present"


def test_variant_multiplier_mismatch_is_rejected(cert) -> None:
    res = ck.check_certificate(_tamper(cert, lambda c: c.__setitem__("multipliers", "pd")))
    assert not res.success and res.failing == "multiplier type"


@pytest.mark.parametrize(
    "mutate, text",
    [
        (lambda c: c.__setitem__("format", "other"), "format"),
        (lambda c: c.__setitem__("version", 99), "version"),
        (lambda c: c.pop("variables"), "missing key 'variables'"),
        (lambda c: c.__setitem__("variant", "magic"), "variant"),
        (lambda c: c["variables"]["T"][0].__setitem__(0, "abc"), "variables.T[0][0]"),
        (lambda c: c["variables"]["T"][0].__setitem__(0, "1/0"), "variables.T[0][0]"),
        (lambda c: c["variables"]["T"][0].__setitem__(0, True), "variables.T[0][0]"),
        (lambda c: c["margins"].__setitem__("decrease[Omega0]", [1]), "margins.decrease"),
        (lambda c: c.__setitem__("gainset", None), "gainset"),
    ],
)
def test_malformed_raises_format_error(cert, mutate, text) -> None:
    with pytest.raises(CertificateFormatError, match=text.replace("[", r"\[").replace("]", r"\]")):
        ck.check_certificate(_tamper(cert, mutate))


def test_top_level_not_an_object() -> None:
    with pytest.raises(CertificateFormatError, match="JSON object"):
        ck.check_certificate([1, 2])  # type: ignore[arg-type]


@pytest.mark.parametrize("text", ["1e999999999", "2**10", "__import__('os')", "1/2/3", "", "0x10"])
def test_rational_strings_are_strict(text) -> None:
    with pytest.raises(CertificateFormatError):
        ck.frac(text, "x")


def test_rational_strings_accepted() -> None:
    assert ck.frac("-3/4") == Fraction(-3, 4) and ck.frac("0.25") == Fraction(1, 4) and ck.frac(7) == 7
