"""Kill tests for the region-of-attraction check of sampled certificates (issue 20, ppmc_verify/checker/sampled_roa.py).

Input: ``tests/data/sampled-roa-own.json``, the own options' certificate with its ``sampled.roa`` block as
``region_of_attraction`` writes it (the fixture of tests/test_sampled_roa.py, stored so that this file needs no
solver; regenerate with that fixture and ``json.dump`` if the certificate format changes).  Each test hand-edits one
hypothesis of the claim and names the check that must refuse it (or the one-line format error, spelled out here):
a zero or negative level, zero or negative Farkas multipliers, a non-symmetric or negative S-procedure matrix, a
proof moved to another escape set, inner boxes on and past the edge of the box.
"""

from __future__ import annotations

import copy
import json
from fractions import Fraction as F
from pathlib import Path

import pytest

from ppmc_verify.checker import sampled_roa
from ppmc_verify.checker.dispatch import validate_schema
from ppmc_verify.checker.sampled_roa import COVERS_ROA, check_roa
from ppmc_verify.errors import CertificateFormatError

CERT = json.loads((Path(__file__).resolve().parent / "data" / "sampled-roa-own.json").read_text())
N_CELLS, NAMES = 9, ["x1", "x2", "d_hat"]
_BASE: list = []


@pytest.fixture(autouse=True)
def _base_once(request, monkeypatch):
    """The base check (checker/discrete.py, 0.6 s, tested by its own files) is run for real once, on the stored
    certificate; every edit here touches only ``sampled.roa``, which the base check does not read, so the edited
    certificates reuse that result.  The first test below runs check_roa whole, base check included."""
    if request.node.name == "test_the_stored_claim_holds_and_says_what_it_covers":
        return
    if not _BASE:
        v, m = validate_schema(copy.deepcopy(CERT))
        _BASE.append(sampled_roa.check_base(copy.deepcopy(CERT), v, m))
    monkeypatch.setattr(sampled_roa, "check_base", lambda cert, variables, margins: _BASE[0])


def check(cert):
    v, m = validate_schema(cert)
    return check_roa(cert, v, m)


def edited(fn):
    c = copy.deepcopy(CERT)
    fn(c)
    return c


def roa(c):
    return c["sampled"]["roa"]


def esc(c, cell, coord, side):
    return next(e for e in roa(c)["escape"] if (e["cell"], e["coord"], e["side"]) == (cell, coord, side))


def refused(cert) -> str:
    with pytest.raises(CertificateFormatError) as e:
        check(cert)
    return str(e.value)


def test_the_stored_claim_holds_and_says_what_it_covers():
    res = check(copy.deepcopy(CERT))
    assert res.success, res.message
    assert res.kind == "sampled" and res.covers == COVERS_ROA
    names = [c.name for c in res.checks]
    assert names.count("roa level > 0") == 1 and names.count("escape sets listed") == 1
    assert sum(n.startswith("escape[") for n in names) == N_CELLS * 3 * 2
    assert sum(n.startswith("inner[") for n in names) == N_CELLS
    assert "escape[Omega0/unsat, x1 +]" in names and "escape[Omega2/sat-, d_hat -]" in names
    assert names.index("roa level > 0") < names.index("escape sets listed") < names.index("inner box in the box")
    gamma = F(roa(CERT)["level"])
    b = [F(x) for x in roa(CERT)["inner_box"]["half_widths"]]
    assert res.notes[-2:] == (f"roa.level gamma = {float(gamma):.4g}",
                              "inner box: " + ", ".join(f"|{s}| <= {float(x):.4g}" for s, x in zip(NAMES, b)))
    assert res.subject and res.sha256 == CERT["gainset_sha256"]


@pytest.mark.parametrize("level", ["0", "-1/2"])
def test_a_level_that_is_not_positive(level):
    res = check(edited(lambda c: roa(c).__setitem__("level", level)))
    assert not res.success and res.failing == "roa level > 0"


def _farkas(c, proof="escape"):
    if proof == "escape":
        return next(e for e in roa(c)["escape"] if e["kind"] == "infeasible")
    return next(e for e in roa(c)["inner_box"]["cells"] if e["kind"] == "infeasible")


@pytest.mark.parametrize("proof", ["escape", "inner"])
def test_farkas_multipliers_form_a_cone(proof):
    c = edited(lambda c: _farkas(c, proof).__setitem__("lambda", [str(2 * F(x)) for x in _farkas(c, proof)["lambda"]]))
    assert check(c).success


@pytest.mark.parametrize("proof", ["escape", "inner"])
def test_zero_farkas_multipliers_prove_nothing(proof):
    c = edited(lambda c: _farkas(c, proof).__setitem__("lambda", ["0"] * len(_farkas(c, proof)["lambda"])))
    res = check(c)  # the bound is 0, not < 0
    assert not res.success and res.failing.startswith(f"{proof}[")
    assert res.message.endswith("Farkas bound 0 (must be < 0, multipliers >= 0)")


@pytest.mark.parametrize("proof", ["escape", "inner"])
def test_a_negative_farkas_multiplier_is_refused(proof):
    def neg(c):  # one zero multiplier made slightly negative: the bound barely moves, the sign rule refuses it
        lam = _farkas(c, proof)["lambda"]
        lam[lam.index("0")] = "-1/1000000000000000000000000000000"
    res = check(edited(neg))
    assert not res.success and res.failing.startswith(f"{proof}[") and "multipliers >= 0" in res.message
    c = edited(lambda c: _farkas(c, proof).__setitem__("lambda", _farkas(c, proof)["lambda"][:-1]))
    assert "lambda: must be a list of" in refused(c)


def _lmi(c):
    return next(e for e in roa(c)["escape"] if e["kind"] == "lmi")


def test_the_s_procedure_matrix_must_be_symmetric_and_nonnegative():
    e0 = _lmi(CERT)
    label = f"escape[Omega{e0['cell'] // 3}/{['unsat', 'sat+', 'sat-'][e0['cell'] % 3]}, " \
            f"{NAMES[e0['coord']]} {'+' if e0['side'] > 0 else '-'}]"
    U = [[F(x) for x in r] for r in e0["U"]]
    i, j = next((i, j) for i in range(len(U)) for j in range(len(U)) if i != j and U[i][j] > 0)

    def asym(c):
        _lmi(c)["U"][i][j] = str(U[i][j] * 2)
    res = check(edited(asym))
    assert not res.success and res.failing == label and res.message.endswith("U must be symmetric with entries >= 0")

    def negative(c):
        a, b = min(((a, b) for a in range(len(U)) for b in range(len(U)) if a != b), key=lambda ab: U[ab[0]][ab[1]])
        _lmi(c)["U"][a][b] = _lmi(c)["U"][b][a] = "-1/1000000000000000000000000000000"  # the smallest pair
    res = check(edited(negative))
    assert not res.success and res.failing == label and res.message.endswith("U must be symmetric with entries >= 0")
    c = edited(lambda c: _lmi(c).__setitem__("U", [r[:-1] for r in _lmi(c)["U"][:-1]]))
    assert refused(c) == f"{label} U: must be {len(U)} x {len(U)}"


def test_a_failed_s_procedure_names_a_pivot_and_a_witness():
    res = check(edited(lambda c: roa(c).__setitem__("level", str(F(roa(c)["level"]) * 4))))
    assert not res.success and res.failing.startswith("escape[")
    assert "pivot " in res.message and "<= 0" in res.message
    assert res.witness and all(isinstance(x, str) for x in res.witness)


def test_a_proof_moved_to_the_other_side_is_refused():
    e = _lmi(CERT)
    k = (e["cell"], e["coord"], e["side"])
    other = esc(CERT, k[0], k[1], -k[2])

    def swap(c):
        a, b = esc(c, *k), esc(c, k[0], k[1], -k[2])
        for key in ("kind", "U", "lambda"):
            a.pop(key, None), b.pop(key, None)
        a.update({x: copy.deepcopy(other[x]) for x in other if x not in ("cell", "coord", "side")})
        b.update({x: copy.deepcopy(e[x]) for x in e if x not in ("cell", "coord", "side")})
    res = check(edited(swap))
    assert not res.success and res.failing.startswith("escape["), res.message


def test_the_escape_list():
    def drop_first(c):
        roa(c)["escape"].remove(esc(c, 0, 1, 1))
    res = check(edited(drop_first))
    assert not res.success and res.failing == "escape sets listed"
    assert res.message.endswith("escape set (0, 1, 1) has none")
    # the first missing triple in (cell, coord, side = +1, -1) order is named
    def drop_two(c):
        roa(c)["escape"].remove(esc(c, 8, 2, -1))
        roa(c)["escape"].remove(esc(c, 5, 0, -1))
    assert check(edited(drop_two)).message.endswith("escape set (5, 0, -1) has none")
    msg = "certificate: sampled.roa.escape[{}]: needs integer cell, coord and side +1 or -1, each triple once"
    for k, bad in enumerate([{"cell": N_CELLS, "coord": 0, "side": 1}, {"cell": -1, "coord": 0, "side": 1},
                             {"cell": 0, "coord": 3, "side": 1}, {"cell": 0, "coord": -1, "side": 1},
                             {"cell": 0, "coord": 0, "side": 0}, {"cell": "0", "coord": 0, "side": 1},
                             {"cell": 0, "coord": 0.0, "side": 1}, 5]):
        def put(c, bad=bad):
            roa(c)["escape"][0] = bad
        assert refused(edited(put)) == msg.format(0), bad

    def dup(c):
        roa(c)["escape"].append(copy.deepcopy(roa(c)["escape"][3]))
    assert refused(edited(dup)) == msg.format(len(CERT["sampled"]["roa"]["escape"]))

    def kind(c):
        esc(c, 0, 0, 1)["kind"] = "LMI"
    assert refused(edited(kind)) == "escape[Omega0/unsat, x1 +]: kind must be 'lmi' or 'infeasible'"


@pytest.mark.parametrize("where, value, message", [
    ("roa", None, "certificate: sampled.roa must be an object (level, escape, inner_box)"),
    ("roa", [1], "certificate: sampled.roa must be an object (level, escape, inner_box)"),
    ("escape", {"a": 1}, "certificate: sampled.roa.escape must be a list"),
    ("inner_box", None, "certificate: sampled.roa.inner_box must be an object"),
    ("cells", [{}] * (N_CELLS - 1), f"certificate: sampled.roa.inner_box.cells must list the {N_CELLS} cells"),
    ("cells", None, f"certificate: sampled.roa.inner_box.cells must list the {N_CELLS} cells"),
    ("half_widths", ["1/5", "1"], "sampled.roa.inner_box.half_widths: must be a list of 3 numbers"),
])
def test_malformed_blocks(where, value, message):
    def put(c):
        if where == "roa":
            c["sampled"]["roa"] = value
        elif where in ("cells", "half_widths"):
            roa(c)["inner_box"][where] = value
        else:
            roa(c)[where] = value
    assert refused(edited(put)) == message


def test_an_inner_cell_that_is_not_an_object():
    def put(c):
        roa(c)["inner_box"]["cells"][2] = 5
    assert refused(edited(put)) == "certificate: sampled.roa.inner_box.cells[2] must be an object"


def test_the_inner_box_edges():
    R = CERT["sampled"]["half_widths"]
    for i, bad in [(0, "0"), (1, "-1"), (2, str(F(R[2]) + F(1, 10**9)))]:
        def put(c, i=i, bad=bad):
            roa(c)["inner_box"]["half_widths"][i] = bad
        res = check(edited(put))
        assert not res.success and res.failing == "inner box in the box", (i, bad)
    # b_1 = R_1 exactly: "inside the box" (<=) holds; the level then refuses it (V > gamma out there)
    def edge(c):
        roa(c)["inner_box"]["half_widths"][0] = R[0]
    res = check(edited(edge))
    assert next(c for c in res.checks if c.name == "inner box in the box").passed
    # x1's inner half-width is already R_1 = 1/5 in the stored claim: that claim holds (above)
    assert F(roa(CERT)["inner_box"]["half_widths"][0]) == F(R[0])


def test_an_inner_box_grown_in_one_cell_fails_in_that_cell():
    def grow(c):
        b = roa(c)["inner_box"]["half_widths"]
        b[2] = str(min(F(CERT["sampled"]["half_widths"][2]), F(b[2]) * 40))
    res = check(edited(grow))
    assert not res.success and res.failing.startswith("inner["), res.message


# -- the survivors of the mutmut run (benchmarks/README.md): the escape row, the Farkas bound, shapes and details ----

def test_the_escape_row_by_hand():
    # n = 2, S = (R1, R2, 1) = (2, 1/4, 1): Phitilde^ = D^-1 Phibar D, row k scaled by S_j / S_k; rho_k = r sum_j S_j / S_k
    # (S is chosen so that sum_j S_j / S_k differs from sum_j 1 / (S_j S_k) and from sum_j S_j S_k)
    Phi = [[F(1), F(3), F(5)], [F(7), F(11), F(13)], [F(0), F(0), F(1)]]
    S, r = [F(2), F(1, 4), F(1)], F(1, 100)
    # k = 0: row (1, 3 (1/4) / 2, 5 / 2) = (1, 3/8, 5/2); rho_0 = r (2 + 1/4 + 1) / 2 = 13/800
    assert sampled_roa.escape_row(Phi, r, S, 0, 1) == [F(1), F(3, 8), F(5, 2) - (1 - F(13, 800))]
    assert sampled_roa.escape_row(Phi, r, S, 0, -1) == [F(-1), F(-3, 8), F(-5, 2) - (1 - F(13, 800))]
    # k = 1: row (7 * 2 * 4, 11, 13 * 4) = (56, 11, 52); rho_1 = r (2 + 1/4 + 1) * 4 = 13/100
    assert sampled_roa.escape_row(Phi, r, S, 1, 1) == [F(56), F(11), F(52) - (1 - F(13, 100))]
    assert sampled_roa.escape_row(Phi, F(0), S, 1, -1) == [F(-56), F(-11), F(-53)]


def _farkas_check(lam, G, beta):
    rec = sampled_roa.Recorder()
    sampled_roa._s_procedure(rec, "X", {"kind": "infeasible", "lambda": lam}, [], G, beta, "unused")
    return rec.checks[0]


def test_the_farkas_bound_adds_the_box_terms():
    # X = {zhat : g zhatbar >= 0, |zhat| <= 1} with g = (1, -1/2): zhat >= 1/2 is in the box -- X is NOT empty.
    # lambda = 1: w = (1, -1/2); w_n + |w_0| = 1/2 >= 0 (no proof); with the box term dropped or subtracted the bound
    # would read -1/2 or -3/2 < 0 and "prove" a non-empty set empty.
    c = _farkas_check(["1"], [[F(1), F(-1, 2)]], [F(1)])
    assert (c.passed, c.detail) == (False, "Farkas bound 0.5 (must be < 0, multipliers >= 0)")
    # g = (1, -2): zhat >= 2 misses the box: w_n + |w_0| = -1 < 0, empty
    c = _farkas_check(["1"], [[F(1), F(-2)]], [F(1)])
    assert (c.passed, c.detail) == (True, "empty: Farkas bound -1 < 0")
    # the box's half width counts: beta = 3 makes zhat >= 2 reachable again
    assert _farkas_check(["1"], [[F(1), F(-2)]], [F(3)]).detail == "Farkas bound 1 (must be < 0, multipliers >= 0)"
    # two rows: w = 2 (1, -3) + 1 (-1, 1) = (1, -5): -5 + 1 = -4 < 0
    assert _farkas_check(["2", "1"], [[F(1), F(-3)], [F(-1), F(1)]], [F(1)]).detail == "empty: Farkas bound -4 < 0"


def test_a_non_symmetric_u_is_a_failed_check_not_a_pass():
    rec = sampled_roa.Recorder()
    sampled_roa._s_procedure(rec, "X", {"kind": "lmi", "U": [["1", "1"], ["0", "1"]]}, [[F(1)]], [[F(1)], [F(1)]], [], "w")
    assert rec.checks[0].passed is False and rec.checks[0].detail == "U must be symmetric with entries >= 0"


def test_square_matrices_are_checked_in_both_dimensions():
    with pytest.raises(CertificateFormatError) as e:
        sampled_roa._sq([["1", "2"], ["3", "4"], ["5", "6"]], "W", 3)  # 3 rows of 2
    assert str(e.value) == "W: must be 3 x 3"
    with pytest.raises(CertificateFormatError) as e:
        sampled_roa._sq([["1", "2", "3"]] * 2, "W", 2)  # 2 rows of 3
    assert str(e.value) == "W: must be 2 x 2"
    with pytest.raises(CertificateFormatError) as e:
        sampled_roa._sq([["1"] * 65] * 65, "W", 65)
    assert str(e.value) == "W: 65 rows, more than the limit 64"
    with pytest.raises(CertificateFormatError) as e:
        sampled_roa._sq([["1"] * 65] * 64, "W", 64)
    assert str(e.value) == "W: 65 columns, more than the limit 64"
    with pytest.raises(CertificateFormatError) as e:
        sampled_roa._sq([["1", "x"], ["0", "1"]], "W", 2)
    assert str(e.value) == "W[0][1] = 'x': not a rational 'p/q' string"
    with pytest.raises(CertificateFormatError) as e:
        sampled_roa._vec(["1", "y"], "V", 2)
    assert str(e.value) == "V[1] = 'y': not a rational 'p/q' string"


def test_the_stored_maps_bounds_and_places_in_messages():
    def big(c):
        c["sampled"]["cells"][0]["Phibar"] = [["0"] * 4] * 33
    assert refused(edited(big)) == "sampled.cells[0].Phibar: 33 rows, more than the limit 32"

    def wide(c):
        c["sampled"]["cells"][0]["Phibar"] = [["0"] * 33] * 4
    assert refused(edited(wide)) == "sampled.cells[0].Phibar: 33 columns, more than the limit 32"

    def rad(c):
        c["sampled"]["cells"][0]["radius"] = "r"
    assert refused(edited(rad)) == "sampled.cells[0].radius = 'r': not a rational 'p/q' string"

    def lev(c):
        roa(c)["level"] = "g"
    assert refused(edited(lev)) == "sampled.roa.level = 'g': not a rational 'p/q' string"

    def hw(c):
        c["sampled"]["half_widths"] = ["1", "h", "1"]
    assert refused(edited(hw)) == "sampled.half_widths[1] = 'h': not a rational 'p/q' string"


def test_the_details_of_a_valid_claim():
    res = check(copy.deepcopy(CERT))
    by = {c.name: c.detail for c in res.checks}
    gamma = F(roa(CERT)["level"])
    assert by["roa level > 0"] == f"gamma = {float(gamma):.4g}"
    assert by["escape sets listed"] == "every (cell, coordinate, side) has a proof"
    assert by["inner box in the box"] == "0 < b_i <= R_i"
    inner = [c for c in res.checks if c.name.startswith("inner[")]
    assert inner and all(c.detail in ("V < gamma on the inner box",) or c.detail.startswith("empty: Farkas bound ")
                         for c in inner)
    assert any(c.detail == "V < gamma on the inner box" for c in inner)
    esc_ = [c for c in res.checks if c.name.startswith("escape[")]
    assert any(c.detail == f"V > gamma where the image leaves |{NAMES[0]}| <= R" for c in esc_)
    assert all(c.detail is not None for c in res.checks)  # the base check's details are carried over too
    assert [c.detail for c in res.checks[:len(_BASE[0].checks)]] == [c.detail for c in _BASE[0].checks]
