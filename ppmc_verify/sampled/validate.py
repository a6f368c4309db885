"""Validation of the sampled-data certificate by simulation (issue 12): the loop as ``simulate`` runs it.

Every sample of a simulated run inside the discrete certificate's box is judged (V must decrease to the next
sample); samples outside it are outside the hypotheses, counted and shown.  The continuous-time certificate's
validation is :mod:`ppmc_verify.sim.validate`; the minimum judged fraction is the same.
"""

from __future__ import annotations

from ppmc_verify.jsoncodec import JsonResult

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ppmc_verify.sim.simulate import simulate
from ppmc_verify.sim.validate import MIN_JUDGED_FRACTION
from ppmc_verify.status import AGREES, DISAGREES, NOT_COVERED, Status
from ppmc_verify.theory.gainset import GainSet


# MIN_JUDGED_FRACTION (top of the module) applies here too: judged / (judged + outside the box); samples at the
# equilibrium (V below 1e-10 roa_level, rounding noise of the converged state) have reached the claim.
CONVERGED_E = 1e-6  # rad: |e| at the end of a run below this (and |e'| below CONVERGED_W) counts as converged
CONVERGED_W = 1e-3  # rad/s


@dataclass(frozen=True, kw_only=True)
class SampledValidationRun:
    """One simulated run of the sampled loop, judged sample by sample against the discrete certificate."""

    name: str
    x1_0: float
    x2_0: float
    in_roa: bool | None  # V(z_0) <= roa_level (None without a certificate)
    samples: int
    judged: int  # samples inside the certificate's box: V must decrease to the next sample
    outside_box: int  # samples outside the box (outside the certificate's hypotheses): counted, not judged
    V_increases: int
    first_increase_t: float | None
    converged: bool
    oscillating: bool
    max_abs_e_tail: float
    max_abs_current_tail: float
    verdict: str  # a word of status.RUN_WORDS: AGREES | DISAGREES | NOT_COVERED
    message: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, kw_only=True)
class SampledValidation(JsonResult):
    """Validation by simulation of a sampled-data verdict: it can fail (module section docstring)."""

    status: Status
    message: str
    runs: tuple[SampledValidationRun, ...]
    judged_fraction: float
    min_judged_fraction: float
    seconds: float

    @property
    def success(self) -> bool:
        return self.status.success

    def to_dict(self) -> dict[str, Any]:
        return {"status": self.status.value, "message": self.message, "loop": "sampled",
                "judged_by": "the discrete-time certificate of the loop's own options (kind sampled)",
                "judged": sum(r.judged for r in self.runs), "judged_fraction": self.judged_fraction,
                "min_judged_fraction": self.min_judged_fraction, "n_runs": len(self.runs),
                "n_disagreements": sum(r.verdict == DISAGREES for r in self.runs),
                "samples_outside_hypotheses": sum(r.outside_box for r in self.runs),
                "runs": [r.to_dict() for r in self.runs], "seconds": self.seconds}


def _V_of(cert: dict[str, Any], pwa: Any):
    """V(z) of a sampled certificate (floats; the exact check already passed) and its box/level."""
    from fractions import Fraction

    blk = cert["sampled"]
    R = np.array([float(Fraction(x)) for x in blk["half_widths"]])
    S = np.append(R, 1.0)
    P = [np.array([[float(Fraction(x)) for x in r] for r in cert["variables"][f"P{c}"]]) for c in range(len(pwa.cells))]
    q = float(Fraction(blk["roa_level"]))

    def V(Z: np.ndarray) -> np.ndarray:
        C = pwa.cells_of(Z)
        Zb = np.hstack([Z, np.ones((Z.shape[0], 1))]) / S
        return np.einsum("ni,nij,nj->n", Zb, np.stack(P)[C], Zb)

    return V, R, q


def validate_sampled(gs: GainSet, opts: Any, certificate: dict[str, Any] | None = None, *, duration: float = 1.0,
                     spread: int = 8, seed: int = 1) -> SampledValidation:
    """Simulate the sampled loop (``simulate``, not the map) and judge every sample against the certificate.

    Runs: starts inside the certificate's proved region of attraction (when there is one) and a spread
    across the envelope (simulator-compatible: observer at 0).  Every sample inside the certificate's
    box is judged: V must decrease to the next sample (the certificate's decrease holds on the whole
    box).  Samples outside the box are outside the hypotheses: counted and shown.  Every run must
    converge (a run that oscillates or diverges fails the claim "the sampled loop converges", which a
    "holds" verdict makes); "holds" also needs at least :data:`MIN_JUDGED_FRACTION` of all samples judged.
    """
    from ppmc_verify.sampled.orbits import default_starts
    from ppmc_verify.sampled.pwa import build_sampled_pwa
    from ppmc_verify.sampled.replay import replay_scenario, states_from_run
    from ppmc_verify.theory.implementation import options_gainset

    t0 = time.perf_counter()
    pwa = build_sampled_pwa(gs, opts)
    g = options_gainset(gs, opts)
    starts: list[tuple[str, float, float]] = []
    V = R = q = None
    if certificate is not None:
        from ppmc_verify.errors import InputError

        blk = certificate.get("sampled") if isinstance(certificate, dict) else None
        if not isinstance(blk, dict) or blk.get("options") != opts.to_dict() or blk.get("states") != list(pwa.states) \
                or certificate.get("gainset_sha256") != gs.sha256():
            raise InputError("certificate: it is not the certificate of the loop being simulated (gain set, "
                             "sampled.options and states must match)")
        V, R, q = _V_of(certificate, pwa)
        # inside {V <= q}: a small box around the origin (radius from the level), then shrunk until V <= q/2
        for sx, sw in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
            z = pwa.initial_state(sx * R[0], sw * R[1])
            for _ in range(60):
                if V(z[None, :])[0] <= 0.5 * q:
                    break
                z = z * 0.7
            starts.append((f"in RoA ({sx:+d}, {sw:+d})", float(z[0]), float(z[1])))
    for k, z in enumerate(default_starts(pwa, spread, seed)):
        starts.append((f"spread {k}", float(z[0]), float(z[1])))
    runs = []
    tot = jud = 0
    for name, x1, x2 in starts:
        run = simulate(g, replay_scenario(x1, x2, duration=duration), "ppmc")
        Z = states_from_run(pwa, run)
        ok = np.all(np.isfinite(Z), axis=1)
        Z = Z[ok]
        n = len(Z)
        tail = slice(int(0.8 * n), n)
        conv = bool(n == len(run.t) and abs(Z[-1, 0]) <= CONVERGED_E and abs(Z[-1, 1]) <= CONVERGED_W)
        cur_tail = float(np.max(np.abs(run.u_applied[tail]))) if n else math.nan
        e_tail = float(np.max(np.abs(Z[tail, 0]))) if n else math.nan
        osc = bool(not conv and n == len(run.t))
        in_roa = None
        inc = judged = outside = 0
        t_inc = None
        if V is not None:
            Vz = V(Z)
            in_roa = bool(Vz[0] <= q)
            inbox = np.all(np.abs(Z) <= R[None, :], axis=1)
            floor = 1e-10 * q  # below this V is rounding noise of the converged state
            chk = inbox[:-1] & (Vz[:-1] > floor)
            bad = chk & (Vz[1:] >= Vz[:-1])
            judged, inc = int(chk.sum()), int(bad.sum())
            outside = int((~inbox[:-1]).sum())
            t_inc = float(run.t[:-1][ok[:-1]][:len(bad)][bad][0]) if inc else None
        tot += judged + outside  # samples at the equilibrium (V below the floor) have reached the claim
        jud += judged
        msgs = []
        if inc:
            msgs.append(f"V increased at {inc} of {judged} judged samples (first at t = {t_inc:.4g} s)")
        if not conv:
            msgs.append(f"did not converge: |e| <= {e_tail:.3g} rad, |i| <= {cur_tail:.3g} A in the last 20 % "
                        + ("(oscillating)" if osc else "(diverged)"))
        if in_roa and outside:
            msgs.append(f"started in the proved region of attraction but left the box at {outside} samples")
        if inc or not conv or (in_roa and outside):
            verdict = DISAGREES
        elif judged == 0:
            verdict = NOT_COVERED
        else:
            verdict = AGREES
        runs.append(SampledValidationRun(
            name=name, x1_0=x1, x2_0=x2, in_roa=in_roa, samples=n, judged=judged, outside_box=outside,
            V_increases=inc, first_increase_t=t_inc, converged=conv, oscillating=osc, max_abs_e_tail=e_tail,
            max_abs_current_tail=cur_tail, verdict=verdict, message="; ".join(msgs) or "no disagreement"))
    frac_j = jud / tot if tot else 0.0
    dis = [r for r in runs if r.verdict == DISAGREES]
    mode = f"sampled loop at {opts.rate:g} Hz ({opts.label()})"
    if dis:
        status = Status.FAILS
        msg = (f"{len(dis)} of {len(runs)} runs of the {mode} contradict the claim: "
               + "; ".join(f"{r.name}: {r.message}" for r in dis[:2]) + (" ..." if len(dis) > 2 else ""))
    elif certificate is not None and frac_j >= MIN_JUDGED_FRACTION:
        status = Status.HOLDS
        msg = (f"{len(runs)} runs of the {mode} converge; V decreased at every one of {jud} judged samples "
               f"({frac_j:.0%} of all; {sum(r.outside_box for r in runs)} outside the certificate's box, not judged)")
    else:
        status = Status.NOT_ESTABLISHED
        msg = (f"{len(runs)} runs of the {mode}: no contradiction, but only {frac_j:.0%} of the samples were judged "
               f"(minimum {MIN_JUDGED_FRACTION:.0%})" + ("" if certificate is not None else "; no certificate to judge by"))
    return SampledValidation(status=status, message=msg, runs=tuple(runs), judged_fraction=frac_j,
                             min_judged_fraction=MIN_JUDGED_FRACTION, seconds=time.perf_counter() - t0)


__all__ = ["validate_sampled", "SampledValidation", "SampledValidationRun", "CONVERGED_E", "CONVERGED_W"]
