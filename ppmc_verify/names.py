"""One spelling for every option value and stage name; the other spellings accepted as aliases.

Option values are spelled with hyphens (the command-line habit): ``backward-difference``,
``exact-hold``, ``first-order``, ``restricted-jr``.  Pipeline stage names are the words the
report prints (``critical rates``).  On input -- command-line flags, a gain set's
``[implementation]``, :class:`~ppmc_verify.theory.implementation.SampledOptions`, a certificate's
``sampled.options`` -- ``_``, ``-`` and (for stage names) a space are interchangeable, and case
does not matter: ``backward_difference`` reads as ``backward-difference``, ``--skip critical-rates``
as the stage ``critical rates``.  docs/gainset-format.md ("Spellings") lists both.

Certificate files keep the spelling their format was written with (format 1:
``velocity = "backward_difference"``, see :data:`CERTIFICATE_SPELLING`): the trusted checker reads
files written before this module existed, and its input format does not move with the CLI's.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from ppmc_verify.errors import InputError

OPTION_VALUES: Mapping[str, tuple[str, ...]] = {
    "velocity": ("exact", "backward-difference", "encoder"),
    "observer_discretisation": ("euler", "exact-hold", "tustin"),
    "observer_current": ("saturated", "commanded"),
    "current_loop": ("ideal", "first-order"),
    "infeasible_fallback": ("midpoint", "baseline", "c1", "c2"),
}
"""The canonical values of every ``[implementation]`` option that takes a word."""

CERTIFICATE_SPELLING: Mapping[str, Mapping[str, str]] = {"velocity": {"backward-difference": "backward_difference"}}
"""Canonical value -> the spelling a certificate's ``sampled.options`` block stores (format 1, read by the checker)."""


def _key(text: str) -> str:
    return " ".join(text.strip().lower().replace("_", " ").replace("-", " ").split())


def aliases(canonical: str) -> tuple[str, ...]:
    """The other accepted spellings of ``canonical`` (underscore, hyphen or space between its words)."""
    words = _key(canonical).split(" ")
    if len(words) < 2:
        return ()
    return tuple(s for s in ("_".join(words), "-".join(words), " ".join(words)) if s != canonical)


def canonical_word(value: object, allowed: Iterable[str]) -> object:
    """``value`` spelled as the one of ``allowed`` it names (an alias of it), else ``value`` unchanged.

    Leaves the refusal to the caller's own rule (which names the field and the allowed values).
    """
    if not isinstance(value, str):
        return value
    k = _key(value)
    for a in allowed:
        if _key(a) == k:
            return a
    return value


def canonical_option(key: str, value: object) -> object:
    """``[implementation].<key>`` = ``value`` in its canonical spelling (unchanged when ``key`` or ``value`` is unknown)."""
    return canonical_word(value, OPTION_VALUES.get(key, ()))


def certificate_spelling(key: str, value: str) -> str:
    """The spelling of option value ``value`` in a certificate file (:data:`CERTIFICATE_SPELLING`)."""
    return CERTIFICATE_SPELLING.get(key, {}).get(value, value)


def canonical_stage(name: str, stages: Iterable[str], *, flag: str = "--skip") -> str:
    """The pipeline stage ``name`` names (``critical-rates``, ``Critical_Rates`` -> ``critical rates``).

    Raises :class:`~ppmc_verify.errors.InputError` naming the stages (canonical spelling) when it is none.
    """
    stages = tuple(stages)
    found = canonical_word(name, stages)
    if found in stages:
        return str(found)
    import difflib

    close = difflib.get_close_matches(_key(str(name)), [_key(s) for s in stages], n=1, cutoff=0.75)
    hint = f" did you mean '{stages[[_key(s) for s in stages].index(close[0])]}'?" if close else ""
    listed = ", ".join(f"'{s}'" for s in stages)
    raise InputError(f"{flag} = {name!r}: not a pipeline stage;{hint} stages are {listed} "
                     "('-' or '_' may stand for the space: critical-rates)")


__all__ = ["CERTIFICATE_SPELLING", "OPTION_VALUES", "aliases", "canonical_option", "canonical_stage", "canonical_word",
           "certificate_spelling"]
