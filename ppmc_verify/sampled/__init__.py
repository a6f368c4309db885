"""The sampled-data verifier: the DSP loop as it runs, as a discrete-time piecewise-affine map (issues 12, 20).

Stage order: after the simulator (:mod:`ppmc_verify.sim`, whose ``simulate`` replays every counterexample) and
before the verdicts.  Modules, by concern:

* :mod:`~ppmc_verify.sampled.modes` -- the per-mode ZOH analysis (spectral radii, critical periods; information);
* :mod:`~ppmc_verify.sampled.pwa` -- the loop of one DSP period as a discrete PWA map, the load columns;
* :mod:`~ppmc_verify.sampled.exact_map` -- the map's rigorous rational data (the checker's own re-derivation);
* :mod:`~ppmc_verify.sampled.intervals` -- rigorous interval propagation of the map;
* :mod:`~ppmc_verify.sampled.orbits` -- verified periodic orbits and the unstable equilibrium;
* :mod:`~ppmc_verify.sampled.divergence` -- verified divergence (an unbounded trajectory);
* :mod:`~ppmc_verify.sampled.envelope` -- verified envelope violation under a load within Assumption 1;
* :mod:`~ppmc_verify.sampled.replay` -- the scenarios that replay a map state in ``simulate``;
* :mod:`~ppmc_verify.sampled.analysis` -- the verdict of one option set (certificate, counterexample);
* :mod:`~ppmc_verify.sampled.critical_rate` -- the critical-rate bracket by bisection;
* :mod:`~ppmc_verify.sampled.validate` -- the discrete certificate judged on simulated runs.

The implementation options themselves (rate, velocity, delay, observer) are owned by
:mod:`ppmc_verify.theory.implementation`.  Nothing here is trusted: every claim is decided by the exact checker
(:mod:`ppmc_verify.checker.discrete`, :mod:`ppmc_verify.checker.lp`) or by exact rational arithmetic on its data.
"""
