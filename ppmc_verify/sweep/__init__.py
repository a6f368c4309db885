"""Gain-space sweeps (stage package): spec, points, journal, run loop, maps, stage evaluators.

=============================  ===========================================================
:mod:`~ppmc_verify.sweep.spec`        the sweep spec file's grammar (parsing)
:mod:`~ppmc_verify.sweep.load`        loading a spec: parse, then every evaluator checks its options
:mod:`~ppmc_verify.sweep.points`      deterministic points and the gain set of a point
:mod:`~ppmc_verify.sweep.journal`     the output CSV (journal), its lock, reading it back
:mod:`~ppmc_verify.sweep.run`         the run loop (:func:`run_sweep`)
:mod:`~ppmc_verify.sweep.maps`        heatmaps of a finished table
:mod:`~ppmc_verify.sweep.evaluators`  the per-point stage computations
:mod:`~ppmc_verify.sweep.executors`   serial, process-pool and Dask executors
:mod:`~ppmc_verify.sweep.campaign`    robustness campaigns (binomial intervals)
=============================  ===========================================================

The public names below are re-exported here.
"""

from __future__ import annotations

from ppmc_verify.sweep.evaluators import EVALUATORS, Evaluator, columns_of, get_evaluator
from ppmc_verify.sweep.journal import SweepTable, count_done, read_sweep_table
from ppmc_verify.sweep.maps import MapImage, map_paths, render_maps, write_maps
from ppmc_verify.sweep.points import Point, generate_points, point_gainset, point_seed, point_values, scenario_values
from ppmc_verify.sweep.run import ChunkTask, SweepResult, evaluate_chunk, run_sweep
from ppmc_verify.sweep.load import load_sweep_spec, loads_sweep_spec, sweep_spec_from_dict
from ppmc_verify.sweep.spec import Axis, MapSpec, SweepSpec

__all__ = [
    "Axis",
    "MapSpec",
    "SweepSpec",
    "Point",
    "Evaluator",
    "EVALUATORS",
    "SweepResult",
    "SweepTable",
    "ChunkTask",
    "load_sweep_spec",
    "loads_sweep_spec",
    "sweep_spec_from_dict",
    "generate_points",
    "point_values",
    "point_seed",
    "point_gainset",
    "scenario_values",
    "columns_of",
    "evaluate_chunk",
    "run_sweep",
    "count_done",
    "read_sweep_table",
    "get_evaluator",
    "write_maps",
    "render_maps",
    "map_paths",
    "MapImage",
]
