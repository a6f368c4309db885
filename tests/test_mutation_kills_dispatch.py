"""Mutation testing of checker/dispatch.py (issue 20): every rule of the common schema at its boundary with its
one-line message, the ``kind`` -> module table, the strict file reading, ``bind`` and its helpers.

Every expected message is written here from the rule it states (field, value, rule); the hashes are hashlib's over
canonical JSON built here by hand; the certificates are the shipped ones, copied and edited with ``json``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from fractions import Fraction as Q
from pathlib import Path
from typing import Any

import pytest

from conftest import DELETE, edited_at
from ppmc_verify.checker import discrete, dispatch, performance_cert, ppmc, pwa, sampled_roa
from ppmc_verify.checker.result import Check, CheckResult
from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.status import Status

ROOT = Path(__file__).resolve().parents[1]
PPMC = json.loads((ROOT / "certificates" / "paper-pmsm.json").read_text())
PWA = json.loads((ROOT / "certificates" / "jr1998-two-half-planes.json").read_text())
PERF = json.loads((ROOT / "certificates" / "paper-pmsm-performance.json").read_text())
ROA = json.loads((ROOT / "tests" / "data" / "sampled-roa-own.json").read_text())
KIND_LIST = "['ppmc', 'pwa', 'sampled', 'sampled-performance']"
PPMC_VARIANTS = "['literal', 'restricted-pd', 'restricted-jr', 'common']"


def refused(cert: Any) -> str:
    with pytest.raises(CertificateFormatError) as e:
        dispatch.validate_schema(cert)
    return str(e.value)


def edited(base: dict[str, Any], **changes: Any) -> dict[str, Any]:
    c = copy.deepcopy(base)
    for k, v in changes.items():
        if v is KeyError:
            del c[k]
        else:
            c[k] = v
    return c


# ---------------------------------------------------------------- the schema, rule by rule
@pytest.mark.parametrize("cert, msg", [
    ([], "certificate: top level must be a JSON object"),
    (None, "certificate: top level must be a JSON object"),
    (edited(PPMC, format="x"), "certificate: format = 'x': must be 'ppmc-verify/certificate'"),
    (edited(PPMC, format=KeyError), "certificate: format = None: must be 'ppmc-verify/certificate'"),
    (edited(PPMC, format="f" * 50), "certificate: format = '" + "f" * 39 + "...: must be 'ppmc-verify/certificate'"),
    (edited(PPMC, version=2), "certificate: version = 2: this checker reads version 1 (an integer)"),
    (edited(PPMC, version=0), "certificate: version = 0: this checker reads version 1 (an integer)"),
    (edited(PPMC, version=True), "certificate: version = True: this checker reads version 1 (an integer)"),
    (edited(PPMC, version=1.0), "certificate: version = 1.0: this checker reads version 1 (an integer)"),
    (edited(PPMC, version="1"), "certificate: version = '1': this checker reads version 1 (an integer)"),
    (edited(PPMC, version=KeyError), "certificate: version = None: this checker reads version 1 (an integer)"),
    (edited(PPMC, version="v" * 30), "certificate: version = '" + "v" * 19 + "...: this checker reads version 1 "
                                     "(an integer)"),
    (edited(PPMC, scaling=KeyError, tool=KeyError), "certificate: missing key 'scaling'"),  # the first in the list
    (edited(PPMC, kind="bogus"), f"certificate: kind = 'bogus': must be one of {KIND_LIST}"),
    (edited(PPMC, kind=5), f"certificate: kind = 5: must be one of {KIND_LIST}"),
    (edited(PPMC, kind=["ppmc"]), f"certificate: kind = ['ppmc']: must be one of {KIND_LIST}"),  # unhashable
    (edited(PPMC, kind="k" * 50), "certificate: kind = '" + "k" * 39 + f"...: must be one of {KIND_LIST}"),
    (edited(PPMC, variant="x"), f"certificate: variant = 'x': must be one of {PPMC_VARIANTS} for kind 'ppmc'"),
    (edited(PPMC, variant=3), f"certificate: variant = 3: must be one of {PPMC_VARIANTS} for kind 'ppmc'"),
    (edited(PPMC, variant=["common"]), f"certificate: variant = ['common']: must be one of {PPMC_VARIANTS} for kind "
                                       "'ppmc'"),
    (edited(PPMC, variant="w" * 50), "certificate: variant = '" + "w" * 39 + f"...: must be one of {PPMC_VARIANTS} "
                                     "for kind 'ppmc'"),
    (edited(PWA, variant="literal"), "certificate: variant = 'literal': must be one of ['nonneg', 'pd', 'common'] "
                                     "for kind 'pwa'"),
    (edited(PERF, variant="pwq"), "certificate: variant = 'pwq': must be one of ['ellipsoid'] for kind "
                                  "'sampled-performance'"),
    (edited(ROA, variant="ellipsoid"), "certificate: variant = 'ellipsoid': must be one of ['pwq', 'common'] for "
                                       "kind 'sampled'"),
    (edited(PPMC, multipliers="psd"), "certificate: multipliers = 'psd': must be one of ['nonneg', 'pd']"),
    (edited(PPMC, multipliers=None), "certificate: multipliers = None: must be one of ['nonneg', 'pd']"),
    (edited(PPMC, multipliers=["pd"]), "certificate: multipliers = ['pd']: must be one of ['nonneg', 'pd']"),
    (edited(PPMC, multipliers="m" * 50), "certificate: multipliers = '" + "m" * 39 + "...: must be one of "
                                         "['nonneg', 'pd']"),
    (edited(PWA, multipliers="common"), "certificate: multipliers = 'common': must be one of ['nonneg', 'pd']"),
    (edited(PERF, multipliers="pd"), "certificate: multipliers = 'pd': must be one of ['nonneg']"),
    (edited(ROA, multipliers="pd"), "certificate: multipliers = 'pd': must be one of ['nonneg']"),
    (edited(PPMC, gainset=None), "certificate: gainset must be an object for a PPMC certificate"),
    (edited(PPMC, gainset=[]), "certificate: gainset must be an object for a PPMC certificate"),
    (edited(PWA, system=[]), "certificate: a 'pwa' certificate needs the 'system' object"),
    (edited(PWA, system=KeyError), "certificate: a 'pwa' certificate needs the 'system' object"),
    (edited(PWA, system_sha256=KeyError), "certificate: missing key 'system_sha256'"),
    (edited(PPMC, variables={}), "certificate: variables must be a non-empty object"),
    (edited(PPMC, variables=[["1"]]), "certificate: variables must be a non-empty object"),
    (edited(PPMC, margins={}), "certificate: margins must be a non-empty object"),
    (edited(PPMC, margins="1"), "certificate: margins must be a non-empty object"),
    (edited(PPMC, variables={f"V{k}": [[k]] for k in range(34)}),
     "certificate: variables has 34 entries, more than the limit 33"),  # 2 MAX_MODES + 1
    (edited(PPMC, margins={f"m{k}": "1" for k in range(65)}),
     "certificate: margins has 65 entries, more than the limit 64"),  # 4 MAX_MODES
    (edited(PPMC, variables={"T": "x"}), "variables.T: must be a matrix (list of rows)"),
    (edited(PPMC, variables={"T": [[1]] * 17}), "variables.T: 17 rows, more than the limit 16"),
    (edited(PPMC, variables={"T": [[1] * 17]}), "variables.T: 17 columns, more than the limit 16"),
    (edited(PPMC, variables={"K" * 50: 1}), "variables." + "K" * 40 + "...: must be a matrix (list of rows)"),
    (edited(PPMC, margins={"m": "abc"}), "margins.m = 'abc': not a rational 'p/q' string"),
    (edited(PPMC, margins={"M" * 50: "abc"}), "margins." + "M" * 40 + "... = 'abc': not a rational 'p/q' string"),
    (edited(PPMC, margins={"m": True}), "margins.m = True: must be a number or a 'p/q' string"),
])
def test_every_schema_rule_refuses_with_its_line(cert, msg) -> None:
    assert refused(cert) == msg


@pytest.mark.parametrize("key", ["kind", "gainset", "gainset_sha256", "variant", "multipliers", "scaling", "variables",
                                 "variables_float", "margins", "solver", "tool"])
def test_every_required_key_is_required(key) -> None:
    assert refused(edited(PPMC, **{key: KeyError})) == f"certificate: missing key {key!r}"


def test_the_exact_numbers_and_the_limits_themselves_are_accepted() -> None:
    variables, margins = dispatch.validate_schema(PPMC)
    assert variables == {k: [[Q(x) for x in r] for r in v] for k, v in PPMC["variables"].items()}
    assert margins == {k: Q(v) for k, v in PPMC["margins"].items()}
    assert all(type(x) is Q for v in variables.values() for r in v for x in r)
    big = edited(PPMC, variables={f"V{k}": [[k, "1/3"]] for k in range(33)}, margins={f"m{k}": k for k in range(64)})
    variables, margins = dispatch.validate_schema(big)
    assert len(variables) == 33 and variables["V7"] == [[Q(7), Q(1, 3)]]
    assert len(margins) == 64 and margins["m5"] == 5
    square = edited(PPMC, variables={"T": [[1] * 16] * 16})
    assert dispatch.validate_schema(square)[0]["T"] == [[1] * 16] * 16
    # a pwa certificate has no gain set (null): the rule is for kind ppmc only; its system and hash are there
    assert PWA["gainset"] is None
    assert set(dispatch.validate_schema(PWA)[0]) == set(PWA["variables"])
    for cert in (PERF, ROA):
        assert set(dispatch.validate_schema(cert)[1]) == set(cert["margins"])


def test_every_kind_reaches_its_module() -> None:
    assert dispatch.kind_module("ppmc") is ppmc and dispatch.kind_module("pwa") is pwa
    assert dispatch.kind_module("sampled") is discrete
    assert dispatch.kind_module("sampled-performance") is performance_cert
    with pytest.raises(KeyError):
        dispatch.kind_module("bogus")


# ---------------------------------------------------------------- check_certificate: routing and what it adds
def _stub(tag: str):
    def check(cert, variables, margins):
        return CheckResult(Status.HOLDS, [Check(tag, True, f"{len(variables)} {len(margins)}")], "stub",
                           kind=cert["kind"], bound=(("x", 1),), gainset="stub")
    return check


@pytest.fixture
def stubs(monkeypatch):
    for mod in (ppmc, pwa, discrete, performance_cert):
        monkeypatch.setattr(mod, "check", _stub(mod.__name__.rsplit(".", 1)[1]))
    monkeypatch.setattr(sampled_roa, "check_roa", _stub("roa"))


OPTIONS = ("rate_hz", "velocity", "delay_samples", "observer_discretisation", "observer_current",
           "current_bound_in_qp", "inertia_mismatch")


def test_check_certificate_routes_by_kind_and_roa(stubs) -> None:
    def via(cert):
        res = dispatch.check_certificate(cert)
        return res.checks[0].name, res
    name, res = via(ROA)
    assert name == "roa" and res.checks[0].detail == f"{len(ROA['variables'])} {len(ROA['margins'])}"
    opts = ROA["sampled"]["options"]
    assert res.bound == tuple((k, opts[k]) for k in OPTIONS) + (("current_loop", "ideal"),)
    assert res.gainset == ROA["gainset"] and res.kind == "sampled"
    no_roa = copy.deepcopy(ROA)
    del no_roa["sampled"]["roa"]
    assert via(no_roa)[0] == "discrete"
    assert via(edited(ROA, sampled=[]))[0] == "discrete"
    name, res = via(PERF)
    assert name == "performance_cert" and res.bound[-1] == ("current_loop", "ideal")
    assert res.bound[:-1] == tuple((k, PERF["sampled"]["options"][k]) for k in OPTIONS)
    name, res = via(edited(PPMC, sampled={"roa": {}}))  # an roa block binds only a sampled certificate
    assert name == "ppmc" and res.bound == () and res.gainset == PPMC["gainset"]
    name, res = via(PWA)
    assert name == "pwa" and res.bound == () and res.gainset is None
    assert via(edited(PWA, gainset=[1]))[1].gainset is None  # only an object is a gain set


def test_a_kind_without_a_binding_entry_binds_nothing(stubs, monkeypatch) -> None:
    monkeypatch.setitem(dispatch.KINDS, "extra", "ppmc_verify.checker.ppmc")
    res = dispatch.check_certificate(edited(PPMC, kind="extra"))
    assert res.checks[0].name == "ppmc" and res.bound == ()
    b = dispatch.bind(res, kind="ppmc", sha256="0" * 64, what="g.toml")
    assert b.message == "invalid: binding: g.toml is a ppmc input but the certificate is of kind 'extra'"


# ---------------------------------------------------------------- reading files
@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # short relative paths: the messages show them whole
    return tmp_path


@pytest.mark.parametrize("data, msg", [
    (b" " * 1_000_001, "certificate 'c.json': larger than the limit of 1000000 bytes"),
    (b'{"a": "\xff"}', "c.json: certificate: not UTF-8 text"),
    (b'{"a": 1,}', "c.json: certificate: not valid JSON (Expecting property name enclosed in double quotes at line 1)"),
    (b"[1, 2]", "c.json: certificate: top level must be a JSON object"),
    (b"3", "c.json: certificate: top level must be a JSON object"),
    (b'"{}"', "c.json: certificate: top level must be a JSON object"),
])
def test_reading_a_bad_file(here, data, msg) -> None:
    (here / "c.json").write_bytes(data)
    for read in (dispatch.read_certificate, dispatch.load_json, dispatch.check_path, dispatch.check_file):
        with pytest.raises(CertificateFormatError) as e:
            read("c.json")
        assert str(e.value) == msg


def test_reading_at_the_size_limit_and_a_good_file(here) -> None:
    (here / "c.json").write_bytes(b'{"a": 1}' + b" " * (1_000_000 - 8))
    assert dispatch.read_certificate("c.json") == {"a": 1}
    text = (ROOT / "certificates" / "paper-pmsm.json").read_text()
    (here / "p.json").write_text(text)
    assert dispatch.read_certificate("p.json") == json.loads(text) == dispatch.load_json(Path("p.json"))


def test_check_path_names_the_file_and_returns_the_data(here) -> None:
    (here / "c.json").write_text(json.dumps(edited(PPMC, variant="x")))
    with pytest.raises(CertificateFormatError) as e:
        dispatch.check_path("c.json")
    assert str(e.value) == f"c.json: certificate: variant = 'x': must be one of {PPMC_VARIANTS} for kind 'ppmc'"
    with pytest.raises(CertificateFormatError) as e:
        dispatch.check_file("c.json")
    assert str(e.value).startswith("c.json: certificate: variant = 'x'")
    (here / "p.json").write_text(json.dumps(PPMC))
    data, res = dispatch.check_path("p.json")
    assert data == PPMC and res.success and res.kind == "ppmc" and res.gainset == PPMC["gainset"]
    assert res.message == f"valid: all {len(res.checks)} checks passed exactly" and all(c.passed for c in res.checks)
    assert dispatch.check_file("p.json").to_dict() == res.to_dict()


# ---------------------------------------------------------------- system_file_sha256
SYSTEM = {"format": "ppmc-verify/pwa", "version": 1, "name": "tiny", "n": 2, "description": "not hashed",
          "modes": [{"name": "left", "A": [[-1, 0.5], ["2/4", -2]], "F": [[1, 0], [0, 1]], "E": [[-1, 0]]},
                    {"name": "right", "A": [[-1, 0], [0, "-6/3"]], "F": [[1, 0], [0, 1]], "E": [[1, 0]],
                     "contains_origin": True}]}


def test_system_file_sha256_against_hashlib(here) -> None:
    (here / "s.json").write_text(json.dumps(SYSTEM))
    canonical = ('{"constant_coordinate":null,"modes":['
                 '{"A":[["-1","1/2"],["1/2","-2"]],"E":[["-1","0"]],"F":[["1","0"],["0","1"]],"S":null,"name":"left"},'
                 '{"A":[["-1","0"],["0","-2"]],"E":[["1","0"]],"F":[["1","0"],["0","1"]],"S":null,"name":"right"}],'
                 '"n":2,"name":"tiny"}')
    assert dispatch.system_file_sha256("s.json") == (hashlib.sha256(canonical.encode()).hexdigest(), "tiny")
    bad = dict(SYSTEM, version=2)
    (here / "b.json").write_text(json.dumps(bad))
    with pytest.raises(CertificateFormatError) as e:
        dispatch.system_file_sha256("b.json")
    assert str(e.value) == "b.json: system: must be a 'ppmc-verify/pwa' version 1 object"
    (here / "j.json").write_text("{")
    with pytest.raises(CertificateFormatError) as e:
        dispatch.system_file_sha256("j.json")
    assert str(e.value) == ("j.json: system: not valid JSON (Expecting property name enclosed in double quotes at "
                            "line 1)")


# ---------------------------------------------------------------- the helpers of bind
def test_resolve() -> None:
    d = {"a": {"b": 0, "c": {"d": "x"}}, "e": None}
    assert dispatch._resolve(d, "a.b") == 0 and dispatch._resolve(d, "a.c.d") == "x"
    assert dispatch._resolve(d, "a.c") == {"d": "x"}
    assert dispatch._resolve(d, "a.z") is None and dispatch._resolve(d, "a.b.c") is None
    assert dispatch._resolve(d, "q") is None and dispatch._resolve(None, "a") is None
    assert dispatch._resolve(d, dispatch.Fixed(7)) == 7 and dispatch._resolve(None, dispatch.Fixed("ideal")) == "ideal"


def test_is_number() -> None:
    for x in (0, -3, 1.5, "1/2", "-3", "+2.25", "10/4", "007"):
        assert dispatch._is_number(x) is True, x
    for x in (True, False, None, "1e3", "abc", "1/", " 1", "", [1], {"a": 1}, "1/2x"):
        assert dispatch._is_number(x) is False, x


def test_equal() -> None:
    assert dispatch._equal(1, 1.0) and dispatch._equal("1/2", 0.5) and dispatch._equal("2/4", "1/2")
    assert dispatch._equal(0, "0.0") and not dispatch._equal(1, 2) and not dispatch._equal("1/3", 0.3333333333333333)
    assert not dispatch._equal(True, 1) and not dispatch._equal(1, True) and dispatch._equal(True, True)
    assert not dispatch._equal(False, 0) and not dispatch._equal(False, True)
    assert dispatch._equal("euler", "euler") and not dispatch._equal("euler", "tustin")
    assert dispatch._equal(None, None) and not dispatch._equal(None, 0) and not dispatch._equal(None, "")
    assert not dispatch._equal(1, " 1") and not dispatch._equal(" 1", 1)  # " 1" is text, though frac() strips it
    assert not dispatch._equal(1, "x") and not dispatch._equal([1], (1,)) and dispatch._equal([1, "a"], [1, "a"])
    nan = float("nan")
    assert not dispatch._equal(nan, nan)  # not a rational: never the same value
    huge = "1" * 101  # a number by its spelling, beyond the digit limit: never equal, not an error
    assert not dispatch._equal(huge, huge) and not dispatch._equal(1e300, 1e300)
    # "1.5/3" is a number by its spelling but no rational the reader accepts: the same rule
    assert dispatch._is_number("1.5/3") and not dispatch._equal("1.5/3", "1.5/3")
    assert dispatch._show("1.5/3") == "1.5/3"


def test_leaf_diffs() -> None:
    a = {"b": 1, "a": {"x": 1, "y": "s"}, "c": True, "d": {"p": 1}}
    b = {"a": {"x": 1.0, "y": "t", "z": 2}, "b": "1/1", "c": 1, "d": 5}
    assert dispatch._leaf_diffs(a, b) == [("a.y", "s", "t"), ("a.z", None, 2), ("c", True, 1), ("d", {"p": 1}, 5)]
    assert dispatch._leaf_diffs(a, copy.deepcopy(a)) == []
    assert dispatch._leaf_diffs(1, 2) == [("", 1, 2)] and dispatch._leaf_diffs(1, 2, "p.") == [("p", 1, 2)]
    assert dispatch._leaf_diffs({"a": {"b": 1}}, {"a": {"b": 2}}, "gs.") == [("gs.a.b", 1, 2)]
    assert dispatch._leaf_diffs({"AUX": {"MAX": 1}}, {"AUX": {"MAX": 2}}) == [("AUX.MAX", 1, 2)]  # only the dot goes
    assert dispatch._leaf_diffs({1: 1, "b": 2}, {1: 2, "b": 3}) == [("1", 1, 2), ("b", 2, 3)]  # keys sorted as text


def test_leaf_diffs_nan_is_a_difference() -> None:
    (key, x, y), = dispatch._leaf_diffs({"n": float("nan")}, {"n": float("nan")})
    assert key == "n" and math.isnan(x) and math.isnan(y)


def test_show() -> None:
    assert dispatch._show(True) == "true" and dispatch._show(False) == "false" and dispatch._show(None) == "(absent)"
    assert dispatch._show(0.5) == "1/2" and dispatch._show(1000.0) == "1000" and dispatch._show("2/4") == "1/2"
    assert dispatch._show(0) == "0" and dispatch._show(-3) == "-3"
    assert dispatch._show("euler") == "euler" and dispatch._show("e" * 41) == "e" * 40 + "..."
    assert dispatch._show("e" * 40) == "e" * 40
    assert dispatch._show("\x1b[31m") == "\\x1b[31m"
    assert dispatch._show("1" * 101) == "1" * 40 + "..."  # a number beyond the limit is shown as text
    assert dispatch._show(float("nan")) == "nan" and dispatch._show([1]) == "[1]"


def test_same_inertia() -> None:
    same = dispatch._same_inertia
    for err in (0, 0.0, "0", "0/5", "-0.0"):
        assert same(False, True, {"plant": {"inertia_error": err}}) is True, err
    for err in (-0.1, "1/10", False, True, None, [0]):
        assert same(False, True, {"plant": {"inertia_error": err}}) is False, err
    assert same(False, True, {}) is False and same(False, True, {"plant": 0}) is False
    assert same(True, True, {"plant": {"inertia_error": -0.1}}) is True and same(True, None, {}) is True
    for cert in (1, 0, None, "true", "false"):  # only the booleans are inertia options
        assert same(cert, True, {"plant": {"inertia_error": 0}}) is False, cert
    with pytest.raises(CertificateFormatError) as e:
        same(False, True, {"plant": {"inertia_error": "abc"}})
    assert str(e.value) == "gainset.plant.inertia_error = 'abc': not a rational 'p/q' string"


# ---------------------------------------------------------------- bind
H1, H2 = "0123456789abcdef" * 4, "fedcba9876543210" * 4
GS = {"name": "g", "controller": {"k1": 1600, "sample_rate": 1000}, "plant": {"inertia_error": -0.1},
      "implementation": {"velocity": "exact", "delay_samples": 0, "observer_discretisation": "euler",
                         "observer_current": "saturated", "current_bound_in_qp": False, "current_loop": "ideal"}}
BOUND = (("rate_hz", 1000.0), ("velocity", "exact"), ("delay_samples", 0.0), ("observer_discretisation", "euler"),
         ("observer_current", "saturated"), ("current_bound_in_qp", False), ("inertia_mismatch", True),
         ("current_loop", "ideal"))
SUBJECT = "gains k1=1600 (gain set 'g')"
FIELDS = "rate_hz, velocity, delay_samples, observer_discretisation, observer_current, current_bound_in_qp, " \
         "inertia_mismatch, current_loop"


def sampled(kind: str = "sampled", bound: tuple = BOUND, gainset: Any = GS, **kw: Any) -> CheckResult:
    return CheckResult(Status.HOLDS, [Check("own", True, "ok")], "valid: all 1 checks passed exactly", kind=kind,
                       subject=SUBJECT, sha256=H1, bound=bound, gainset=copy.deepcopy(gainset), **kw)


def bound_with(field: str, value: Any) -> tuple:
    return tuple((f, value if f == field else v) for f, v in BOUND)


def test_the_table_is_what_bind_compares() -> None:
    assert [b.field for b in dispatch.BINDINGS["sampled"][1]] == FIELDS.split(", ")
    assert dispatch.BINDINGS["sampled-performance"] == dispatch.BINDINGS["sampled"]
    assert dispatch.BINDINGS["ppmc"] == ("gainset", ()) and dispatch.BINDINGS["pwa"] == ("pwa", ())


@pytest.mark.parametrize("kind", ["sampled", "sampled-performance"])
@pytest.mark.parametrize("input_kind", ["sampled", "sampled-performance", "ppmc"])
def test_the_right_gain_set_stays_valid(kind, input_kind) -> None:
    res = sampled(kind)
    for gs in (GS, None):  # None: the certificate's own (the equal hash shows it is the same)
        b = dispatch.bind(res, kind=input_kind, sha256=H1, what="g.toml", gainset=gs)
        assert b.status is Status.HOLDS and b.success and b.message == res.message and b.failing is None
        assert b.checks == [Check("own", True, "ok"), Check(
            "binding", True, f"the certificate is for g.toml (SHA-256 {H1}); its {FIELDS} are the gain set's")]
    renamed = edited_at(GS, "name", "other")  # the equal hash binds the rest: no leaf comparison
    assert dispatch.bind(res, kind=input_kind, sha256=H1, what="g.toml", gainset=renamed).success


@pytest.mark.parametrize("dotted, value, detail", [
    ("controller.sample_rate", 2000, "rate_hz: certificate 1000, gain set 2000 (controller.sample_rate of the gain "
                                     "set)"),
    ("controller.sample_rate", "1000.5", "rate_hz: certificate 1000, gain set 2001/2 (controller.sample_rate of the "
                                         "gain set)"),
    ("implementation.velocity", "encoder", "velocity: certificate exact, gain set encoder (implementation.velocity of "
                                           "the gain set)"),
    ("implementation.velocity", DELETE, "velocity: certificate exact, gain set (absent) (implementation.velocity of "
                                        "the gain set)"),
    ("implementation.delay_samples", 1, "delay_samples: certificate 0, gain set 1 (implementation.delay_samples of "
                                        "the gain set)"),
    ("implementation.delay_samples", False, "delay_samples: certificate 0, gain set false (implementation."
                                            "delay_samples of the gain set)"),
    ("implementation.observer_discretisation", "tustin", "observer_discretisation: certificate euler, gain set tustin "
                                                         "(implementation.observer_discretisation of the gain set)"),
    ("implementation.observer_current", "commanded", "observer_current: certificate saturated, gain set commanded "
                                                     "(implementation.observer_current of the gain set)"),
    ("implementation.current_bound_in_qp", True, "current_bound_in_qp: certificate false, gain set true "
                                                 "(implementation.current_bound_in_qp of the gain set)"),
    ("implementation.current_loop", "first-order", "current_loop: certificate ideal, gain set first-order "
                                                   "(implementation.current_loop of the gain set)"),
])
def test_every_bound_field_differing_invalidates(dotted, value, detail) -> None:
    other = edited_at(GS, dotted, value)
    for res, gs in ((sampled(), other), (sampled(gainset=other), None)):
        b = dispatch.bind(res, kind="sampled", sha256=H1, what="g.toml", gainset=gs)
        assert b.status is Status.FAILS and not b.success and b.message == f"invalid: binding: {detail}"
        assert b.failing == "binding" and b.checks[-1] == Check("binding", False, detail) and len(b.checks) == 2


def test_the_inertia_option() -> None:
    off = bound_with("inertia_mismatch", False)
    b = dispatch.bind(sampled(bound=off), kind="sampled", sha256=H1, what="g.toml", gainset=GS)
    assert b.message == "invalid: binding: inertia_mismatch: certificate false, gain set true"  # a Fixed side: no path
    exact = edited_at(GS, "plant.inertia_error", 0)
    assert dispatch.bind(sampled(bound=off), kind="sampled", sha256=H1, what="g.toml", gainset=exact).success
    assert dispatch.bind(sampled(), kind="sampled", sha256=H1, what="g.toml", gainset=exact).success
    assert not dispatch.bind(sampled(bound=bound_with("inertia_mismatch", None)), kind="sampled", sha256=H1,
                             what="g.toml", gainset=exact).success


def test_several_differences_are_listed_up_to_four() -> None:
    d = ["rate_hz: certificate 1000, gain set 2000 (controller.sample_rate of the gain set)",
         "velocity: certificate exact, gain set encoder (implementation.velocity of the gain set)",
         "delay_samples: certificate 0, gain set 1 (implementation.delay_samples of the gain set)",
         "observer_discretisation: certificate euler, gain set tustin (implementation.observer_discretisation of the "
         "gain set)",
         "observer_current: certificate saturated, gain set commanded (implementation.observer_current of the gain "
         "set)"]
    edits = [("controller.sample_rate", 2000), ("implementation.velocity", "encoder"),
             ("implementation.delay_samples", 1), ("implementation.observer_discretisation", "tustin"),
             ("implementation.observer_current", "commanded")]
    expect = {2: f"{d[0]}; also {d[1]}", 4: f"{d[0]}; also {d[1]}; {d[2]}; {d[3]}",
              5: f"{d[0]}; also {d[1]}; {d[2]}; {d[3]}; ..."}
    for n, detail in expect.items():
        gs = GS
        for dotted, v in edits[:n]:
            gs = edited_at(gs, dotted, v)
        b = dispatch.bind(sampled(), kind="sampled", sha256=H1, what="g.toml", gainset=gs)
        assert b.message == f"invalid: binding: {detail}", n


def test_another_hash() -> None:
    hash_line = (f"the certificate is for {SUBJECT} (SHA-256 0123456789abcdef...), not for g.toml "
                 f"(SHA-256 fedcba9876543210...)")
    b = dispatch.bind(sampled(), kind="sampled", sha256=H2, what="g.toml")
    assert b.status is Status.FAILS and b.message == f"invalid: binding: {hash_line}" and b.failing == "binding"
    assert b.checks[-1] == Check("binding", False, hash_line)
    same = dispatch.bind(sampled(), kind="sampled", sha256=H2, what="g.toml", gainset=copy.deepcopy(GS))
    assert same.message == f"invalid: binding: {hash_line}"  # another hash, no difference found: the hashes
    k1 = dispatch.bind(sampled(), kind="sampled", sha256=H2, what="g.toml", gainset=edited_at(GS, "controller.k1", 400))
    assert k1.message == "invalid: binding: gainset.controller.k1: certificate 1600, gain set 400"
    rate = dispatch.bind(sampled(), kind="sampled", sha256=H2, what="g.toml",
                         gainset=edited_at(GS, "controller.sample_rate", 2000))
    assert rate.message == ("invalid: binding: rate_hz: certificate 1000, gain set 2000 (controller.sample_rate of the "
                            "gain set); also gainset.controller.sample_rate: certificate 1000, gain set 2000")
    bare = dispatch.bind(sampled(gainset=None), kind="sampled", sha256=H2, what="g.toml",
                         gainset=edited_at(GS, "controller.k1", 400))  # no stored gain set: only the bound fields
    assert bare.message == f"invalid: binding: {hash_line}"
    pm = CheckResult(Status.HOLDS, [], "valid: all 0 checks passed exactly", kind="ppmc", subject="gains k1=2",
                     sha256=None)
    assert dispatch.bind(pm, kind="ppmc", sha256=H2, what="g.toml").message == (
        "invalid: binding: the certificate is for gains k1=2 (SHA-256 None...), not for g.toml "
        "(SHA-256 fedcba9876543210...)")


def test_another_kind_of_input() -> None:
    pm = CheckResult(Status.HOLDS, [Check("own", True, "ok")], "valid: all 1 checks passed exactly", kind="ppmc",
                     subject="gains", sha256=H1, gainset=GS)
    b = dispatch.bind(pm, kind="pwa", sha256=H1, what="sys.json")
    assert b.status is Status.FAILS and b.failing == "binding"
    assert b.message == "invalid: binding: sys.json is a pwa input but the certificate is of kind 'ppmc'"
    pw = CheckResult(Status.HOLDS, [], "valid: all 0 checks passed exactly", kind="pwa", subject="s", sha256=H1)
    assert dispatch.bind(pw, kind="ppmc", sha256=H1, what="g.toml", gainset=GS).message == (
        "invalid: binding: g.toml is a ppmc input but the certificate is of kind 'pwa'")
    assert dispatch.bind(pw, kind="pwa", sha256=H1, what="s.json").checks[-1] == Check(
        "binding", True, f"the certificate is for s.json (SHA-256 {H1})")
    nokind = CheckResult(Status.HOLDS, [], "", sha256=H1, gainset=GS)
    for gs in (None, GS):
        assert dispatch.bind(nokind, kind="ppmc", sha256=H1, what="g.toml", gainset=gs).message == (
            "invalid: binding: g.toml is a ppmc input but the certificate is of kind None")
    # another input type: never compared field by field, even with a gain set that differs
    other = edited_at(GS, "controller.k1", 400)
    assert dispatch.bind(pm, kind="pwa", sha256=H2, what="sys.json", gainset=other).message == (
        "invalid: binding: sys.json is a pwa input but the certificate is of kind 'ppmc'")
    assert dispatch.bind(sampled(), kind="pwa", sha256=H1, what="sys.json", gainset=other).message == (
        "invalid: binding: sys.json is a pwa input but the certificate is of kind 'sampled'")
    assert dispatch.bind(pm, kind="bogus", sha256=H1, what="x").message == (
        "invalid: binding: x is a bogus input but the certificate is of kind 'ppmc'")
    ok = dispatch.bind(pm, kind="sampled", sha256=H1, what="g.toml")  # a gain set input: the same input type
    assert ok.success and ok.checks[-1] == Check("binding", True, f"the certificate is for g.toml (SHA-256 {H1})")


def test_a_failed_certificate_keeps_its_first_failure() -> None:
    bad = CheckResult(Status.FAILS, [Check("pos", False, "d")], "invalid: pos: d", "pos", -1.0, ["1"], kind="ppmc",
                      subject="gains", sha256=H1)
    for sha, passed in ((H2, False), (H1, True)):
        b = dispatch.bind(bad, kind="ppmc", sha256=sha, what="g.toml")
        assert b.status is Status.FAILS and b.message == "invalid: pos: d" and b.failing == "pos"
        assert b.min_eigenvalue == -1.0 and b.witness == ["1"]
        assert [c.name for c in b.checks] == ["pos", "binding"] and b.checks[-1].passed is passed
    held = sampled(min_eigenvalue=0.5, witness=["2"])
    b = dispatch.bind(held, kind="ppmc", sha256=H2, what="g.toml")
    assert b.status is Status.FAILS and b.min_eigenvalue is None and b.witness is None
    assert b.kind == "sampled" and b.subject == SUBJECT and b.sha256 == H1 and b.bound == BOUND


def test_a_long_path_is_shown_whole(tmp_path) -> None:
    # parse.MAX_PATH_SHOWN: a path is cut at 240 characters, not at 80 like a name (the file's name is at its end)
    deep = tmp_path / ("d" * 30) / ("e" * 20)  # > 80 characters in all, < 240 even under a long temporary root
    deep.mkdir(parents=True)
    f = deep / "certificate-with-a-long-name.json"
    assert 80 < len(str(f)) < 240
    f.write_text("[1]")
    with pytest.raises(CertificateFormatError) as e:
        dispatch.read_certificate(f)
    assert str(e.value) == f"{f}: certificate: top level must be a JSON object"
    f.write_text(json.dumps(edited(PPMC, variant="x")))
    with pytest.raises(CertificateFormatError) as e:
        dispatch.check_path(f)
    assert str(e.value) == f"{f}: certificate: variant = 'x': must be one of {PPMC_VARIANTS} for kind 'ppmc'"
    s = deep / "system-with-a-long-name.json"
    s.write_text(json.dumps(dict(SYSTEM, version=2)))
    with pytest.raises(CertificateFormatError) as e:
        dispatch.system_file_sha256(s)
    assert str(e.value) == f"{s}: system: must be a 'ppmc-verify/pwa' version 1 object"
