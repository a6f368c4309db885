"""Mutation testing of checker/system.py (issue 20): the PPMC loop (26)-(27) against matrices written by hand, the
``ppmc-verify/pwa`` v1 reader at every rule's boundary with each refusal's one line written out from the rule
(docs/pwa-format.md, docs/certificate-format.md "Limits"), accepted systems read field by field, the coordinates a
restricted mode keeps, and the canonical hash against hashlib over JSON typed out by hand."""

from __future__ import annotations

import copy
import hashlib
from fractions import Fraction as Q

import pytest

from ppmc_verify.checker import system as sy
from ppmc_verify.checker.parse import MAX_MODES, MAX_N, MAX_ROWS
from ppmc_verify.checker.system import ExactMode, ExactSystem
from ppmc_verify.errors import CertificateFormatError

KEYS = "['boundaries', 'constant_coordinate', 'description', 'format', 'modes', 'n', 'name', 'version']"


def M(*rows) -> list[list[Q]]:
    return [[Q(x) for x in r] for r in rows]


def mode(**kw) -> dict:
    return {"A": [[0, 1], [-1, -1]], "F": [[1, 0], [0, 1]], **kw}


def pwa(**kw) -> dict:
    return {"format": "ppmc-verify/pwa", "version": 1, "n": 2, "modes": [mode()], **kw}


def refused(data, **kw) -> str:
    with pytest.raises(CertificateFormatError) as e:
        sy.pwa_system(data, **kw)
    return str(e.value)


def test_limits_are_the_documented_ones() -> None:
    assert (MAX_N, MAX_MODES, MAX_ROWS) == (8, 16, 16)


# ---------------------------------------------------------------- the PPMC loop (25)-(27)
GAINS = {"controller": {"k1": 3, "k2": "4", "l1": "2/1", "l2": 5}}


def test_ppmc_matrices_by_hand() -> None:
    # l^T = [l1 l2, l1 + l2] = [10, 7]; E1 = [10 - 3, 7 - 4] = [7, 3] = -E2
    m = sy.ppmc_matrices(GAINS)
    assert m == {
        "A": M((0, 1), (-3, -4)),
        "G": M((0, 1), (-10, -7)),
        "A_bar": M((0, 1, 0), (-3, -4, 0), (0, 0, 0)),
        "G_bar": M((0, 1, 0), (-10, -7, 1), (0, 0, 0)),
        "F0": M((-3, -4, 0), (1, 0, 0), (0, 1, 0)),
        "F1": M((-10, -7, 1), (1, 0, 0), (0, 1, 0)),
        "F2": M((-10, -7, 1), (1, 0, 0), (0, 1, 0)),
        "E1": [Q(7), Q(3)],
        "E2": [Q(-7), Q(-3)],
        "E_bar1": M((-7, -3, 1), (0, 0, -1)),
        "E_bar2": M((7, 3, -1), (0, 0, 1)),
    }
    assert all(type(x) is Q for r in m["G_bar"] + m["E_bar2"] for x in r)
    # a fractional gain: l2 = 1/2 -> l^T = [1, 5/2], E1 = [1 - 3, 5/2 - 4]
    h = sy.ppmc_matrices({"controller": {"k1": 3, "k2": 4, "l1": 2, "l2": "1/2"}})
    assert h["G"] == M((0, 1), (-1, Q(-5, 2))) and h["E1"] == [Q(-2), Q(-3, 2)]


@pytest.mark.parametrize("gainset", [
    {}, None, 5, {"controller": 5}, {"controller": {"k1": 3, "k2": 4, "l1": 2}}, {"ctrl": GAINS["controller"]},
])
def test_ppmc_missing_gains(gainset) -> None:
    with pytest.raises(CertificateFormatError) as e:
        sy.ppmc_matrices(gainset)
    assert str(e.value) == "gainset: needs controller.k1, k2, l1, l2"


@pytest.mark.parametrize("key, value, message", [
    ("k2", "x", "gainset.controller.k2 = 'x': not a rational 'p/q' string"),
    ("k1", True, "gainset.controller.k1 = True: must be a number or a 'p/q' string"),
    ("l2", "1/0", "gainset.controller.l2 = '1/0': zero denominator"),
])
def test_ppmc_bad_gain_names_the_gain(key, value, message) -> None:
    g = copy.deepcopy(GAINS)
    g["controller"][key] = value
    with pytest.raises(CertificateFormatError) as e:
        sy.ppmc_matrices(g)
    assert str(e.value) == message


@pytest.mark.parametrize("variant", ["literal", "restricted-pd", "restricted-jr", "common"])
def test_ppmc_system_variants_by_hand(variant) -> None:
    A_bar, G_bar = M((0, 1, 0), (-3, -4, 0), (0, 0, 0)), M((0, 1, 0), (-10, -7, 1), (0, 0, 0))
    F0, Fi = M((-3, -4, 0), (1, 0, 0), (0, 1, 0)), M((-10, -7, 1), (1, 0, 0), (0, 1, 0))
    if variant == "common":
        F0 = Fi = M((1, 0, 0), (0, 1, 0))
    S0 = None if variant == "literal" else M((1, 0), (0, 1), (0, 0))
    s = sy.ppmc_system(GAINS, variant)
    assert s == ExactSystem(
        name="ppmc",
        modes=(ExactMode("Omega0", A_bar, F0, [], S0),
               ExactMode("Omega1", G_bar, Fi, M((-7, -3, 1), (0, 0, -1)), None),
               ExactMode("Omega2", G_bar, Fi, M((7, 3, -1), (0, 0, 1)), None)),
        boundaries=((0, 1, [Q(7), Q(3), Q(-1)]), (0, 2, [Q(-7), Q(-3), Q(1)])),
        jump_coordinate=2, constant_coordinate=None)
    assert s.n == 3 and s.modes[1].basis == M((1, 0, 0), (0, 1, 0), (0, 0, 1))
    assert s.modes[0].basis == (S0 if S0 is not None else M((1, 0, 0), (0, 1, 0), (0, 0, 1)))


def test_ppmc_system_missing_gain() -> None:
    with pytest.raises(CertificateFormatError) as e:
        sy.ppmc_system({"controller": {"k1": 1}}, "literal")
    assert str(e.value) == "gainset: needs controller.k1, k2, l1, l2"


# ---------------------------------------------------------------- kept coordinates and the common factor
def test_kept_coordinates_by_hand() -> None:
    A3 = M((0, 0, 0), (0, 0, 0), (0, 0, 0))
    F3 = M((1, 0, 0))
    assert sy.kept_coordinates(ExactMode("u", A3, F3, [], None), 3) == [0, 1, 2]
    assert sy.kept_coordinates(ExactMode("r", A3, F3, [], M((1, 0), (0, 1), (0, 0))), 3) == [0, 1]
    # range S = R^2 x {0} again, but no column is e_0 or e_1: both are kept only as combinations
    assert sy.kept_coordinates(ExactMode("c", A3, F3, [], M((1, 1), (1, -1), (0, 0))), 3) == [0, 1]
    # range S = span (1, 1, 0): no e_k in it
    assert sy.kept_coordinates(ExactMode("d", A3, F3, [], M((1,), (1,), (0,))), 3) == []
    A2, F2 = M((0, 0), (0, 0)), M((1, 0))
    assert sy.kept_coordinates(ExactMode("x", A2, F2, [], M((1,), (0,))), 2) == [0]
    assert sy.kept_coordinates(ExactMode("y", A2, F2, [], M((0,), (2,))), 2) == [1]


def test_common_factor_by_hand() -> None:
    A3, F3 = M((0, 0, 0), (0, 0, 0), (0, 0, 0)), M((1, 0, 0))
    modes = [ExactMode("u", A3, F3, [], None), ExactMode("r", A3, F3, [], M((1, 0), (0, 1), (0, 0)))]
    assert sy.common_factor(modes, 3) == M((1, 0, 0), (0, 1, 0))
    assert sy.common_factor(tuple(modes[:1]), 3) == M((1, 0, 0), (0, 1, 0), (0, 0, 1))
    drop0 = ExactMode("s", A3, F3, [], M((0, 0), (1, 0), (0, 1)))
    assert sy.common_factor([*modes, drop0], 3) == M((0, 1, 0))
    A2, F2 = M((0, 0), (0, 0)), M((1, 0))
    with pytest.raises(CertificateFormatError) as e:
        sy.common_factor([ExactMode("x", A2, F2, [], M((1,), (0,))), ExactMode("y", A2, F2, [], M((0,), (1,)))], 2)
    assert str(e.value) == "variant common: no coordinate is kept by every mode (no common V)"


# ---------------------------------------------------------------- accepted PWA systems, field by field
AFFINE = {
    "format": "ppmc-verify/pwa", "version": 1, "name": "affine-pair", "n": 3, "description": "free text",
    "constant_coordinate": 2,
    "modes": [
        {"name": "origin", "A": [[0, 1, 0], [-2, "-3/6", 0], [0, 0, 0]], "F": [[1, 0, 0], [0, 1, 0]],
         "E": [["1/2", 0, 1]], "S": [[1, 0], [0, 1], [0, 0]], "contains_origin": True},
        {"A": [[0, 1, 0], [-1, -1, 0.5], [0, 0, 0]], "F": [[1, 0, 0], [0, 1, "2/4"]],
         "E": [["-1/2", 0, -1], [0, 0, 1]], "S": None, "contains_origin": False},
    ],
    "boundaries": [{"modes": [0, 1], "h": ["1/2", 0, 1]}],
}


def test_an_affine_system_read_field_by_field() -> None:
    s = sy.pwa_system(copy.deepcopy(AFFINE))
    m0 = ExactMode("origin", M((0, 1, 0), (-2, Q(-1, 2), 0), (0, 0, 0)), M((1, 0, 0), (0, 1, 0)),
                   M((Q(1, 2), 0, 1)), M((1, 0), (0, 1), (0, 0)))
    m1 = ExactMode("mode1", M((0, 1, 0), (-1, -1, Q(1, 2)), (0, 0, 0)), M((1, 0, 0), (0, 1, Q(1, 2))),
                   M((Q(-1, 2), 0, -1), (0, 0, 1)), None)
    assert s == ExactSystem("affine-pair", (m0, m1), (), None, 2)
    assert s.boundaries == () and s.jump_coordinate is None and s.constant_coordinate == 2 and s.n == 3
    assert type(s.modes) is tuple and s.modes[0].S == M((1, 0), (0, 1), (0, 0)) and s.modes[1].S is None
    assert all(type(x) is Q for md in s.modes for r in md.A + md.F + md.E for x in r)
    # the common variant: every mode gets the selection of the coordinates all modes keep; A, E, S stay
    c = sy.pwa_system(copy.deepcopy(AFFINE), common=True)
    Fc = M((1, 0, 0), (0, 1, 0))
    assert c == ExactSystem("affine-pair", (ExactMode("origin", m0.A, Fc, m0.E, m0.S),
                                            ExactMode("mode1", m1.A, Fc, m1.E, None)), (), None, 2)


def test_defaults_of_an_accepted_system() -> None:
    s = sy.pwa_system({"format": "ppmc-verify/pwa", "version": 1, "n": 2,
                       "modes": [mode(), mode(E=None, S=None), mode(E=[])]})
    assert s.name == "pwa" and [m.name for m in s.modes] == ["mode0", "mode1", "mode2"]
    assert all(m.E == [] and m.S is None for m in s.modes)
    assert s.constant_coordinate is None and s.boundaries == ()
    assert sy.pwa_system(pwa(constant_coordinate=None)).constant_coordinate is None


def test_accepted_at_the_limits() -> None:
    one = sy.pwa_system(pwa(n=1, constant_coordinate=0, modes=[{"A": [[0]], "F": [[1]], "S": [[1]]}]))
    assert one.n == 1 and one.modes[0].S == M((1,)) and one.constant_coordinate == 0
    big = [[int(i == j) for j in range(MAX_N)] for i in range(MAX_N)]
    s = sy.pwa_system(pwa(n=MAX_N, constant_coordinate=MAX_N - 1, modes=[{"A": big, "F": big}]))
    assert s.n == 8 and s.constant_coordinate == 7 and s.modes[0].A == M(*big)
    many = [{"name": f"m{k}", "A": [[k]], "F": [[1]]} for k in range(MAX_MODES)]
    assert [m.A for m in sy.pwa_system(pwa(n=1, modes=many)).modes] == [M((k,)) for k in range(16)]
    rows = [[1, 0]] * MAX_ROWS
    s = sy.pwa_system(pwa(modes=[mode(F=rows, E=rows)]))
    assert s.modes[0].F == M(*rows) and s.modes[0].E == M(*rows)
    two = [mode(name="a"), mode(name="b")]
    bounds = [{"modes": [0, 1], "h": [1, 0]}] * (MAX_MODES * MAX_MODES)
    assert sy.pwa_system(pwa(modes=two, boundaries=bounds)).boundaries == ()
    assert sy.pwa_system(pwa(modes=two, boundaries=[])).boundaries == ()
    assert sy.pwa_system(pwa(modes=two, boundaries=None)).boundaries == ()
    assert sy.pwa_system(pwa(name="n" * 64)).name == "n" * 64
    assert [m.name for m in sy.pwa_system(pwa(modes=[mode(contains_origin=True), mode(contains_origin=False)]))
            .modes] == ["mode0", "mode1"]


# ---------------------------------------------------------------- refused PWA systems, one line each
HEAD = "system: must be a 'ppmc-verify/pwa' version 1 object"


@pytest.mark.parametrize("data", [
    [], "ppmc-verify/pwa", None, {"version": 1, "n": 2}, pwa(format="ppmc-verify/cert"), pwa(version=2),
    pwa(version=True), pwa(version="1"), pwa(version=1.0), {"format": "ppmc-verify/pwa", "n": 2},
])
def test_refused_header(data) -> None:
    assert refused(data) == HEAD


def test_refused_unknown_keys() -> None:
    assert refused(pwa(time="discrete")) == f"system: unknown key 'time' (allowed: {KEYS})"
    assert refused(pwa(zeta=1, alpha=2)) == f"system: unknown key 'alpha' (allowed: {KEYS})"
    assert refused(pwa(**{"k" * 50: 1})) == f"system: unknown key '{'k' * 40}...' (allowed: {KEYS})"
    assert refused(pwa(**{"k" * 40: 1})) == f"system: unknown key '{'k' * 40}' (allowed: {KEYS})"


@pytest.mark.parametrize("n, shown", [
    (0, "0"), (MAX_N + 1, "9"), (-1, "-1"), (True, "True"), ("3", "'3'"), (2.0, "2.0"), (None, "None"),
    ("x" * 30, "'" + "x" * 19 + "..."),
])
def test_refused_n(n, shown) -> None:
    assert refused(pwa(n=n)) == f"system.n = {shown}: must be an integer 1..8 (limit)"


@pytest.mark.parametrize("modes", [[], [mode(name=f"m{k}") for k in range(MAX_MODES + 1)], "x", None, {"0": mode()}])
def test_refused_mode_count(modes) -> None:
    assert refused(pwa(modes=modes)) == "system.modes: must be a list of 1..16 modes (limit)"


@pytest.mark.parametrize("n, const, shown", [
    (2, -1, "-1"), (2, 2, "2"), (2, True, "True"), (2, False, "False"), (2, "1", "'1'"), (2, 1.0, "1.0"),
    (1, 1, "1"), (3, 3, "3"), (2, "y" * 30, "'" + "y" * 19 + "..."),
])
def test_refused_constant_coordinate(n, const, shown) -> None:
    A = [[0] * n for _ in range(n)]
    message = f"system.constant_coordinate = {shown}: must be a coordinate index 0..{n - 1} or absent"
    assert refused(pwa(n=n, constant_coordinate=const, modes=[{"A": A, "F": A}])) == message


@pytest.mark.parametrize("value, shown", [("", "''"), ("a" * 65, "'" + "a" * 39 + "..."), (5, "5"), (None, "None")])
def test_refused_system_name(value, shown) -> None:
    rule = "must be a non-empty printable string of at most 64 characters"
    assert refused(pwa(name=value)) == f"system.name = {shown}: {rule}"
    assert refused(pwa(modes=[mode(), mode(name=value)])) == f"system.modes[1].name = {shown}: {rule}"


def test_refused_mode_shapes_and_keys() -> None:
    for md in (5, ["A", "F"], "AF", {"A": [[0, 1], [0, 0]]}, {"F": [[1, 0]]}, {}):
        assert refused(pwa(modes=[md])) == "system.modes[0]: needs 'A' and 'F'"
    assert refused(pwa(modes=[mode(), {"F": [[1, 0]]}])) == "system.modes[1]: needs 'A' and 'F'"
    assert refused(pwa(modes=[mode(G=1)])) == "system.modes[0]: unknown key 'G'"
    assert refused(pwa(modes=[mode(zz=1, E2=2)])) == "system.modes[0]: unknown key 'E2'"
    assert refused(pwa(modes=[mode(), mode(**{"q" * 50: 1})])) == f"system.modes[1]: unknown key '{'q' * 40}...'"
    assert refused(pwa(modes=[mode(**{"q" * 40: 1})])) == f"system.modes[0]: unknown key '{'q' * 40}'"
    assert refused(pwa(modes=[mode(name="a\tb")])) == ("system.modes[0].name = 'a\\\\tb': must be a non-empty "
                                                        "printable string of at most 64 characters")


def test_refused_duplicate_mode_names() -> None:
    three = [mode(name="x"), mode(name="y"), mode(name="x")]
    assert refused(pwa(modes=three)) == ("system.modes[2].name = 'x': the same name as system.modes[0] "
                                         "(mode names must be unique)")
    # a default name counts too: mode 1 without a name is "mode1"
    assert refused(pwa(modes=[mode(name="y"), mode(name="mode2"), mode()])) == (
        "system.modes[2].name = 'mode2': the same name as system.modes[1] (mode names must be unique)")


SIZES = "system.modes[0]: matrix sizes do not match n = 2"


@pytest.mark.parametrize("key, value, message", [
    ("A", [[0, 1], [0, 0], [0, 0]], "system.modes[0].A: 3 rows, more than the limit 2"),
    ("A", [[0, 1, 0], [0, 0, 0]], "system.modes[0].A: 3 columns, more than the limit 2"),
    ("A", [[0, 1]], SIZES),
    ("A", [[0], [1]], SIZES),
    ("A", [], SIZES),
    ("A", "x", "system.modes[0].A: must be a matrix (list of rows)"),
    ("A", [[0, "x"], [0, 0]], "system.modes[0].A[0][1] = 'x': not a rational 'p/q' string"),
    ("F", "x", "system.modes[0].F: must be a matrix (list of rows)"),
    ("F", [[1, 0]] * (MAX_ROWS + 1), "system.modes[0].F: 17 rows, more than the limit 16"),
    ("F", [[1, 0, 0]], "system.modes[0].F: 3 columns, more than the limit 2"),
    ("F", [[1]], SIZES),
    ("F", [[1, "1/0"]], "system.modes[0].F[0][1] = '1/0': zero denominator"),
    ("F", [], "system.modes[0].F: every mode needs the same (nonzero) number of rows (T is shared)"),
    ("E", "x", "system.modes[0].E: must be a matrix (list of rows)"),
    ("E", [[1, 0]] * (MAX_ROWS + 1), "system.modes[0].E: 17 rows, more than the limit 16"),
    ("E", [[1, 0, 0]], "system.modes[0].E: 3 columns, more than the limit 2"),
    ("E", [[1]], SIZES),
    ("E", [[1, 0], [1]], "system.modes[0].E: rows of unequal length"),
    ("S", "x", "system.modes[0].S: must be a matrix (list of rows)"),
    ("S", [[1], [0], [0]], "system.modes[0].S: 3 rows, more than the limit 2"),
    ("S", [[1, 0, 0], [0, 1, 0]], "system.modes[0].S: 3 columns, more than the limit 2"),
    ("S", [[1]], "system.modes[0].S: must be an n x k matrix of full column rank"),
    ("S", [[1, 1], [1, 1]], "system.modes[0].S: must be an n x k matrix of full column rank"),
    ("S", [[], []], "system.modes[0].S: must be an n x k matrix of full column rank"),
    ("S", [], "system.modes[0].S: must be an n x k matrix of full column rank"),
    ("S", [["x"], [0]], "system.modes[0].S[0][0] = 'x': not a rational 'p/q' string"),
    ("contains_origin", 1, "system.modes[0].contains_origin: must be true or false"),
    ("contains_origin", "yes", "system.modes[0].contains_origin: must be true or false"),
    ("contains_origin", None, "system.modes[0].contains_origin: must be true or false"),
])
def test_refused_mode_matrices(key, value, message) -> None:
    assert refused(pwa(modes=[mode(**{key: value})])) == message


def test_refused_f_row_counts_differ() -> None:
    two = [mode(), mode(F=[[1, 0]])]
    assert refused(pwa(modes=two)) == ("system.modes[1].F: every mode needs the same (nonzero) number of rows "
                                       "(T is shared)")
    # the sizes are checked before the row counts, the row counts before contains_origin
    assert refused(pwa(modes=[mode(), mode(F=[[1]])])) == "system.modes[1]: matrix sizes do not match n = 2"
    assert refused(pwa(modes=[mode(), mode(F=[[1, 0]], contains_origin=1)])) == (
        "system.modes[1].F: every mode needs the same (nonzero) number of rows (T is shared)")


B256 = MAX_MODES * MAX_MODES


@pytest.mark.parametrize("bounds, shown", [
    ("z" * 50, "'" + "z" * 39 + "..."), ({}, "{}"), ({"modes": [0, 1]}, "{'modes': [0, 1]}"), (5, "5"),
    ([{"modes": [0, 1], "h": [1, 0]}] * (B256 + 1), "[{'modes': [0, 1], 'h': [1, 0]}, {'modes..."),
])
def test_refused_boundaries_list(bounds, shown) -> None:
    two = [mode(name="a"), mode(name="b")]
    message = f"system.boundaries = {shown}: must be a list of at most 256 boundaries, or absent"
    assert refused(pwa(modes=two, boundaries=bounds)) == message


GOOD = {"modes": [0, 1], "h": [1, 0]}


@pytest.mark.parametrize("entry, message", [
    (5, "system.boundaries[1]: needs 'modes' (two indices) and 'h'"),
    ({"h": [1, 0]}, "system.boundaries[1]: needs 'modes' (two indices) and 'h'"),
    ({"modes": 5, "h": [1, 0]}, "system.boundaries[1]: needs 'modes' (two indices) and 'h'"),
    ({"modes": (0, 1), "h": [1, 0]}, "system.boundaries[1]: needs 'modes' (two indices) and 'h'"),
    ({"modes": [0, 1, 1], "h": [1, 0]}, "system.boundaries[1]: needs 'modes' (two indices) and 'h'"),
    ({"modes": [0], "h": [1, 0]}, "system.boundaries[1]: needs 'modes' (two indices) and 'h'"),
    ({"modes": [0, 0], "h": [1, 0]}, "system.boundaries[1].modes = [0, 0]: not two distinct mode indices"),
    ({"modes": [1, 1], "h": [1, 0]}, "system.boundaries[1].modes = [1, 1]: not two distinct mode indices"),
    ({"modes": [0, 2], "h": [1, 0]}, "system.boundaries[1].modes = [0, 2]: not two distinct mode indices"),
    ({"modes": [-1, 0], "h": [1, 0]}, "system.boundaries[1].modes = [-1, 0]: not two distinct mode indices"),
    ({"modes": [True, 0], "h": [1, 0]}, "system.boundaries[1].modes = [True, 0]: not two distinct mode indices"),
    ({"modes": [1.0, 0], "h": [1, 0]}, "system.boundaries[1].modes = [1.0, 0]: not two distinct mode indices"),
    ({"modes": [0, "x" * 50], "h": [1, 0]},
     "system.boundaries[1].modes = [0, '" + "x" * 35 + "...: not two distinct mode indices"),
    ({"modes": [0, 1]}, "system.boundaries[1].h: must be a matrix (list of rows)"),
    ({"modes": [0, 1], "h": [1, 0, 0]}, "system.boundaries[1].h: 3 columns, more than the limit 2"),
    ({"modes": [0, 1], "h": [1]}, "system.boundaries[1]: h needs 2 entries"),
    ({"modes": [0, 1], "h": []}, "system.boundaries[1]: h needs 2 entries"),
    ({"modes": [1, 0], "h": ["a", 0]}, "system.boundaries[1].h[0][0] = 'a': not a rational 'p/q' string"),
])
def test_refused_boundary_entries(entry, message) -> None:
    two = [mode(name="a"), mode(name="b")]
    assert refused(pwa(modes=two, boundaries=[GOOD, entry])) == message


def test_refused_common_without_a_shared_coordinate() -> None:
    split = [mode(name="x", S=[[1], [0]]), mode(name="y", S=[[0], [1]])]
    assert sy.pwa_system(pwa(modes=split)).modes[1].S == M((0,), (1,))
    assert refused(pwa(modes=split), common=True) == "variant common: no coordinate is kept by every mode (no common V)"


# ---------------------------------------------------------------- the canonical hash
def test_system_sha256_against_hand_written_canonical_json() -> None:
    s = sy.pwa_system({"format": "ppmc-verify/pwa", "version": 1, "name": "h", "n": 1,
                       "modes": [{"name": "m", "A": [[-0.5]], "F": [[1]]}]})
    text = ('{"constant_coordinate":null,"modes":[{"A":[["-1/2"]],"E":[],"F":[["1"]],"S":null,"name":"m"}],'
            '"n":1,"name":"h"}')
    assert sy.system_sha256(s) == hashlib.sha256(text.encode("utf-8")).hexdigest()
    r = sy.pwa_system({"format": "ppmc-verify/pwa", "version": 1, "name": "h", "n": 1, "constant_coordinate": 0,
                       "modes": [{"name": "m", "A": [["-2/4"]], "F": [[1]], "E": [[3]], "S": [[2]]}]})
    text = ('{"constant_coordinate":0,"modes":[{"A":[["-1/2"]],"E":[["3"]],"F":[["1"]],"S":[["2"]],"name":"m"}],'
            '"n":1,"name":"h"}')
    assert sy.system_sha256(r) == hashlib.sha256(text.encode("utf-8")).hexdigest()


def test_system_sha256_invariances_and_changes() -> None:
    base = copy.deepcopy(AFFINE)
    h0 = sy.system_sha256(sy.pwa_system(base))

    def h(edit) -> str:
        d = copy.deepcopy(AFFINE)
        edit(d)
        return sy.system_sha256(sy.pwa_system(d))

    def entry(value):
        return lambda d: d["modes"][1]["A"][1].__setitem__(2, value)

    same = [entry("1/2"), entry("2/4"), entry(0.5), lambda d: d.__setitem__("description", "other text"),
            lambda d: d.pop("description"), lambda d: d["modes"][0].__setitem__("contains_origin", False),
            lambda d: d["modes"][1].pop("contains_origin"), lambda d: d.pop("boundaries"),
            lambda d: d.__setitem__("boundaries", [{"modes": [1, 0], "h": [0, 1, 0]}]),
            lambda d: d["modes"][1].pop("S"), lambda d: d["modes"][1].__setitem__("name", "mode1")]
    assert [h(e) for e in same] == [h0] * len(same)

    def three_to_four(d) -> None:
        d["n"] = 4
        d.pop("boundaries")  # (they do not count, see above)
        for md in d["modes"]:
            for key in ("A", "F", "E"):  # one more column, and A one more row; S one more row
                md[key] = [r + [0] for r in md[key]]
            md["A"] = md["A"] + [[0, 0, 0, 0]]
        d["modes"][0]["S"] = d["modes"][0]["S"] + [[0, 0]]

    changed = [lambda d: d.__setitem__("name", "affine-pair2"), three_to_four,
               lambda d: d.__setitem__("constant_coordinate", 1), lambda d: d.pop("constant_coordinate"),
               lambda d: d["modes"][0].__setitem__("name", "origin2"), entry("1/3"),
               lambda d: d["modes"][1]["F"][0].__setitem__(0, 2), lambda d: d["modes"][1]["E"][1].__setitem__(2, 2),
               lambda d: d["modes"][1].__setitem__("E", []), lambda d: d["modes"][0].__setitem__("S", None),
               lambda d: d["modes"][0].__setitem__("S", [[1, 0], [1, 1], [0, 0]]),
               lambda d: d["modes"][1].__setitem__("S", [[1, 0, 0], [0, 1, 0], [0, 0, 1]])]
    hashes = [h(e) for e in changed]
    assert h0 not in hashes and len(set(hashes)) == len(hashes)
