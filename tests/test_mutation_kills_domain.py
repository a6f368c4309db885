"""Kill tests for the checker's gain-set domain rules (issue 20, ppmc_verify/checker/domain.py).

The reference is the gain-set format's rules as documented (docs/gainset-format.md, docs/limits.md), written here
by hand: each rule's edges (accepted on the edge, refused one step past it), the one-line messages spelled out in
full, a key that is absent is not checked, a later key is checked after an absent one, and p0 > p_inf of (7)
strictly.  The base case is the paper's stored gain set (certificates/paper-pmsm.json), which the checker accepts.
"""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import pytest

from ppmc_verify.checker.domain import check_gainset
from ppmc_verify.errors import CertificateFormatError

GS = json.loads((Path(__file__).resolve().parents[1] / "certificates" / "paper-pmsm.json").read_text())["gainset"]


def with_(dotted: str, value, base: dict | None = None) -> dict:
    g = copy.deepcopy(GS if base is None else base)
    node = g
    *path, last = dotted.split(".")
    for k in path:
        node = node.setdefault(k, {})
    node[last] = value
    return g


def refused(g, where: str = "gainset") -> str:
    with pytest.raises(CertificateFormatError) as e:
        check_gainset(g, where) if where != "gainset" else check_gainset(g)
    return str(e.value)


def test_the_paper_gainset_and_an_empty_one_pass():
    assert check_gainset(copy.deepcopy(GS)) is None
    assert check_gainset({}) is None  # every rule applies only where its key is present


@pytest.mark.parametrize("value", [[1], "gainset", 5, None])
def test_a_gainset_that_is_not_an_object(value):
    assert refused(value) == "gainset: must be an object"
    assert refused(value, "certificate.gainset") == "certificate.gainset: must be an object"


POS = "must lie within 1e-12 .. 1e+12 (a positive parameter; docs/limits.md)"
RATE = "must lie within 1e-12 .. 1e+06 Hz (docs/limits.md)"
NONNEG = "must lie within 0 .. 1e+12 (docs/limits.md)"
NUM = "must be at most 1e+12 in magnitude (docs/limits.md)"
COUNT = "must be a whole number within 1 .. 1e+12 (pole pairs are counted)"
INERTIA = "must lie in (-1, 10) (J_true = (1 + inertia_error) J > 0)"
DELAY = "must lie within 0 .. 1 (a fraction of the sample period)"
LINES = "must be an integer 1 .. 1e7"

EDGES_OK = [("controller.L", 1e-12), ("controller.L", 10**12), ("controller.L", "1200"), ("plant.J", 1e12),
            ("controller.sample_rate", 10**6), ("controller.sample_rate", 1e-12), ("plant.B", 0), ("plant.B", 0.0),
            ("plant.B", 10**12), ("initial.theta", -10**12), ("initial.theta", 10**12), ("initial.theta", 0.0),
            ("initial.theta", 1e-84), ("initial.omega", -1e-84),
            ("plant.n_p", 1), ("plant.n_p", 10**12), ("plant.n_p", 5.0), ("plant.inertia_error", -0.999),
            ("plant.inertia_error", 9.999), ("implementation.delay_samples", 0), ("implementation.delay_samples", 1),
            ("implementation.encoder_lines", 1), ("implementation.encoder_lines", 10**7),
            ("reference.omega", 0), ("disturbance.delta1", 0)]


@pytest.mark.parametrize("dotted, value", EDGES_OK)
def test_values_on_the_edge_of_their_rule_pass(dotted, value):
    assert check_gainset(with_(dotted, value)) is None


EDGES_BAD = [("controller.L", 0, "0", POS), ("controller.L", 9.99e-13, "9.99e-13", POS),
             ("controller.L", 10**12 + 1, "1000000000001", POS), ("controller.L", -1200, "-1200", POS),
             ("controller.L", "0", "'0'", POS), ("plant.J", 0, "0", POS), ("ppc.lambda", 0, "0", POS),
             ("controller.sample_rate", 10**6 + 1, "1000001", RATE), ("controller.sample_rate", 0, "0", RATE),
             ("plant.B", -1, "-1", NONNEG), ("plant.B", 10**12 + 1, "1000000000001", NONNEG),
             ("initial.theta", -10**12 - 1, "-1000000000001", NUM), ("reference.amplitude", 2e12, "2000000000000.0", NUM),
             ("plant.n_p", 4.5, "4.5", COUNT), ("plant.n_p", 0, "0", COUNT), ("plant.n_p", 10**12 + 1, "1000000000001", COUNT),
             ("plant.inertia_error", -1, "-1", INERTIA), ("plant.inertia_error", 10, "10", INERTIA),
             ("implementation.delay_samples", 1.5, "1.5", DELAY), ("implementation.delay_samples", -0.5, "-0.5", DELAY),
             ("implementation.encoder_lines", 0, "0", LINES), ("implementation.encoder_lines", 10**7 + 1, "10000001", LINES),
             ("implementation.encoder_lines", 2.5, "2.5", LINES), ("disturbance.delta0", 0, "0", POS),
             ("performance.p2.a", 0, "0", POS), ("implementation.current_loop_tau", 0, "0", POS)]


@pytest.mark.parametrize("dotted, value, shown, rule", EDGES_BAD)
def test_values_past_the_edge_of_their_rule_are_refused_in_one_line(dotted, value, shown, rule):
    assert refused(with_(dotted, value)) == f"gainset.{dotted} = {shown}: {rule}"
    assert refused(with_(dotted, value), "bundle.gainset") == f"bundle.gainset.{dotted} = {shown}: {rule}"


def test_an_absent_key_does_not_stop_the_checks_of_the_later_keys():
    # plant.J is the first rule; without it (and without the whole plant) the later keys are still checked
    g = with_("controller.L", 0)
    del g["plant"]["J"]
    assert refused(g) == f"gainset.controller.L = 0: {POS}"
    g["plant"] = 5  # a non-object on the path: its keys are absent, the checks go on
    assert refused(g) == f"gainset.controller.L = 0: {POS}"
    assert refused({"plant": {"B": 0.0}, "controller": {"L": 0}}) == f"gainset.controller.L = 0: {POS}"
    assert check_gainset({"plant": 5, "controller": [0]}) is None


@pytest.mark.parametrize("value, shown", [(True, "True"), (False, "False"), (None, "None"), ([1], "[1]"),
                                          ({"v": 1}, "{'v': 1}")])
def test_a_value_that_is_not_a_number(value, shown):
    assert refused(with_("controller.k1", value)) == f"gainset.controller.k1 = {shown}: must be a number"
    assert refused(with_("controller.k1", value), "c.gs") == f"c.gs.controller.k1 = {shown}: must be a number"


def test_a_string_that_is_not_a_rational_names_its_field():
    assert refused(with_("controller.k1", "abc")) == "gainset.controller.k1 = 'abc': not a rational 'p/q' string"
    assert refused(with_("controller.k1", "abc"), "x") == "x.controller.k1 = 'abc': not a rational 'p/q' string"


DIGITS = "as an exact rational this float has more than 100 digits (limit; |x| about 1e-84 .. 1e100, or write 'p/q')"


@pytest.mark.parametrize("dotted, value", [("performance.p1.a", 5e-324), ("initial.theta", -5e-324),
                                           ("initial.omega", sys.float_info.min), ("plant.B", 1e-310),
                                           ("initial.theta", 1e-85)])
def test_subnormal_and_tiny_floats_are_refused_by_the_digit_limit(dotted, value):
    # the digit limit of parse.frac (a 2^-1022 float has a 308-digit denominator) refuses every |x| < ~1e-84: it is
    # the rule for subnormals (domain.py's own subnormal test was unreachable behind it and is gone)
    assert refused(with_(dotted, value)) == f"gainset.{dotted} = {value!r}: {DIGITS}"
    assert refused(with_(dotted, value), "q") == f"q.{dotted} = {value!r}: {DIGITS}"


CHOICES = {"plant.model": ["pmsm", "generic"], "implementation.observer_current": ["saturated", "commanded"],
           "implementation.observer_discretisation": ["euler", "exact-hold", "tustin"],
           "implementation.current_loop": ["ideal", "first-order"],
           "implementation.velocity": ["exact", "backward_difference", "encoder"],
           "implementation.infeasible_fallback": ["midpoint", "baseline", "c1", "c2"]}


@pytest.mark.parametrize("dotted", sorted(CHOICES))
def test_choices(dotted):
    for ok in CHOICES[dotted]:
        assert check_gainset(with_(dotted, ok)) is None
    for bad, shown in [("fast", "'fast'"), (1, "1"), (None, "None"), (CHOICES[dotted][0].upper(), repr(CHOICES[dotted][0].upper()))]:
        assert refused(with_(dotted, bad)) == f"gainset.{dotted} = {shown}: must be one of {CHOICES[dotted]}"
        assert refused(with_(dotted, bad), "w") == f"w.{dotted} = {shown}: must be one of {CHOICES[dotted]}"


def test_the_boolean_option():
    d = "implementation.current_bound_in_qp"
    assert check_gainset(with_(d, True)) is None and check_gainset(with_(d, False)) is None
    for bad, shown in [(1, "1"), (0, "0"), ("true", "'true'"), (None, "None")]:
        assert refused(with_(d, bad)) == f"gainset.{d} = {shown}: must be true or false"
        assert refused(with_(d, bad), "w") == f"w.{d} = {shown}: must be true or false"


@pytest.mark.parametrize("side", ["p1", "p2"])
def test_p0_must_exceed_p_inf_strictly(side):
    g = with_(f"performance.{side}.p0", 0.1)  # p_inf = 0.1: equal is refused
    assert refused(g) == (f"gainset.performance.{side}.p0 = 0.1: must be greater than p_inf = 0.1 "
                          "(rule p0 > p_inf > 0 of (7))")
    g = with_(f"performance.{side}.p0", 0.05)
    assert refused(g, "v") == (f"v.performance.{side}.p0 = 0.05: must be greater than p_inf = 0.1 "
                               "(rule p0 > p_inf > 0 of (7))")
    # "1/10" is exactly 1/10, below the binary64 0.1 (= 0.1000000000000000055...): refused; "2/10" passes
    assert "must be greater than p_inf" in refused(with_(f"performance.{side}.p0", "1/10"))
    assert check_gainset(with_(f"performance.{side}.p0", "2/10")) is None
    assert check_gainset(with_(f"performance.{side}.p0", 0.1000000000000001)) is None
    # only one of the two present: nothing to compare
    g = copy.deepcopy(GS)
    del g["performance"][side]["p_inf"]
    g["performance"][side]["p0"] = 0.01
    assert check_gainset(g) is None
    g = copy.deepcopy(GS)
    del g["performance"][side]["p0"]
    assert check_gainset(g) is None


def test_the_first_rule_broken_is_the_one_named():
    g = with_("controller.L", 0, with_("plant.J", 0))
    assert refused(g) == f"gainset.plant.J = 0: {POS}"
    g = with_("implementation.velocity", "fast", with_("controller.L", 0))
    assert refused(g) == f"gainset.controller.L = 0: {POS}"  # numbers before choices


def test_a_long_value_is_cut_to_40_characters_in_every_message():
    long_num = "1" + "0" * 59  # 60 digits: > 1e12; its repr (62 characters with the quotes) is cut to 40 + "..."
    cut = repr(long_num)[:40] + "..."
    assert refused(with_("controller.L", long_num)) == f"gainset.controller.L = {cut}: {POS}"
    lst = list(range(30))
    assert refused(with_("controller.L", lst)) == f"gainset.controller.L = {repr(lst)[:40]}...: must be a number"
    word = "x" * 60
    w = repr(word)[:40] + "..."
    assert refused(with_("implementation.velocity", word)) == (
        f"gainset.implementation.velocity = {w}: must be one of ['exact', 'backward_difference', 'encoder']")
    assert refused(with_("implementation.current_bound_in_qp", word)) == (
        f"gainset.implementation.current_bound_in_qp = {w}: must be true or false")
    p0, pinf = "1." + "0" * 50 + "2", "1." + "0" * 50 + "3"  # p0 < p_inf, both 54 characters
    g = with_("performance.p1.p_inf", pinf, with_("performance.p1.p0", p0))
    assert refused(g) == (f"gainset.performance.p1.p0 = {repr(p0)[:40]}...: must be greater than "
                          f"p_inf = {repr(pinf)[:40]}... (rule p0 > p_inf > 0 of (7))")
