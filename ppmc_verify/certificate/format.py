"""Certificate files for (29): build, write, load (schema-validated), evaluate V, ultimate bound.

The file format (``format = "ppmc-verify/certificate"``, ``version = 1``) is
documented in ``docs/certificate-format.md``; the schema check itself lives in
the trusted :mod:`ppmc_verify.checker.core` (:func:`~ppmc_verify.checker.core.validate_schema`)
so that writer and checker agree on one definition.

:func:`certify` is the stage function behind ``ppmc-verify certify``: LMI
synthesis (:mod:`ppmc_verify.lmi.synthesis`), export, and the exact check of the
*serialised* certificate by :func:`ppmc_verify.checker.core.check_certificate` --
"certified" means found **and** passed that check (design.md).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from ppmc_verify.checker import core as ck
from ppmc_verify.errors import CertificateFormatError, InputError
from ppmc_verify.fileio import atomic_write
from ppmc_verify.theory.gainset import GainSet, default_gainset
from ppmc_verify.status import Status

__all__ = [
    "Certificate",
    "CertifyOutcome",
    "build_certificate",
    "certify",
    "load_certificate",
    "lyapunov_value",
    "ultimate_bound",
    "write_mat",
    "AUTO_ORDER",
]

AUTO_ORDER = ("restricted-jr", "restricted-pd", "literal", "common")
PWA_AUTO_ORDER = ("nonneg", "pd", "common")

INTERPRETATION = {
    "literal": "(29) as printed: Omega0 in R^3 (xbar_0 = [x1, x2, s]), positive definite M_i, N_i; "
    "F0 has a zero third column, so (29a) cannot hold strictly (design.md note 4).",
    "restricted-pd": "Omega0 restricted to xbar_0 in R^2 x {0} (S0 = [e1 e2], note 4); M_i = U_i, N_i = W_i "
    "positive definite as printed in (29b) (note 6); such multipliers are a valid but useless S-procedure: "
    "-E^T N E and E^T M E only tighten the LMIs, which then must hold on all of R^3.",
    "restricted-jr": "Omega0 restricted to xbar_0 in R^2 x {0} (note 4); Johansson-Rantzer multipliers M_i = U_i, "
    "N_i = W_i symmetric with nonnegative entries (may be indefinite), valid because E_bar_i xbar_i >= 0 "
    "componentwise in Omega_i, which needs sigma_i(t) >= 0 (condition (17)) (note 6).",
    "common": "Baseline: one quadratic form V = x^T T x for all modes (F_j = [I_2 0]), Omega0 restricted, "
    "Johansson-Rantzer multipliers.",
    "nonneg": "PWA system from file; Johansson-Rantzer multipliers (symmetric, nonnegative entries).",
    "pd": "PWA system from file; positive definite multipliers.",
}
COMMON_NOTE = (
    "Augmented state (27): xbar = [x1, x2, s], s = 0 in Omega0, -sigma_1 in Omega1, sigma_2 in Omega2; "
    "V = |F_j xbar_j|_T^2 = xbar_j^T P_j xbar_j with P_j = F_j^T T F_j (29); e_d and sigma_i' (delta_i of (27)) "
    "are disturbances, not part of the LMIs; U_j, W_j are the multipliers M_j, N_j of (29b)."
)


def _tool() -> dict[str, str]:
    from ppmc_verify import __version__

    return {"name": "ppmc-verify", "version": __version__}


def _strings(M: ck.Matrix) -> list[list[str]]:
    return [[str(x) for x in r] for r in M]


@dataclass(frozen=True)
class Certificate:
    """A certificate (the JSON object in ``data``); immutable -- ``with_*`` return new ones."""

    data: dict[str, Any]

    @property
    def kind(self) -> str:
        return self.data["kind"]

    @property
    def variant(self) -> str:
        return self.data["variant"]

    def exact_variables(self) -> dict[str, ck.Matrix]:
        return {k: ck.fmatrix(v, f"variables.{k}") for k, v in self.data["variables"].items()}

    def system(self) -> ck.ExactSystem:
        """The exact system (re-derived from the gain set, or the stored PWA data)."""
        if self.kind == "ppmc":
            return ck.ppmc_system(self.data["gainset"], self.variant)
        return ck.pwa_system(self.data["system"], common=self.variant == "common")

    def to_json(self) -> str:
        return json.dumps(self.data, indent=1, allow_nan=False) + "\n"

    def write(self, path: str | Path, *, force: bool = False) -> Path:
        """Write atomically; an existing file is not replaced without ``force``."""
        return _readable(atomic_write(path, self.to_json(), force=force))

    def with_validation(self, block: dict[str, Any]) -> "Certificate":
        """A copy with the optional ``validation`` block (simulation evidence) filled in."""
        data = copy.deepcopy(self.data)
        data["validation"] = block
        return Certificate(data)

    def check(self) -> ck.CheckResult:
        return ck.check_certificate(self.data)


def load_certificate(path: str | Path) -> Certificate:
    """Load and validate a certificate file (schema errors -> :class:`CertificateFormatError`)."""
    data = ck.load_json(path)
    try:
        ck.validate_schema(data)
    except CertificateFormatError as exc:
        raise CertificateFormatError(f"{path}: {exc}") from None
    return Certificate(data)


# ---------------------------------------------------------------- V and the ultimate bound
def lyapunov_value(cert: Certificate | dict[str, Any], x: Any, sigma1: Any, sigma2: Any) -> tuple[np.ndarray, np.ndarray]:
    """V of (36) along a PPMC trajectory: mode by region, V = |F_j xbar_j|_T^2.

    Parameters
    ----------
    cert : a PPMC certificate.
    x : (N, 2) error states [rad, rad/s].
    sigma1, sigma2 : (N,) sigma_i(t) of (25) [rad/s^2].

    Returns
    -------
    V : (N,) values; mode : (N,) int, 1 where E_1^T x + sigma_1 < 0, 2 where E_2^T x + sigma_2 < 0, else 0.
    """
    c = cert if isinstance(cert, Certificate) else Certificate(cert)
    if c.kind != "ppmc":
        raise InputError("lyapunov_value needs a PPMC certificate (kind 'ppmc')")
    sysx = c.system()
    T = np.array([[float(v) for v in r] for r in c.exact_variables()["T"]])
    m = ck.ppmc_matrices(c.data["gainset"])
    E1 = np.array([float(v) for v in m["E1"]])
    E2 = np.array([float(v) for v in m["E2"]])
    X = np.atleast_2d(np.asarray(x, dtype=float))
    s1 = np.broadcast_to(np.asarray(sigma1, dtype=float), X.shape[:1])
    s2 = np.broadcast_to(np.asarray(sigma2, dtype=float), X.shape[:1])
    mode = np.where(X @ E1 + s1 < 0, 1, np.where(X @ E2 + s2 < 0, 2, 0))
    third = np.where(mode == 1, -s1, np.where(mode == 2, s2, 0.0))
    xbar = np.column_stack([X, third])
    V = np.empty(len(X))
    for j, md in enumerate(sysx.modes):
        F = np.array([[float(v) for v in r] for r in md.F])
        sel = mode == j
        fx = xbar[sel] @ F.T
        V[sel] = np.einsum("ij,jk,ik->i", fx, T, fx)
    return V, mode


def _trs_max(H: np.ndarray, g: np.ndarray, const: float) -> float:
    """max u^T H u + 2 g^T u + const over |u| <= 1 (trust-region subproblem via the secular equation)."""
    lam, vec = np.linalg.eigh(H)
    gt = vec.T @ g
    lmax = float(lam[-1])
    best = -math.inf
    if lmax < 0:  # concave: the stationary point may be interior
        u = -gt / lam
        if float(u @ u) <= 1.0:
            best = const + float(u @ (lam * u) + 2 * gt @ u)
    top = lam >= lmax - 1e-12 * max(1.0, abs(lmax))
    if np.all(np.abs(gt[top]) <= 1e-13 * max(1e-300, float(np.linalg.norm(g)))):  # hard case
        u = np.where(top, 0.0, gt / np.where(top, 1.0, lmax - lam))
        nu2 = float(u @ u)
        if nu2 <= 1.0:
            k = int(np.argmax(top))
            u[k] = math.sqrt(1.0 - nu2)
            return max(best, const + float(u @ (lam * u) + 2 * gt @ u))

    def norm_u(mu: float) -> float:
        return float(np.linalg.norm(gt / (mu - lam)))

    lo, hi = lmax, lmax + float(np.linalg.norm(g)) + 1e-300
    while norm_u(hi) > 1.0:
        hi = lmax + 2 * (hi - lmax)
    for _ in range(300):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if norm_u(mid) > 1.0 else (lo, mid)
    u = gt / (hi - lam)
    return max(best, const + float(u @ (lam * u) + 2 * gt @ u))


def ultimate_bound(cert: Certificate, eps_inf: float, *, input_index: int = 1, e_index: int = 0) -> dict[str, Any]:
    """The ultimate bound on |e| = |x1| implied by the certificate for |e_d| <= eps_inf (sigma_i' -> 0).

    In mode j (xbar = S_j z), with Q_j the certified decrease matrix and Ppos_j the positivity
    matrix, on the region dV/dt <= -z^T Q_j z + 2 eps |b_j^T z|, b_j = S_j^T P_j e_2.  The set
    N_j where dV/dt may be >= 0 is the union of two ellipsoids; c* = max_j max_{N_j} V is the
    smallest level with N = U_j N_j inside {V <= c*} (a sublevel set is invariant, a ball is
    not).  Then |x1| <= max_j sqrt(c* s_j^T Ppos_j^-1 s_j), s_j^T z = x1, since V >= z^T Ppos_j z
    on the region.  The Appendix's own bound: the balls of radius 2 lambda_max(P_j) eps / eta_j
    with eta_j = lambda_min(Q_j), (38)-(39).
    """
    sysx = cert.system()
    V = cert.exact_variables()
    U = {j: V[f"U{j}"] for j, m in enumerate(sysx.modes) if m.E}
    W = {j: V[f"W{j}"] for j, m in enumerate(sysx.modes) if m.E}
    blocks = ck.lmi_matrices(sysx, V["T"], U, W)
    T = np.array([[float(x) for x in r] for r in V["T"]])
    eps = float(eps_inf)
    per_mode = []
    levels = []
    for md in sysx.modes:
        S = np.array([[float(x) for x in r] for r in md.basis])
        F = np.array([[float(x) for x in r] for r in md.F])
        P = F.T @ T @ F
        Pz = S.T @ P @ S
        Q = np.array([[float(x) for x in r] for r in blocks[f"decrease[{md.name}]"]])
        Ppos = np.array([[float(x) for x in r] for r in blocks[f"positivity[{md.name}]"]])
        b = S.T @ P[:, input_index]
        Lc = np.linalg.cholesky(Q)
        Qi_b = np.linalg.solve(Q, b)
        c = eps * Qi_b
        rho = eps**2 * float(b @ Qi_b)
        K = math.sqrt(max(rho, 0.0)) * np.linalg.inv(Lc).T
        level = _trs_max(K.T @ Pz @ K, K.T @ Pz @ c, float(c @ Pz @ c))
        eta = float(np.linalg.eigvalsh(Q)[0])
        lam_max = float(np.linalg.eigvalsh(Pz)[-1])
        levels.append(level)
        per_mode.append({"mode": md.name, "level": level, "eta": eta, "lambda_max_P": lam_max,
                         "appendix_radius": 2 * lam_max * eps / eta, "_S": S, "_Ppos": Ppos})
    cstar = max(levels) * (1 + 1e-6)  # the trust-region maximum is computed to ~1e-9 relative: round up
    e_bounds = []
    for pm in per_mode:
        s = pm.pop("_S")[e_index]
        Ppos = pm.pop("_Ppos")
        pm["e_bound"] = math.sqrt(cstar * float(s @ np.linalg.solve(Ppos, s))) if np.any(s) else 0.0
        e_bounds.append(pm["e_bound"])
    return {
        "eps_inf": eps,
        "level": cstar,
        "e_bound_rad": max(e_bounds),
        "appendix_e_bound_rad": per_mode[0]["appendix_radius"],
        "appendix_radius_by_mode": {pm["mode"]: pm["appendix_radius"] for pm in per_mode},
        "by_mode": per_mode,
        "method": "smallest sublevel set {V <= level} containing every point where dV/dt may be >= 0 "
        "under |e_d| <= eps_inf (sigma_i' -> 0), |e| bound from V >= z^T Ppos_j z on each region; "
        "the Appendix's bound is the ball ||xbar|| <= 2 lambda_max(P_0) eps / eta_0 of (39) "
        "(not itself invariant).",
        "units": "level: V [as T]; bounds: rad",
    }


# ---------------------------------------------------------------- building and certifying
def build_certificate(result: Any, *, gainset: GainSet | None = None, pwa: Any = None,
                      condition_28: dict[str, Any] | None = None, variants_tried: dict[str, str] | None = None) -> Certificate:
    """The certificate of a successful :class:`~ppmc_verify.lmi.synthesis.SynthesisResult` (original coordinates)."""
    if result.status is not Status.HOLDS:
        raise InputError(f"no certificate to export: {result.message}")
    kind = "ppmc" if gainset is not None else "pwa"
    norm = gainset.normalised() if gainset is not None else None
    data: dict[str, Any] = {
        "format": ck.CERT_FORMAT,
        "version": ck.CERT_VERSION,
        "kind": kind,
        "gainset": norm,
        "gainset_sha256": ck.gainset_sha256(norm) if norm is not None else None,
        "system": pwa.to_dict() if kind == "pwa" else None,
        "variant": result.variant,
        "multipliers": result.multipliers,
        "interpretation": (INTERPRETATION.get(result.variant, "") + (" " + COMMON_NOTE if kind == "ppmc" else "")).strip(),
        "scaling": result.scaling.to_dict() if result.scaling is not None else None,
        "variables": {k: _strings(v) for k, v in result.exact_variables.items()},
        "variables_float": {k: [[float(x) for x in r] for r in v] for k, v in result.exact_variables.items()},
        "margins": {k: str(v) for k, v in result.margins.items()},
        "normalised_margin": result.margin,
        "solver": dict(result.solver),
        "tool": _tool(),
        "ultimate_bound": None,
        "condition_28": condition_28 or {"evaluated": False, "note": "not evaluated"},
        "variants_tried": variants_tried or {},
        "validation": None,
    }
    if kind == "pwa":
        data["system_sha256"] = hashlib.sha256(json.dumps(data["system"], sort_keys=True).encode()).hexdigest()
    cert = Certificate(data)
    if kind == "ppmc":
        eps_inf = gainset.disturbance.delta1 / gainset.controller.L
        try:
            cert.data["ultimate_bound"] = ultimate_bound(cert, eps_inf)
        except (np.linalg.LinAlgError, ValueError) as exc:  # reported, never silently dropped
            cert.data["ultimate_bound"] = {"error": f"not computed: {exc}"}
    return cert


def _condition_28(gs: GainSet) -> dict[str, Any]:
    try:
        from ppmc_verify.theory.conditions import check_conditions
    except ImportError:  # pragma: no cover
        return {"evaluated": False, "note": "ppmc_verify.theory.conditions is not available; (28) not evaluated"}
    rep = check_conditions(gs, fixes=False)
    rows = [r for r in rep.rows if r.equation == "(28)"]
    sig = [r for r in rep.rows if r.equation == "(17)"]
    return {
        "evaluated": True,
        "holds": all(r.holds for r in rows),
        "m": rep.m,
        "rows": [{"i": r.i, "status": r.status.value, "margin": r.margin, "worst_t": None if r.worst_t is None or
                  math.isinf(r.worst_t) else r.worst_t} for r in rows],
        "sigma_nonnegative_(17)": all(r.holds for r in sig),
        "note": "Theorem 2 needs (28) and (29); this certificate covers (29) only. The J&R multipliers are "
        "valid only where sigma_i(t) >= 0, i.e. where (17) holds.",
    }


@dataclass(frozen=True, kw_only=True)
class CertifyOutcome:
    """Result of :func:`certify`: status HOLDS iff a certificate was found and passed the exact check."""

    status: Status
    message: str
    variant: str | None
    results: dict[str, Any] = field(default_factory=dict)
    certificate: Certificate | None = None
    check: ck.CheckResult | None = None

    @property
    def success(self) -> bool:
        return self.status is Status.HOLDS


def certify(gainset: GainSet | None = None, *, variant: str = "auto", pwa: Any = None) -> CertifyOutcome:
    """Synthesise, export and exactly check a certificate of (29) (or of a PWA system from a file)."""
    from ppmc_verify.lmi import synthesis as lmi
    from ppmc_verify.theory.model import build_model

    if pwa is not None:
        allowed = ("auto",) + PWA_AUTO_ORDER
        if variant not in allowed:
            raise InputError(f"--variant {variant!r}: for --pwa must be one of {', '.join(allowed)}")
        order = PWA_AUTO_ORDER if variant == "auto" else (variant,)
        results = {}
        for v in order:
            results[v] = lmi.synthesize_common(pwa, variant="common") if v == "common" else lmi.synthesize(pwa, multipliers=v)
            if results[v].success:
                break
        gs = None
    else:
        allowed = ("auto",) + AUTO_ORDER
        if variant not in allowed:
            raise InputError(f"--variant {variant!r}: must be one of {', '.join(allowed)}")
        gs = gainset if gainset is not None else default_gainset()
        model = build_model(gs)
        order = AUTO_ORDER if variant == "auto" else (variant,)
        results = {v: lmi.synthesize_ppmc(model, v) for v in order}
    chosen = next((v for v in order if v in results and results[v].success), None)
    tried = {v: f"{r.status.value}: {r.message}" for v, r in results.items()}
    if chosen is None:
        msgs = "; ".join(f"{v}: {r.status.value} ({r.message})" for v, r in results.items())
        return _not_certified(msgs, results)
    cert = build_certificate(results[chosen], gainset=gs, pwa=pwa, condition_28=_condition_28(gs) if gs else None,
                             variants_tried=tried)
    check = ck.check_certificate(json.loads(cert.to_json()))  # check what is written, not what is in memory
    if not check.success:
        return CertifyOutcome(status=Status.NOT_ESTABLISHED, message=f"{chosen}: exported certificate fails the "
                              f"exact check: {check.message}", variant=chosen, results=results, certificate=cert, check=check)
    return CertifyOutcome(status=Status.HOLDS, message=f"certified ({chosen}): {results[chosen].message}",
                          variant=chosen, results=results, certificate=cert, check=check)


def _not_certified(msgs: str, results: dict[str, Any]) -> CertifyOutcome:
    status = Status.FAILS if all(r.status is Status.FAILS for r in results.values()) else Status.NOT_ESTABLISHED
    return CertifyOutcome(status=status, message=f"not certified: {msgs}", variant=None, results=results)


def write_mat(cert: Certificate, path: str | Path, *, force: bool = False) -> Path:
    """MATLAB .mat with every variable (double, original coordinates), margins and the system matrices."""
    import io

    from scipy.io import savemat

    sysx = cert.system()
    d: dict[str, Any] = {k: np.array(v, dtype=float) for k, v in cert.data["variables_float"].items()}
    for j, m in enumerate(sysx.modes):
        d[f"A{j}"] = np.array([[float(x) for x in r] for r in m.A])
        d[f"F{j}"] = np.array([[float(x) for x in r] for r in m.F])
        if m.E:
            d[f"E{j}"] = np.array([[float(x) for x in r] for r in m.E])
        if m.S is not None:
            d[f"S{j}"] = np.array([[float(x) for x in r] for r in m.S])
    d["margins"] = {k.replace("[", "_").replace("]", ""): float(Fraction(v)) for k, v in cert.data["margins"].items()}
    d["variant"] = cert.variant
    buf = io.BytesIO()
    savemat(buf, d, do_compression=True)
    return _readable(atomic_write(path, buf.getvalue(), force=force))


def _readable(p: Path) -> Path:
    os.chmod(p, 0o644)  # certificates are meant to be shared and re-checked (mkstemp creates 0600)
    return p
