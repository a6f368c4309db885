"""The sampled-data stage over the report's option sets: one verdict per set, then their critical rates.

Orchestration only; the math is in :mod:`ppmc_verify.sampled` (:func:`~ppmc_verify.sampled.analysis.analyse_sampled`,
:func:`~ppmc_verify.sampled.critical_rate.with_critical_rate`).
"""

from __future__ import annotations

from typing import Any, Sequence

from ppmc_verify.sampled.analysis import SampledResult, analyse_sampled
from ppmc_verify.sampled.critical_rate import with_critical_rate
from ppmc_verify.theory.gainset import GainSet


PAPER_OPTION_SETS = (
    ("exact velocity", {"velocity": "exact", "delay": 0.0}),
    ("backward-difference velocity", {"velocity": "backward-difference", "delay": 0.0}),
    ("one-sample delay", {"velocity": "exact", "delay": 1.0}),
    ("exact velocity, nominal inertia", {"velocity": "exact", "delay": 0.0, "inertia_mismatch": False}),
    ("backward difference, nominal inertia", {"velocity": "backward-difference", "delay": 0.0,
                                              "inertia_mismatch": False}),
    ("one-sample delay, nominal inertia", {"velocity": "exact", "delay": 1.0, "inertia_mismatch": False}),
)


REPORT_OPTION_SETS = PAPER_OPTION_SETS
PERFORMANCE_OPTION_SETS = PAPER_OPTION_SETS[:3]
"""The design verdict's option sets (issue 22): exact velocity, backward-difference velocity, one-sample delay."""
"""The report's rows: exact velocity, backward-difference velocity and one-sample delay, each with the gain set's
inertia mismatch and with the nominal inertia."""


def option_sets(gs: GainSet, sets: Any = REPORT_OPTION_SETS, *, own_first: bool = True) -> list[tuple[str, Any]]:
    """(name, :class:`~ppmc_verify.sampled.pwa.SampledOptions`) for each named option set; with ``own_first``
    the gain set's own options lead (they decide the Sampled-data claim)."""
    from ppmc_verify.theory.implementation import options_for

    return ([("gain set's own options", options_for(gs))] if own_first else []) + \
        [(name, options_for(gs, **o)) for name, o in sets]


def same_loop_key(gs: GainSet, o: Any) -> tuple:
    """Options that give the same sampled loop get the same key: with ``plant.inertia_error = 0`` the inertia
    mismatch flag changes nothing (J_true = J), so a "nominal inertia" set is the set without it."""
    d = o.to_dict()
    if gs.plant.inertia_error == 0:
        d["inertia_mismatch"] = True
    return tuple(sorted(d.items()))


def performance_option_sets(gs: GainSet) -> list[tuple[str, Any]]:
    """The design verdict's option sets (:data:`PERFORMANCE_OPTION_SETS`, issue 22) as (names, options): the gain
    set's own loop first (options None: the own options, which decide the claim), then each other loop once, its
    names joined by " = " when several give it (:func:`same_loop_key`)."""
    from ppmc_verify.theory.implementation import options_for

    own = same_loop_key(gs, options_for(gs))
    out: dict[Any, tuple[list[str], Any]] = {own: (["gain set's own options"], None)}
    for name, o in option_sets(gs, PERFORMANCE_OPTION_SETS, own_first=False):
        out.setdefault(same_loop_key(gs, o), ([], o))[0].append(name)
    return [(" = ".join(names), o) for names, o in out.values()]


def analyse_option_sets(gs: GainSet, sets: Any = REPORT_OPTION_SETS, *, own_first: bool = True,
                        **kw: Any) -> list[tuple[str, SampledResult]]:
    """:func:`analyse_sampled` for each of :func:`option_sets`; a set with the same loop as an earlier one
    (:func:`same_loop_key`: the same options, or the nominal-inertia twin when ``inertia_error = 0``) reuses its
    result -- the same object, computed once; the report's tables show such sets as one row ("a = b")."""
    out: list[tuple[str, SampledResult]] = []
    done: dict[Any, SampledResult] = {}
    for name, o in option_sets(gs, sets, own_first=own_first):
        key = same_loop_key(gs, o)
        if key not in done:
            done[key] = analyse_sampled(gs, o, **kw)
        out.append((name, done[key]))
    return out


def add_critical_rates(gs: GainSet, results: Sequence[tuple[str, SampledResult]], sets: Any = REPORT_OPTION_SETS, *,
                       own_first: bool = True, **kw: Any) -> list[tuple[str, SampledResult]]:
    """The :func:`analyse_option_sets` results (same ``sets`` and ``own_first``) with their critical-rate
    brackets (:func:`with_critical_rate`); a shared result is bisected once."""
    named = option_sets(gs, sets, own_first=own_first)
    if [n for n, _ in named] != [n for n, _ in results]:
        raise ValueError("add_critical_rates: the results are not those of these option sets")
    done: dict[int, SampledResult] = {}
    out = []
    for (name, o), (_, res) in zip(named, results):
        if id(res) not in done:
            done[id(res)] = with_critical_rate(gs, o, res, **kw)
        out.append((name, done[id(res)]))
    return out


__all__ = ["performance_option_sets", "same_loop_key", "analyse_option_sets", "add_critical_rates", "option_sets", "PAPER_OPTION_SETS", "PERFORMANCE_OPTION_SETS", "REPORT_OPTION_SETS"]
