"""Heatmaps and region maps of a finished sweep table over the spec's ``[maps]`` axes.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ppmc_verify.errors import InputError
from ppmc_verify.sweep.evaluators import columns_of, get_evaluator
from ppmc_verify.sweep.journal import SweepTable
from ppmc_verify.sweep.spec import STATUS_OK, SweepSpec


def _map_grid(table: SweepTable, spec: SweepSpec, col: str, kind: str) -> tuple[list[Any], list[Any], np.ndarray]:
    """Values over (x, y): the worst over the other axes (min margin; flag true only if all true)."""
    assert spec.maps is not None
    ax = {a.key: a for a in spec.axes}
    xs, ys = list(ax[spec.maps.x].values), list(ax[spec.maps.y].values)
    z = np.full((len(ys), len(xs)), np.nan)
    xcol, ycol, scol = table.column(spec.maps.x), table.column(spec.maps.y), table.column("status")
    vals = table.array(col)
    for xv, yv, st, v in zip(xcol, ycol, scol, vals):
        if st != STATUS_OK or math.isnan(v):
            continue
        i, j = xs.index(xv), ys.index(yv)
        cur = z[j, i]
        worse = max if kind == "excess" else min  # flags: min of 1/0 is "true for all"
        z[j, i] = v if math.isnan(cur) else worse(cur, v)
    return xs, ys, z


def _ticks(values: Sequence[Any]) -> list[str]:
    """Tick labels with the fewest significant digits (>= 3) that keep neighbours distinct."""
    if not all(isinstance(v, float) for v in values):
        return [str(v) for v in values]
    for digits in range(3, 13):
        labels = [f"{v:.{digits}g}" for v in values]
        if len(set(labels)) == len(labels):
            return labels
    return [repr(v) for v in values]


@dataclass(frozen=True)
class MapImage:
    """One rendered map: the column it shows, its kind, the format and the file's bytes."""

    column: str
    kind: str
    format: str
    data: bytes
    filename: str


def write_maps(
    table: SweepTable, spec: SweepSpec, directory: str | Path, *, force: bool = False, formats: Sequence[str] | None = None
) -> list[Path]:
    """Write :func:`render_maps` to ``directory`` (atomically), one file per map and format.

    Raises
    ------
    InputError
        If the spec has no ``[maps]`` table, or a file exists and not ``force``.
    """
    from ppmc_verify.fileio import atomic_write, check_writable

    if spec.maps is None:
        raise InputError(f"sweep spec '{spec.name}': maps need a [maps] table with x and y axes")
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise InputError(f"--maps '{directory}' exists and is not a directory")
    fmts = tuple(formats or spec.maps.formats)
    check_writable([directory / _map_filename(spec, c, f) for c, _ in _map_targets(table, spec) for f in fmts], force=force)
    return [atomic_write(directory / im.filename, im.data, force=True) for im in render_maps(table, spec, formats=fmts)]


def _map_targets(table: SweepTable | None, spec: SweepSpec) -> list[tuple[str, str]]:
    targets: list[tuple[str, str]] = []
    for kind in spec.compute:
        targets.extend(get_evaluator(kind, spec).map_columns)
    columns = table.columns if table is not None else columns_of(spec)
    return [(c, k) for c, k in targets if c in columns]


def map_paths(spec: SweepSpec, directory: str | Path, *, formats: Sequence[str] | None = None) -> list[Path]:
    """The files :func:`write_maps` will write (to refuse existing ones before a long sweep)."""
    if spec.maps is None:
        raise InputError(f"sweep spec '{spec.name}': maps need a [maps] table with x and y axes")
    fmts = tuple(formats or spec.maps.formats)
    return [Path(directory) / _map_filename(spec, c, f) for c, _ in _map_targets(None, spec) for f in fmts]


def _map_filename(spec: SweepSpec, column: str, fmt: str) -> str:
    return f"{spec.name}-{column.replace('.', '_')}.{fmt}"


def render_maps(table: SweepTable, spec: SweepSpec, *, formats: Sequence[str] | None = None) -> list[MapImage]:
    """Heatmaps of margins and maps of the certified region over ``spec.maps`` (x, y), in memory.

    Over a grid, each cell shows the worst case over the other axes: the
    smallest margin (the largest violation), and "holds" only when it holds
    for every value of the other axes (grey: no valid point).  Colours are
    symmetric about 0 (red: negative margin / violation), logarithmic when the
    magnitudes span more than three decades, with the zero contour drawn.  With
    a random x or y axis the points are scattered instead.  The report can embed
    the bytes directly (SVG or PNG).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap, SymLogNorm, TwoSlopeNorm

    if spec.maps is None:
        raise InputError(f"sweep spec '{spec.name}': maps need a [maps] table with x and y axes")
    fmts = tuple(formats or spec.maps.formats)
    for f in fmts:
        if f not in ("png", "svg", "pdf"):
            raise InputError(f"map format {f!r}: must be png, svg or pdf")
    targets = _map_targets(table, spec)

    ax_by_key = {a.key: a for a in spec.axes}
    gridded = ax_by_key[spec.maps.x].is_grid and ax_by_key[spec.maps.y].is_grid
    images: list[MapImage] = []
    for col, kind in targets:
        fig, axp = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
        if gridded:
            xs, ys, z = _map_grid(table, spec, col, kind)
            if kind == "flag":
                cmap = ListedColormap(["#c0392b", "#27ae60"]).with_extremes(bad="#bbbbbb")
                im = axp.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap=cmap, vmin=0, vmax=1)
                cb = fig.colorbar(im, ax=axp, ticks=[0.25, 0.75])
                cb.ax.set_yticklabels(["no", "yes"])
            else:
                finite = z[np.isfinite(z)]
                norm: Any = None
                if finite.size:
                    # Symmetric about 0 so the colour's side says the sign (red: violated / negative margin).
                    vlim = float(np.max(np.abs(finite))) or 1.0
                    nz = np.abs(finite[finite != 0])
                    if nz.size and vlim / float(nz.min()) > 1e3:
                        norm = SymLogNorm(linthresh=float(nz.min()), vmin=-vlim, vmax=vlim, base=10)
                    else:
                        norm = TwoSlopeNorm(vmin=-vlim, vcenter=0.0, vmax=vlim)
                cmap = matplotlib.colormaps["RdYlGn_r" if kind == "excess" else "RdYlGn"].with_extremes(bad="#bbbbbb")
                im = axp.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap=cmap, norm=norm)
                fig.colorbar(im, ax=axp, label=col)
                if finite.size and finite.min() < 0 < finite.max() and min(z.shape) >= 2:
                    axp.contour(np.arange(len(xs)), np.arange(len(ys)), np.nan_to_num(z, nan=-np.inf), levels=[0.0], colors="k", linewidths=1.2)
                if z.size <= 144:
                    for (j, i), v in np.ndenumerate(z):
                        if math.isfinite(v):
                            axp.text(i, j, f"{v:.3g}", ha="center", va="center", fontsize=7)
            step_x = max(1, len(xs) // 10)
            step_y = max(1, len(ys) // 10)
            axp.set_xticks(range(0, len(xs), step_x), _ticks(xs[::step_x]), rotation=45)
            axp.set_yticks(range(0, len(ys), step_y), _ticks(ys[::step_y]))
        else:
            st = np.array([s == STATUS_OK for s in table.column("status")])
            xv = np.array([v if isinstance(v, (int, float)) else np.nan for v in table.column(spec.maps.x)], dtype=float)
            yv = np.array([v if isinstance(v, (int, float)) else np.nan for v in table.column(spec.maps.y)], dtype=float)
            zv = table.array(col)
            ok = st & np.isfinite(zv)
            if kind == "flag":
                axp.scatter(xv[ok & (zv > 0.5)], yv[ok & (zv > 0.5)], c="#27ae60", s=14, label="yes")
                axp.scatter(xv[ok & (zv <= 0.5)], yv[ok & (zv <= 0.5)], c="#c0392b", s=14, marker="x", label="no")
                axp.legend(loc="best")
            else:
                vlim = float(np.max(np.abs(zv[ok]))) if ok.any() else 1.0
                sc = axp.scatter(xv[ok], yv[ok], c=zv[ok], cmap="RdYlGn_r" if kind == "excess" else "RdYlGn",
                                 norm=TwoSlopeNorm(vmin=-(vlim or 1.0), vcenter=0.0, vmax=vlim or 1.0), s=14)
                fig.colorbar(sc, ax=axp, label=col)
            axp.scatter(xv[~ok], yv[~ok], c="#bbbbbb", s=8, label="invalid / error")
            for key, setter in ((spec.maps.x, axp.set_xscale), (spec.maps.y, axp.set_yscale)):
                a = ax_by_key[key]
                if a.kind in ("loguniform", "logspace") or (a.kind == "list" and a.values and all(
                        isinstance(v, float) and v > 0 for v in a.values) and max(a.values) / min(a.values) > 100):
                    setter("log")
        others = [a.key for a in spec.axes if a.key not in (spec.maps.x, spec.maps.y)]
        title = f"{spec.name}: {col}"
        if others and gridded:
            title += "\n(worst case over " + ", ".join(others) + ")"
        axp.set_title(title, fontsize=10)
        axp.set_xlabel(spec.maps.x)
        axp.set_ylabel(spec.maps.y)
        for f in fmts:
            buf = io.BytesIO()
            fig.savefig(buf, format=f, dpi=120, metadata={"Date": None} if f == "svg" else None)
            images.append(MapImage(col, kind, f, buf.getvalue(), _map_filename(spec, col, f)))
        plt.close(fig)
    return images
