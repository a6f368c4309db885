"""One vocabulary (issue 20): status.py owns every user-visible word and each stage's translation into Status.

Also the exit codes and the checker-result verdicts of verdicts.py (``exit_code``, ``from_check``).
"""

from __future__ import annotations

import ast
import itertools
import json
from pathlib import Path
from typing import get_args

import pytest

from ppmc_verify import status as S
from ppmc_verify import verdicts as V
from ppmc_verify.status import Status

PKG = Path(__file__).resolve().parents[1] / "ppmc_verify"
TABLES = {"RESULT_WORDS": S.RESULT_WORDS, "CHECK_WORDS": S.CHECK_WORDS, "RUN_WORDS": S.RUN_WORDS,
          "SAMPLED_WORDS": S.SAMPLED_WORDS, "STAGE_WORDS": S.STAGE_WORDS, "POINT_WORDS": S.POINT_WORDS}


@pytest.mark.parametrize("name", sorted(TABLES))
def test_an_unknown_word_is_never_success(name) -> None:
    table = TABLES[name]
    for word in ("", "HOLDS", "ok ", "true", "yes", None, 1, "passed"):
        if word not in table:
            assert S.translate(table, word) is Status.NOT_ESTABLISHED
    # exactly one word per table means success, and it is the table's own "success" word
    assert sum(st is Status.HOLDS for st in table.values()) == 1


def test_the_stages_write_only_words_of_their_table() -> None:
    from ppmc_verify.checker import conditions as checker_conditions
    from ppmc_verify.checker.result import CheckResult
    from ppmc_verify.pipeline.run import StageRecord
    from ppmc_verify.sweep import spec
    from ppmc_verify.theory import rigorous

    assert {CheckResult(Status.HOLDS).verdict, CheckResult(Status.FAILS).verdict} <= set(S.CHECK_WORDS)
    assert S.translate(S.CHECK_WORDS, CheckResult(Status.FAILS).verdict) is Status.FAILS
    assert checker_conditions.PROOF is S.PROOF_WORDS and rigorous.PROOF_WORD is S.PROOF_WORDS
    assert {spec.STATUS_OK, spec.STATUS_INVALID, spec.STATUS_ERROR} == set(S.POINT_WORDS)
    hint = StageRecord.__annotations__["outcome"]
    assert hint in ("StageOutcome", S.StageOutcome)
    assert set(get_args(S.StageOutcome)) == set(S.STAGE_WORDS)
    for st in (Status.HOLDS, Status.FAILS, Status.NOT_ESTABLISHED):
        assert S.from_proof_word(S.proof_word(st)) is st
    assert S.from_proof_word("proven") is Status.NOT_ESTABLISHED


def _reference_all_must_hold(sts: tuple[Status, ...]) -> Status:
    """Written out by hand: a failure is a witness; hold needs at least one and every part holding."""
    if Status.FAILS in sts:
        return Status.FAILS
    if len(sts) > 0 and set(sts) == {Status.HOLDS}:
        return Status.HOLDS
    return Status.NOT_ESTABLISHED


def test_all_must_hold_is_one_rule_everywhere() -> None:
    from ppmc_verify.checker import conditions as checker_conditions

    for n in range(4):
        for sts in itertools.product(list(Status), repeat=n):
            ref = _reference_all_must_hold(sts)
            assert S.combine(sts) is ref
            assert V.validation_rule(list(sts)) is ref
            assert checker_conditions._combine(list(sts)) is ref


def test_all_must_hold_is_written_once() -> None:
    """No function outside status.py re-implements the conjunction (any FAILS ... all HOLDS)."""
    offenders = []
    for path in PKG.rglob("*.py"):
        if path.name == "status.py":
            continue
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                src = ast.unparse(fn)
                if "is Status.FAILS for" in src and "is Status.HOLDS for" in src and "all(" in src and "any(" in src \
                        and len(fn.body) <= 8:
                    offenders.append(f"{path.relative_to(PKG)}:{fn.name}")
    assert not offenders, offenders


def test_exit_code() -> None:
    h, f, n = Status.HOLDS, Status.FAILS, Status.NOT_ESTABLISHED
    assert V.exit_code(h) == 0 and V.exit_code(h, h) == 0
    assert V.exit_code(f) == 1 and V.exit_code(n) == 1 and V.exit_code(h, n) == 1 and V.exit_code() == 1
    assert V.exit_code(Status.SKIPPED) == 1
    # refutable evidence only ever takes the code to 1: a contradiction does, an undecided re-run does not
    assert V.exit_code(h, refutable=[n]) == 0 and V.exit_code(h, refutable=[f]) == 1
    assert V.exit_code(n, refutable=[h]) == 1
    v = V.Verdict(claim="x", status=h, reason="r")
    assert V.exit_code(v) == 0 and V.exit_code(V.Verdicts(items=(v,))) == 0
    assert V.exit_code(V.Verdicts(items=(v, V.Verdict(claim="y", status=n, reason="r")))) == 1


def test_from_check_on_the_committed_certificate_and_a_tampered_one() -> None:
    from ppmc_verify.checker.dispatch import check_certificate

    data = json.loads((PKG.parent / "certificates" / "paper-pmsm.json").read_text())
    ok = V.from_check(check_certificate(data))
    assert ok.status is Status.HOLDS and V.exit_code(ok) == 0
    assert ok["Certificate"].parts and all(p.status is Status.HOLDS for p in ok["Certificate"].parts)
    # an independent tamper: flip the sign of T's (0, 0) entry (T is the Lyapunov matrix of (29))
    bad = json.loads(json.dumps(data))
    T = bad["variables"]["T"]
    T[0][0] = T[0][0][1:] if str(T[0][0]).startswith("-") else "-" + str(T[0][0])
    res = check_certificate(bad)
    v = V.from_check(res)
    assert v.status is Status.FAILS and V.exit_code(v) == 1
    assert any(p.status is Status.FAILS for p in v["Certificate"].parts)
    assert res.failing and res.failing in v["Certificate"].evidence
