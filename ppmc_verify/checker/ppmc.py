"""Check a ``kind = "ppmc"`` certificate: the LMIs (29) for the gains in the file, re-derived exactly.

The PWA structure of the PPMC loop (27) is not read from the file: the modes, regions,
boundaries and the restriction of Omega_0 are derived here from ``gainset.controller.{k1, k2,
l1, l2}`` (:func:`ppmc_verify.checker.system.ppmc_system`), so the structural facts (the three
regions partition the error plane for each sigma_1, sigma_2 >= 0 with sigma_1 + sigma_2 > 0;
Omega_0's V does not see the jumping coordinate s; F_0 - F_i vanishes on the switching lines)
follow from the derivation, and the checker verifies the two identities that depend on the
numbers (``F0 e3 = 0``, ``continuity[Omega0|Omega_i]``).
"""

from __future__ import annotations

import hashlib
import json
from fractions import Fraction
from typing import Any

from ppmc_verify.checker.domain import check_gainset
from ppmc_verify.checker.exact import Matrix, fmt
from ppmc_verify.checker.lmis import check_lmis
from ppmc_verify.checker.parse import safe
from ppmc_verify.checker.result import CheckResult, Recorder
from ppmc_verify.checker.system import ppmc_matrices, ppmc_system

VARIANTS = ("literal", "restricted-pd", "restricted-jr", "common")
COVERS = ("the LMIs (29) of Theorem 2 hold exactly for these gains; NOT covered: (17) sigma_i(t) >= 0 for all t "
          "(which the nonnegative multipliers need) and (28) -- `ppmc-verify check` decides those")


def gainset_sha256(normalised: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of the normalised gain set (the same rule as the gain-set module)."""
    text = json.dumps(normalised, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def gains_text(gainset: dict[str, Any]) -> str:
    """``gains k1=…, k2=…, l1=…, l2=… (gain set 'name')`` from the exact values."""
    m = ppmc_matrices(gainset)  # validates the four gains
    del m
    c = gainset["controller"]
    vals = ", ".join(f"{k}={fmt(Fraction(c[k]), 10)}" for k in ("k1", "k2", "l1", "l2"))
    nm = gainset.get("name")
    return f"gains {vals}" + (f" (gain set {safe(nm, 40)!r})" if isinstance(nm, str) else "")


def check(cert: dict[str, Any], variables: dict[str, Matrix], margins: dict[str, Fraction]) -> CheckResult:
    """The whole check of a PPMC certificate (schema already validated)."""
    check_gainset(cert["gainset"])  # the gain-set format's domain rules (one line, exit 2)
    rec = Recorder()
    stored, sha = cert["gainset_sha256"], gainset_sha256(cert["gainset"])
    rec("gainset_sha256", stored == sha, "SHA-256 of the gain set matches" if stored == sha
        else f"stale hash: stored {safe(stored, 12)}, gain set hashes to {sha[:12]}...")  # safe() marks a cut
    system = ppmc_system(cert["gainset"], cert["variant"])
    expect = "pd" if cert["variant"] in ("literal", "restricted-pd") else "nonneg"
    rec("multiplier type", cert["multipliers"] == expect, f"variant {cert['variant']} uses {expect} multipliers"
        if cert["multipliers"] == expect else f"variant {cert['variant']} needs {expect} multipliers, file says "
        f"{safe(cert['multipliers'])}")
    if not rec.failed:
        check_lmis(system, variables, margins, cert["multipliers"], rec)
    notes = ("Only the LMIs (29) and their structural identities are checked; witness vectors are in the mode's "
             "basis coordinates z (xbar = S_j z).",
             "Not checked here: condition (28) and sigma_i(t) >= 0 for all t (condition (17)); the nonnegative "
             "(J&R) multipliers are a valid S-procedure only where sigma_i >= 0. `ppmc-verify check` decides both; "
             "the certificate's condition_28 block records them (stored, not re-checked).")
    return rec.result(notes=notes, kind="ppmc", subject=gains_text(cert["gainset"]), sha256=sha, covers=COVERS)
