"""The exact, independent certificate checker -- the trusted core of ppmc-verify (facade).

The checker is the package ``ppmc_verify.checker``; this module re-exports its public names
for the callers that import ``ppmc_verify.checker.core``.  Layout (every file standard
library only, plus :mod:`ppmc_verify.errors` / :mod:`ppmc_verify.status`):

* ``exact``     -- rational matrices, rank, null space, LDL^T positive-definiteness test;
* ``lp``        -- exact phase-I simplex; every answer carries a verified certificate;
* ``polyhedra`` -- cones: points, linear hulls, cover by exact subtraction;
* ``parse``     -- strict JSON reading within documented limits; names; rationals;
* ``system``    -- the PPMC loop re-derived from the gains; PWA systems from JSON; hashes;
* ``lmis``      -- the LMIs of (29) / J&R Theorem 1, decided exactly;
* ``ppmc``, ``pwa`` -- one module per certificate ``kind`` (the hypotheses of each theorem);
* ``dispatch``  -- the common schema and the ``kind`` -> module table.

Everything else in ppmc-verify (solver, scaling, rounding, the writer) is untrusted: a
certificate it produces is believed only if :func:`check_certificate` accepts it.  The
verdict never uses a matrix stored in a certificate's ``variables_float`` or a listed
``boundaries`` entry; PPMC matrices are re-derived from the gains.
"""

from __future__ import annotations

from ppmc_verify.checker.dispatch import (CERT_FORMAT, CERT_VERSION, KINDS, REQUIRED_KEYS, check_certificate,
                                          check_file, check_path, load_json, read_certificate, validate_schema)
from ppmc_verify.checker.exact import (Matrix, PdResult, congruence, eye, is_positive_definite, mat_add, mat_mul,
                                       mat_t, min_eigenvalue, nullspace, rank, zeros)
from ppmc_verify.checker.lmis import check_system, lmi_matrices, variable_names
from ppmc_verify.checker.parse import LIMITS, fmatrix, frac
from ppmc_verify.checker.ppmc import VARIANTS as PPMC_VARIANTS
from ppmc_verify.checker.ppmc import gainset_sha256
from ppmc_verify.checker.pwa import VARIANTS as PWA_VARIANTS
from ppmc_verify.checker.result import Check, CheckResult
from ppmc_verify.checker.system import (ExactMode, ExactSystem, common_factor, ppmc_matrices, ppmc_system, pwa_system,
                                        system_sha256)

__all__ = [
    "CERT_FORMAT", "CERT_VERSION", "KINDS", "REQUIRED_KEYS", "check_certificate", "check_file", "check_path",
    "load_json", "read_certificate", "validate_schema", "Matrix", "PdResult", "congruence", "eye",
    "is_positive_definite", "mat_add", "mat_mul", "mat_t", "min_eigenvalue", "nullspace", "rank", "zeros",
    "check_system", "lmi_matrices", "variable_names", "LIMITS", "fmatrix", "frac", "PPMC_VARIANTS", "PWA_VARIANTS",
    "gainset_sha256", "Check", "CheckResult", "ExactMode", "ExactSystem", "common_factor", "ppmc_matrices",
    "ppmc_system", "pwa_system", "system_sha256",
]
