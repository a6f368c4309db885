"""`ppmc-verify sweep`: gain-space certification maps and robustness campaigns."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._app import EXIT_OK, JSON_OPT, app, console, edge, err_console, load, output_stem, print_json, progress, show_progress

_HELP = """Sweep the gain space (grid or random sample) or run a robustness campaign.

SPEC is a TOML sweep spec (see examples/sweeps/): axes over any gain-set keys
(k1 k2 l1 l2 L delta0 delta1, performance.p1.a, ...; linspace / logspace /
list grids, uniform / loguniform / choice random draws with a seed) and what
to compute per point: conditions (Theorem 1/2 verdicts and margins), lmi
(certificate of (29) with the exact check), simulation (metrics).

Results go to --out (CSV; default NAME_GAINSET-HASH.csv: the spec's name, the base gain
set's name and 8 hex digits of its SHA-256), appended as points finish.
Re-running the same command with the same --out resumes: finished points
are kept, only the rest is computed; a file of another spec is refused
(--force starts over).  --maps DIR draws heatmaps of margins and of the
certified region over the spec's [maps] axes (existing map files are not
replaced without --force; use another DIR to redraw the maps of a finished
sweep).

A spec with a [campaign] table is a robustness campaign: it reports the
probability of envelope violation with a confidence interval and the worst
case.  --campaign without SPEC runs the default campaign for the gain set
(inertia error, load amplitude/frequency, initial state; encoder 2500x4 and
backward-difference velocity), with --samples runs per measurement method.

Executors: local processes (--workers N, default all cores) or a Dask
cluster (--scheduler tcp://HOST:PORT, needs the 'dask' extra).  Results do
not depend on the executor.  --json prints a summary (counts, rate, output,
columns, and for a campaign the estimate, interval, groups and worst case).
With --scheduler, a cluster without any worker for --worker-timeout seconds
(none at the start, or the last one lost) stops the sweep with a message.
Specs are refused above --max-points points (default 1,000,000).

Exit codes: 0 done, 2 bad input (or a failed executor or no Dask worker;
finished points are kept), 3 internal error, 130 interrupted (rerun to
resume).
"""


@app.command(help=_HELP)
@edge
def sweep(
    spec: Optional[Path] = typer.Argument(None, help="Sweep spec TOML (optional with --campaign).", show_default=False),
    gainset: Optional[Path] = typer.Option(None, "--gainset", "-g", help="Base gain set; default: the paper's."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Result table (.csv, or .parquet with pyarrow); default <spec name>_<gain set>-<hash>.csv."),
    workers: Optional[int] = typer.Option(None, "--workers", "-w", help="Local worker processes; default all cores; 1 = in-process."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address tcp://HOST:PORT."),
    resume: bool = typer.Option(True, "--resume/--no-resume", help="Continue an existing --out of the same spec."),
    force: bool = typer.Option(False, "--force", help="Start over: replace an existing --out and map files."),
    maps: Optional[Path] = typer.Option(None, "--maps", help="Directory for the heatmaps (PNG/SVG per the spec's maps.formats)."),
    campaign: bool = typer.Option(False, "--campaign", help="Robustness campaign: without SPEC, the default one."),
    samples: Optional[int] = typer.Option(None, "--samples", help="With --campaign and no SPEC: runs per measurement method (default 200)."),
    seed: Optional[int] = typer.Option(None, "--seed", help="With --campaign and no SPEC: master seed (default 2026)."),
    max_points: int = typer.Option(1_000_000, "--max-points", help="Refuse specs with more points than this (docs/limits.md)."),
    worker_timeout: float = typer.Option(60.0, "--worker-timeout",
                                         help="With --scheduler: stop after this many seconds without any Dask worker "
                                         "(finished points are kept; rerun to resume)."),
    json_output: bool = JSON_OPT,
) -> None:
    from ppmc_verify.sweep.campaign import default_campaign_spec, summarise_campaign
    from ppmc_verify.errors import InputError
    from ppmc_verify.sweep.executors import make_executor
    from ppmc_verify.fileio import check_writable
    from ppmc_verify.sweep.journal import count_done
    from ppmc_verify.sweep.maps import map_paths, write_maps
    from ppmc_verify.sweep.run import run_sweep
    from ppmc_verify.sweep.load import load_sweep_spec

    if max_points < 1:
        raise InputError(f"--max-points = {max_points}: must be an integer >= 1")
    if not 0 < worker_timeout <= 86400:
        raise InputError(f"--worker-timeout = {worker_timeout}: must be a number of seconds in (0, 86400]")
    gs = load(gainset)
    if spec is None:
        if not campaign:
            raise InputError("SPEC: missing; give a sweep spec TOML file, or --campaign for the default robustness campaign")
        if samples is not None and samples < 1:
            raise InputError(f"--samples = {samples}: must be an integer >= 1")
        if seed is not None and seed < 0:
            raise InputError(f"--seed = {seed}: must be an integer >= 0")
        sp = default_campaign_spec(gs, samples=samples or 200, seed=2026 if seed is None else seed)
    else:
        if samples is not None or seed is not None:
            raise InputError("--samples/--seed only apply to the default campaign (--campaign without SPEC); set them in the spec")
        sp = load_sweep_spec(spec, gainset=gs, max_points=max_points)
        if campaign and sp.campaign is None:
            raise InputError(f"{spec}: --campaign given but the spec has no [campaign] table")
    # the base gain set is part of the default name: one spec over two gain sets never shares a journal
    out_path = out if out is not None else Path(f"{sp.name}_{output_stem(gs.name, gs.sha256())}.csv")
    from ppmc_verify.fileio import check_output_directory

    check_output_directory(out_path)  # before the work: a parent that is a file, a read-only directory
    if maps is not None:
        if sp.maps is None:
            raise InputError(f"--maps '{maps}': the spec has no [maps] table naming the x and y axes")
        if maps.exists() and not maps.is_dir():
            raise InputError(f"--maps '{maps}' exists and is not a directory")
        check_writable(map_paths(sp, maps), force=force)  # refuse before a long sweep, not after
    if workers is not None and workers < 1:
        raise InputError(f"--workers = {workers}: must be an integer >= 1")
    executor = make_executor(workers=workers, scheduler=scheduler, no_worker_timeout=worker_timeout)
    already = 0 if force else count_done(sp, gs, out_path)
    label = f"sweep {sp.name}" + (f" ({already} of {sp.n_points} points already in {out_path})" if already else "")
    try:
        with progress(show_progress(json_output), label, total=sp.n_points - already) as advance:
            result = run_sweep(sp, gs, out=out_path, executor=executor, resume=resume, force=force, progress=advance)
    except KeyboardInterrupt:
        err_console.print(f"interrupted; finished points are in '{out_path}' -- run the same command again to resume", markup=False, soft_wrap=True)
        raise typer.Exit(130) from None
    finally:
        executor.close()
    written = []
    if maps is not None:
        written = write_maps(result.table, sp, maps, force=force)
    camp = summarise_campaign(result.table, sp, gainset_name=gs.name) if sp.campaign is not None else None
    if json_output:
        data = {"verdict": "not established", **result.summary()}  # a sweep tabulates points; it decides no claim
        data["maps"] = [str(p) for p in written]
        if camp is not None:
            data["campaign"] = camp.as_dict()
        print_json(data)
        raise typer.Exit(EXIT_OK)
    console.print(f"sweep '{sp.name}' on gain set '{gs.name}': {result.message}", markup=False, soft_wrap=True)
    console.print(f"table: {out_path}", markup=False, soft_wrap=True)
    for p in written:
        console.print(f"map: {p}", markup=False, soft_wrap=True)
    if camp is not None:
        console.print(f"campaign: {camp.message}", markup=False, soft_wrap=True)
        for g in camp.groups:
            label = ", ".join(f"{k}={v}" for k, v in g.group.items())
            console.print(
                f"  {label}: {g.k}/{g.n} = {g.probability:.4g}, interval [{g.low:.4g}, {g.high:.4g}]", markup=False, soft_wrap=True
            )
        if camp.worst is not None:
            params = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in camp.worst["parameters"].items())
            mm = camp.worst["metrics"].get("sim.min_envelope_margin")
            closest = f", min envelope margin {mm:.6g} rad" if isinstance(mm, float) else ""
            console.print(
                f"  worst case: point {camp.worst['point_id']}, {camp.metric} = {camp.worst['value']:.6g}{closest} at {params}",
                markup=False, soft_wrap=True,
            )
    raise typer.Exit(EXIT_OK)


