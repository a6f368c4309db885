"""A constant load bound (delta1 = 0) in a sampled-performance certificate (issue 20: found by mutant 279 of
ppmc_verify/checker/performance_cert.py, whose "s in inputs or True" was equivalent to the original because the
original evaluated ``pm.inputs.index("s")`` in the assignment target whatever the condition: a ValueError traceback
for a legal gain set).  Kept out of the mutation recheck: it fails on the old code by design."""

from __future__ import annotations

import copy
import json
from pathlib import Path

from ppmc_verify.checker.dispatch import check_certificate

ROOT = Path(__file__).resolve().parents[1]
INPUTS = ["s", "v", "alpha", "j", "q1", "q2", "cf"]


def test_a_constant_load_bound_has_no_slope_input():
    """delta1 = 0 (the load is constant): no input s, v = e_a only; a legal gain set, checked without a crash.

    The shipped E stays valid: W shrinks (no s; q1, q2's bounds drop their delta1 terms; eps(t) and the remainder
    lose delta1/L and delta1 h^3/6), so with T = diag(I, D), D <= I the new bounds over the old ones, M_new -
    T^T M_old T = diag(0, mu - D mu D) >= 0 on the kept inputs, the S-procedure constant only grows (mu_s dropped),
    and the cell and envelope rooms only grow."""
    doc = json.loads((ROOT / "certificates" / "paper-pmsm-performance.json").read_text())
    from ppmc_verify.checker.ppmc import gainset_sha256

    def fn(d):
        d["gainset"]["disturbance"]["delta1"] = 0.0
        d["gainset_sha256"] = gainset_sha256(d["gainset"])
        d["sampled"]["inputs"] = INPUTS[1:]
        d["sampled"]["multipliers"]["mu"].pop(0)
    d = copy.deepcopy(doc)
    fn(d)
    r = check_certificate(d)
    assert r.notes[2] == f"inputs {INPUTS[1:]}" and [c.passed for c in r.checks][0]
    assert [c.name for c in r.checks][4] == "invariance"
    assert r.success, r.message
