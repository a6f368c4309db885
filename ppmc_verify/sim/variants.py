"""The implementation-variant runs (docs/interpretations.md, item 12): the PPMC with one implementation choice changed.

The gain set's ``[implementation]`` and each single alternative alone (observer current, current bound in
the QP, computation delay, velocity measurement), plus the continuous-time controller (no ZOH), in the
report's cases; one :class:`VariantRun` per row.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ppmc_verify.theory.gainset import GainSet

VARIANT_CASES = ("II", "III")
CONTINUOUS_CASE = "II"
"""The one case run in continuous time (~15x a sampled run): it shows the sampled-data effect."""


@dataclass(frozen=True, kw_only=True)
class VariantRun:
    """The PPMC in one case with one implementation choice changed alone (docs/interpretations.md, item 12)."""

    label: str
    options: Mapping[str, Any]
    result: Any
    """The :class:`~ppmc_verify.sim.simulate.SimulationResult`, or None when the run failed."""
    error: str | None = None


def implementation_variants(gs: GainSet) -> list[tuple[str, dict[str, Any]]]:
    """The gain set's [implementation] and each single alternative (docs/interpretations.md, item 12), plus no ZOH."""
    imp = gs.implementation
    out: list[tuple[str, dict[str, Any]]] = [("gain set's choices (default)", {})]
    other_obs = "commanded" if imp.observer_current == "saturated" else "saturated"
    out.append((f"observer fed the {other_obs} current", {"observer_current": other_obs}))
    out.append((f"current bound in the QP: {'no' if imp.current_bound_in_qp else 'yes'}", {"current_bound_in_qp": not imp.current_bound_in_qp}))
    out.append((f"computation delay {1 - imp.delay_samples} sample", {"delay_samples": 1 - imp.delay_samples}))
    for vel in ("exact", "backward-difference", "encoder"):
        if vel != imp.velocity:
            out.append((f"velocity: {vel}" + (f" ({imp.encoder_lines} lines ×4)" if vel == "encoder" else ""), {"velocity": vel}))
    out.append(("continuous-time controller (no ZOH)", {"continuous": True}))
    return out


def variant_runs(gs: GainSet, case: str, duration_scale: float = 1.0) -> tuple[VariantRun, ...]:
    """Every row of :func:`implementation_variants` in ``case`` (the continuous-time row only in :data:`CONTINUOUS_CASE`).

    A run the simulator refuses (an option it does not model) is a row with its error, not a failure.
    """
    from ppmc_verify.sim.scenarios import builtin_case
    from ppmc_verify.sim.simulate import simulate

    scn = builtin_case(case)
    rows = []
    for label, kw in implementation_variants(gs):
        if kw.get("continuous") and case != CONTINUOUS_CASE:
            continue
        try:
            rows.append(VariantRun(label=label, options=kw,
                                   result=simulate(gs, scn, "ppmc", duration=scn.duration * duration_scale, **kw)))
        except Exception as exc:  # an option the simulator refuses is reported, not fatal
            rows.append(VariantRun(label=label, options=kw, result=None, error=f"{type(exc).__name__}: {exc}"))
    return tuple(rows)


def all_variant_runs(gs: GainSet, cases: Sequence[str] = VARIANT_CASES,
                     duration_scale: float = 1.0) -> dict[str, tuple[VariantRun, ...]]:
    """:func:`variant_runs` for each case."""
    return {case: variant_runs(gs, case, duration_scale) for case in cases}


__all__ = ["CONTINUOUS_CASE", "VARIANT_CASES", "VariantRun", "all_variant_runs", "implementation_variants", "variant_runs"]
