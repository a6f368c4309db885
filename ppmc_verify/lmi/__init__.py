"""LMI synthesis of piecewise quadratic Lyapunov functions (29) -- cvxpy + Clarabel (untrusted).

* :mod:`~ppmc_verify.lmi.synthesis` -- the generic J&R synthesis for PWA systems, DPP problems,
  rounding and the map back to original coordinates;
* :mod:`~ppmc_verify.lmi.scaling` -- exact power-of-two time/state scaling;
* :mod:`~ppmc_verify.lmi.diagnose` -- evidence of infeasibility (structural directions, Farkas);
* :mod:`~ppmc_verify.lmi.ppmc` -- the variants of (29) for the PPMC closed loop;
* :mod:`~ppmc_verify.lmi.exact` -- the exact rational linear algebra these need.

Nothing here is trusted: a certificate is believed only after :mod:`ppmc_verify.checker`
accepts the serialised file.
"""

from ppmc_verify.lmi.ppmc import VARIANTS, certify_variants, ppmc_pwa, synthesize_ppmc
from ppmc_verify.lmi.scaling import Scaling, choose_scaling
from ppmc_verify.lmi.synthesis import SOLVER_STATUS, SynthesisResult, exact_system, synthesize, synthesize_common

__all__ = [
    "SOLVER_STATUS",
    "VARIANTS",
    "Scaling",
    "SynthesisResult",
    "certify_variants",
    "choose_scaling",
    "exact_system",
    "ppmc_pwa",
    "synthesize",
    "synthesize_common",
    "synthesize_ppmc",
]
