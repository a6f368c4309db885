"""Loading a sweep spec: parse it (:mod:`ppmc_verify.sweep.spec`), then let every evaluator check its options.

The parse knows the file's grammar; whether ``[lmi].variants`` or ``[simulation].controller``
name something that exists is the evaluators' knowledge (:mod:`ppmc_verify.sweep.evaluators`).
Checking both when the file is read means a bad option is one clear error before any point
runs, not an "error" in every row.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ppmc_verify.errors import InputError
from ppmc_verify.fileio import parse_toml, read_text_file
from ppmc_verify.sweep.evaluators import get_evaluator
from ppmc_verify.sweep.spec import MAX_POINTS, SweepSpec, parse_sweep_spec, simulation_batch_plan
from ppmc_verify.theory.gainset import GainSet

__all__ = ["check_options", "load_sweep_spec", "loads_sweep_spec", "sweep_spec_from_dict"]


def check_options(spec: SweepSpec, source: str) -> None:
    """Every evaluator validates its options now (a bad case would otherwise make every row 'error')."""
    try:
        for kind in spec.compute:
            get_evaluator(kind, spec)
        if "simulation" in spec.compute:
            simulation_batch_plan(spec)
            from ppmc_verify.sim.scenarios import resolve_scenario

            resolve_scenario(str(spec.simulation.get("case", "I")))
    except InputError as exc:
        text = str(exc)
        raise type(exc)(text if text.startswith(source) else f"{source}: {text}") from None


def sweep_spec_from_dict(
    data: Mapping[str, Any], *, source: str = "sweep spec", default_name: str = "sweep", gainset: GainSet | None = None,
    max_points: int = MAX_POINTS,
) -> SweepSpec:
    """Validate plain data (parsed TOML) into a :class:`~ppmc_verify.sweep.spec.SweepSpec`, options included."""
    spec = parse_sweep_spec(data, source=source, default_name=default_name, gainset=gainset, max_points=max_points)
    check_options(spec, source)
    return spec


def loads_sweep_spec(text: str, *, source: str = "sweep spec", default_name: str = "sweep", gainset: GainSet | None = None,
                     max_points: int = MAX_POINTS) -> SweepSpec:
    """Parse TOML text into a :class:`~ppmc_verify.sweep.spec.SweepSpec`."""
    data = parse_toml(text, source=source)
    return sweep_spec_from_dict(data, source=source, default_name=default_name, gainset=gainset, max_points=max_points)


def load_sweep_spec(path: str | Path, *, gainset: GainSet | None = None, max_points: int = MAX_POINTS) -> SweepSpec:
    """Load and validate a sweep spec file (a regular file of at most 1 MiB; docs/limits.md)."""
    p = Path(path)
    text = read_text_file(p, what="sweep spec")
    return loads_sweep_spec(text, source=str(p), default_name=p.stem, gainset=gainset, max_points=max_points)
