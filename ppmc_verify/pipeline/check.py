"""``ppmc-verify check``: the gain conditions of Theorems 1 (17) and 2 (28) joined with the (29) LMI rows, and the
verdicts on the two theorems (the short run; :func:`ppmc_verify.pipeline.run.run_pipeline` is the whole one)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ppmc_verify.theory.gainset import GainSet
from ppmc_verify.theory.model import Model, build_model
from ppmc_verify.verdicts import Verdicts, evaluate

if TYPE_CHECKING:
    from ppmc_verify.theory.conditions import ConditionsReport


@dataclass(frozen=True, kw_only=True)
class CheckRun:
    """What ``ppmc-verify check`` shows: the conditions table with the (29) rows, and the verdicts on Theorems 1 and 2."""

    table: "ConditionsReport"
    verdicts: Verdicts

    @property
    def success(self) -> bool:
        return self.verdicts.success

    def to_dict(self) -> dict[str, Any]:
        """``check --json``: the conditions table, ``verdict`` from the two theorems' verdicts, and ``verdicts``."""
        d = self.table.to_dict()
        d["verdict"] = "holds" if self.success else "fails"
        d["verdicts"] = [v.to_dict() for v in self.verdicts]
        return d


def run_check(model: Model | GainSet, *, lmi: bool = True) -> CheckRun:
    """The conditions stage and (with ``lmi``) the LMI stage for every variant of (29); Theorems 1 and 2 decided.

    Without ``lmi`` (29) is not solved, so Theorem 2 is not established (the table still shows (28)).
    """
    from ppmc_verify.theory.conditions import check_conditions
    from ppmc_verify.pipeline.lmi_rows import LMI_NOTES, lmi_rows

    m = model if isinstance(model, Model) else build_model(model)
    cond = check_conditions(m)
    results = None
    table = cond
    if lmi:
        from ppmc_verify.lmi import certify_variants

        results = certify_variants(m)
        table = cond.with_rows(lmi_rows(results), notes=LMI_NOTES)
    verdicts = evaluate(conditions=cond, lmi=results if results is not None else {}).only("Theorem 1", "Theorem 2")
    return CheckRun(table=table, verdicts=verdicts)


__all__ = ["CheckRun", "run_check"]
