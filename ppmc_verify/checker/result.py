"""The checker's results: frozen records with a status, every check, and the first failure."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ppmc_verify.status import Status


@dataclass(frozen=True)
class Check:
    name: str
    passed: bool
    detail: str


@dataclass(frozen=True)
class CheckResult:
    """Verdict of a certificate check: ``status`` HOLDS (valid) or FAILS (invalid).

    ``subject`` names what was proved (the gains or the system, and the SHA-256 checked);
    ``covers`` says in one line what "valid" means for this kind; ``witness`` is an exact
    point or vector (decimal strings of rationals) that refutes the first failing check.
    """

    status: Status
    checks: list[Check] = field(default_factory=list)
    message: str = ""
    failing: str | None = None
    min_eigenvalue: float | None = None
    witness: list[str] | None = None
    notes: tuple[str, ...] = ()
    kind: str | None = None
    subject: str = ""
    sha256: str | None = None
    covers: str = ""
    bound: tuple[tuple[str, Any], ...] = ()  # (field, the certificate's value) of dispatch.BINDINGS[kind]
    gainset: Any = field(default=None, repr=False, compare=False)  # the certificate's gain set (for bind())

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS

    @property
    def verdict(self) -> str:
        """"valid" or "invalid"."""
        return "valid" if self.success else "invalid"

    def to_dict(self) -> dict[str, Any]:
        return {"status": self.status.value, "verdict": self.verdict, "valid": self.success, "message": self.message,
                "failing": self.failing, "min_eigenvalue": self.min_eigenvalue, "witness": self.witness,
                "notes": list(self.notes), "kind": self.kind, "subject": self.subject, "sha256": self.sha256,
                "covers": self.covers,
                "checks": [{"name": c.name, "passed": c.passed, "detail": c.detail} for c in self.checks]}


class Recorder:
    """Collects checks in order and remembers the first failure (with its numbers)."""

    def __init__(self) -> None:
        self.checks: list[Check] = []
        self.first: tuple[str, str, float | None, list[str] | None] | None = None

    def __call__(self, name: str, ok: bool, detail: str, lam: float | None = None,
                 witness: list[str] | None = None) -> bool:
        self.checks.append(Check(name, ok, detail))
        if not ok and self.first is None:
            self.first = (name, detail, lam, witness)
        return ok

    @property
    def failed(self) -> bool:
        return self.first is not None

    def result(self, **kw: Any) -> CheckResult:
        if self.first is not None:
            name, detail, lam, wit = self.first
            return CheckResult(Status.FAILS, self.checks, f"invalid: {name}: {detail}", name, lam, wit, **kw)
        return CheckResult(Status.HOLDS, self.checks, f"valid: all {len(self.checks)} checks passed exactly", **kw)
