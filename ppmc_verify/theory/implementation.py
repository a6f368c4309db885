"""The implementation options of the sampled loop: their one owner (interpretation 12).

Every stage that needs the DSP rate or an implementation option of the loop as it runs (the sampled map,
its certificates and counterexamples, the replays in ``simulate``, the certificate file's ``sampled.options``)
reads them through :class:`SampledOptions`: :func:`options_for` takes them from the gain set's
``controller.sample_rate`` and ``[implementation]`` table (with explicit overrides), :func:`options_gainset`
and :func:`gainset_changes` turn them back into the gain set the simulator runs (dotted updates), and
:func:`options_from_dict` reads the ``sampled.options`` block of a certificate (the inverse of
:meth:`SampledOptions.to_dict`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from ppmc_verify.errors import InputError
from ppmc_verify.names import canonical_option, certificate_spelling
from ppmc_verify.theory.gainset import GainSet

VELOCITIES = ("exact", "backward-difference")
"""The velocity measurements of the sampled map (ppmc_verify.names: 'backward_difference' is read as an alias)."""
OBSERVER_DISCRETISATIONS = ("euler", "exact-hold", "tustin")


@dataclass(frozen=True, kw_only=True)
class SampledOptions:
    """Implementation options of the sampled loop (interpretation 12), all explicit.

    ``None`` fields of :func:`options_for` take the gain set's ``[implementation]``.
    """

    rate: float
    velocity: str = "exact"
    delay_samples: float = 0.0
    observer_current: str = "saturated"
    current_bound_in_qp: bool = False
    observer_discretisation: str = "euler"
    inertia_mismatch: bool = True

    def __post_init__(self) -> None:
        for key in ("velocity", "observer_discretisation", "observer_current"):  # an alias reads as the canonical word
            object.__setattr__(self, key, canonical_option(key, getattr(self, key)))
        if not (isinstance(self.rate, (int, float)) and math.isfinite(self.rate) and self.rate > 0):
            raise InputError(f"rate = {self.rate!r}: must be a finite number of Hz > 0")
        if self.velocity not in VELOCITIES:
            raise InputError(f"velocity = {self.velocity!r}: must be one of {', '.join(VELOCITIES)} "
                             "(the encoder's quantisation is not affine; its linear part is backward-difference)")
        if not (isinstance(self.delay_samples, (int, float)) and 0.0 <= self.delay_samples <= 1.0):
            raise InputError(f"delay = {self.delay_samples!r}: must be a fraction of a sample, 0 <= delay <= 1")
        if self.observer_current not in ("saturated", "commanded"):
            raise InputError(f"observer_current = {self.observer_current!r}: must be 'saturated' or 'commanded'")
        if self.observer_discretisation not in OBSERVER_DISCRETISATIONS:
            raise InputError(f"observer_discretisation = {self.observer_discretisation!r}: the sampled PWA map "
                             f"supports {', '.join(OBSERVER_DISCRETISATIONS)}")

    @property
    def h(self) -> float:
        return 1.0 / self.rate

    def label(self) -> str:
        return (f"{self.rate:g} Hz, velocity {self.velocity}, delay {self.delay_samples}, "
                f"inertia mismatch {'on' if self.inertia_mismatch else 'off'}, observer {self.observer_discretisation} "
                f"fed {self.observer_current}" + (", bound in QP" if self.current_bound_in_qp else ""))

    def to_dict(self) -> dict[str, Any]:
        """The ``sampled.options`` block of a certificate (its values in the file format's spelling,
        :data:`ppmc_verify.names.CERTIFICATE_SPELLING`; :func:`options_from_dict` reads it back)."""
        return {"rate_hz": self.rate, "velocity": certificate_spelling("velocity", self.velocity), "delay_samples": self.delay_samples,
                "observer_current": self.observer_current, "current_bound_in_qp": self.current_bound_in_qp,
                "observer_discretisation": self.observer_discretisation, "inertia_mismatch": self.inertia_mismatch}


def map_velocity(velocity: str) -> str:
    """The sampled map's velocity for a gain set's ``implementation.velocity``: the encoder's quantiser is not
    affine, so the map models its linear part (backward-difference); the one place this is decided."""
    vel = canonical_option("velocity", velocity)
    return "backward-difference" if vel == "encoder" else vel


def model_gap(gs: GainSet, opts: "SampledOptions") -> str | None:
    """Why the sampled maps under ``opts`` are not the loop ``simulate`` runs for ``gs``, or None: the encoder's
    quantiser, which :func:`map_velocity` replaces by its linear part.  With a gap no proof or orbit of the map decides
    a claim about the loop as it runs (they stay as evidence)."""
    if canonical_option("velocity", gs.implementation.velocity) == "encoder" and opts.velocity == "backward-difference":
        return ("the gain set's velocity is 'encoder': simulate quantises the angle, but the sampled maps take the "
                "encoder as a backward difference without its quantiser, so their proofs and orbits are of another loop")
    return None


def options_for(gs: GainSet, *, rate: float | None = None, velocity: str | None = None, delay: int | None = None,
                observer_discretisation: str | None = None, inertia_mismatch: bool | None = None,
                observer_current: str | None = None, current_bound_in_qp: bool | None = None) -> SampledOptions:
    """The gain set's implementation options with explicit overrides (``None`` keeps the gain set's)."""
    imp = gs.implementation
    vel = map_velocity(imp.velocity if velocity is None else velocity)
    od = imp.observer_discretisation if observer_discretisation is None else observer_discretisation
    if getattr(imp, "current_loop", "ideal") != "ideal":
        raise InputError(f"implementation.current_loop = {imp.current_loop!r}: the sampled PWA map models the "
                         "ideal current loop only (i_q = sat(i_q*))")
    return SampledOptions(
        rate=float(gs.controller.sample_rate if rate is None else rate), velocity=vel,
        delay_samples=float(imp.delay_samples if delay is None else delay),
        observer_current=imp.observer_current if observer_current is None else observer_current,
        current_bound_in_qp=imp.current_bound_in_qp if current_bound_in_qp is None else current_bound_in_qp,
        observer_discretisation=od, inertia_mismatch=True if inertia_mismatch is None else inertia_mismatch)


def gainset_changes(opts: SampledOptions) -> dict[str, Any]:
    """The dotted gain-set updates under which ``simulate`` runs the loop of ``opts`` at rest (reference amplitude 0).

    The one mapping from options to a gain set (written into every replay as ``gainset_changes``).
    """
    changes: dict[str, Any] = {
        "reference.amplitude": 0.0, "controller.sample_rate": opts.rate,
        "implementation.velocity": opts.velocity, "implementation.delay_samples": opts.delay_samples,
        "implementation.observer_current": opts.observer_current,
        "implementation.current_bound_in_qp": opts.current_bound_in_qp,
        "implementation.observer_discretisation": opts.observer_discretisation}
    if not opts.inertia_mismatch:
        changes["plant.inertia_error"] = 0.0
    return changes


def options_gainset(gs: GainSet, opts: SampledOptions) -> GainSet:
    """``gs`` at rest with the implementation options of ``opts`` (the gain set ``simulate`` needs to run the map's loop)."""
    return gs.with_updates(**gainset_changes(opts))


def at_rest_gainset(gs: GainSet) -> GainSet:
    """``gs`` with the reference at rest (amplitude 0): the operating condition of the at-rest map."""
    return gs.with_updates(**{"reference.amplitude": 0.0})


def options_from_dict(o: Mapping[str, Any]) -> SampledOptions:
    """The inverse of :meth:`SampledOptions.to_dict` (a certificate's ``sampled.options`` block)."""
    return SampledOptions(rate=float(o["rate_hz"]), velocity=o["velocity"], delay_samples=float(o["delay_samples"]),
                          observer_current=o["observer_current"], current_bound_in_qp=bool(o["current_bound_in_qp"]),
                          observer_discretisation=o["observer_discretisation"],
                          inertia_mismatch=bool(o["inertia_mismatch"]))


__all__ = ["SampledOptions", "map_velocity", "model_gap", "options_for", "options_from_dict", "options_gainset", "gainset_changes",
           "at_rest_gainset", "VELOCITIES", "OBSERVER_DISCRETISATIONS"]
