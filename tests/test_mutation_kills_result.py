"""Mutation testing of checker/result.py (issue 20): the Recorder's first failure and the result's texts and JSON
form, field by field against values written here by hand."""

from __future__ import annotations

from ppmc_verify.checker.result import Check, CheckResult, Recorder
from ppmc_verify.status import Status


def test_an_empty_recorder_holds_with_zero_checks() -> None:
    rec = Recorder()
    assert rec.checks == [] and rec.first is None and rec.failed is False
    res = rec.result()
    assert res.status is Status.HOLDS and res.success is True and res.verdict == "valid"
    assert res.message == "valid: all 0 checks passed exactly"
    assert res.checks == [] and res.failing is None and res.min_eigenvalue is None and res.witness is None


def test_passing_checks_are_counted_and_keep_their_order() -> None:
    rec = Recorder()
    assert rec("b", True, "second name first") is True
    assert rec("a", True, "then a") is True
    assert rec.failed is False and rec.first is None
    res = rec.result(kind="pwa", subject="sys", sha256="ab", covers="c", notes=("n",))
    assert res.status is Status.HOLDS and res.message == "valid: all 2 checks passed exactly"
    assert res.checks == [Check("b", True, "second name first"), Check("a", True, "then a")]
    assert (res.kind, res.subject, res.sha256, res.covers, res.notes) == ("pwa", "sys", "ab", "c", ("n",))
    assert res.failing is None and res.min_eigenvalue is None and res.witness is None


def test_the_first_failure_is_kept_with_its_numbers() -> None:
    rec = Recorder()
    assert rec("ok", True, "fine", lam=9.0, witness=["9"]) is True  # a passing check's numbers are never kept
    assert rec.first is None
    assert rec("pos", False, "M is not positive definite", lam=-0.5, witness=["1", "-1/2"]) is False
    assert rec.failed is True
    assert rec("dec", False, "later failure", lam=-7.0, witness=["3"]) is False
    assert rec("last", True, "after") is True
    assert rec.first == ("pos", "M is not positive definite", -0.5, ["1", "-1/2"])
    res = rec.result(kind="ppmc", subject="gains k1=1")
    assert res.status is Status.FAILS and res.success is False and res.verdict == "invalid"
    assert res.message == "invalid: pos: M is not positive definite"
    assert res.failing == "pos" and res.min_eigenvalue == -0.5 and res.witness == ["1", "-1/2"]
    assert [c.name for c in res.checks] == ["ok", "pos", "dec", "last"]
    assert [c.passed for c in res.checks] == [True, False, False, True]
    assert res.checks[2] == Check("dec", False, "later failure")
    assert res.kind == "ppmc" and res.subject == "gains k1=1"


def test_a_failure_without_numbers_has_none() -> None:
    rec = Recorder()
    assert rec("hash", False, "stale") is False
    assert rec.first == ("hash", "stale", None, None)
    res = rec.result()
    assert res.message == "invalid: hash: stale" and res.min_eigenvalue is None and res.witness is None
    assert res.failing == "hash" and res.checks == [Check("hash", False, "stale")]


def test_defaults_of_a_result() -> None:
    a, b = CheckResult(Status.HOLDS), CheckResult(Status.HOLDS)
    a.checks.append(Check("x", True, ""))
    assert b.checks == []  # a fresh list each
    assert (b.message, b.failing, b.min_eigenvalue, b.witness, b.notes, b.kind, b.subject, b.sha256, b.covers,
            b.bound, b.gainset) == ("", None, None, None, (), None, "", None, "", (), None)


def test_success_and_verdict_for_every_status() -> None:
    expect = {Status.HOLDS: (True, "valid"), Status.FAILS: (False, "invalid"),
              Status.NOT_ESTABLISHED: (False, "invalid")}
    for st, (ok, word) in expect.items():
        r = CheckResult(st)
        assert r.success is ok and r.verdict == word


def test_to_dict_field_by_field() -> None:
    r = CheckResult(Status.FAILS, [Check("a", True, "da"), Check("b", False, "db")], "invalid: b: db", "b", -0.25,
                    ["1/2", "0"], ("note 1", "note 2"), "sampled", "gains k1=2", "f" * 64, "covers text",
                    (("rate_hz", 1000.0),), {"name": "g"})
    assert r.to_dict() == {
        "status": "fails", "verdict": "invalid", "valid": False, "message": "invalid: b: db", "failing": "b",
        "min_eigenvalue": -0.25, "witness": ["1/2", "0"], "notes": ["note 1", "note 2"], "kind": "sampled",
        "subject": "gains k1=2", "sha256": "f" * 64, "covers": "covers text",
        "checks": [{"name": "a", "passed": True, "detail": "da"}, {"name": "b", "passed": False, "detail": "db"}],
    }
    ok = CheckResult(Status.HOLDS, message="valid: all 0 checks passed exactly").to_dict()
    assert ok == {"status": "holds", "verdict": "valid", "valid": True, "message": "valid: all 0 checks passed exactly",
                  "failing": None, "min_eigenvalue": None, "witness": None, "notes": [], "kind": None, "subject": "",
                  "sha256": None, "covers": "", "checks": []}
    assert type(ok["notes"]) is list
