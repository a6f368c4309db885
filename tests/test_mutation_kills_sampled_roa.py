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
