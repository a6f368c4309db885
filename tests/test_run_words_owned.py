"""Issue 20, one vocabulary: the validation-by-simulation words are status.RUN_WORDS's, not literals in the stages."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from ppmc_verify import status as S

PKG = Path(__file__).resolve().parents[1] / "ppmc_verify"
WRITERS = ("sim/validate.py", "sampled/validate.py", "pipeline/recheck.py", "cli/certify.py")


@pytest.mark.parametrize("rel", WRITERS)
def test_the_run_words_are_not_spelled_outside_status(rel: str) -> None:
    words = {S.AGREES, S.DISAGREES, S.NOT_COVERED}
    tree = ast.parse((PKG / rel).read_text())
    spelled = [(n.lineno, n.value) for n in ast.walk(tree) if isinstance(n, ast.Constant) and n.value in words]
    assert not spelled, f"{rel} spells run words itself (use status.AGREES / DISAGREES / NOT_COVERED): {spelled}"


def test_run_words_table_is_built_from_its_names() -> None:
    assert set(S.RUN_WORDS) == {S.AGREES, S.DISAGREES, S.NOT_COVERED, S.NOT_RUN}
    assert S.translate(S.RUN_WORDS, S.DISAGREES) is S.Status.FAILS
    assert S.translate(S.RUN_WORDS, S.NOT_RUN) is S.Status.SKIPPED
