"""Matplotlib figures and rendered mathematics of the report, as self-contained SVG.

Every figure is drawn on a :class:`matplotlib.figure.Figure` (no pyplot, no
global backend switch) and serialised to SVG with text as paths, so the report
needs no fonts and no network to display, in a browser or in the PDF.
Mathematics is rendered with matplotlib's mathtext -- never with a JavaScript
math library from a CDN.

SVG element ids are made unique per figure (prefix) because several SVG
documents are inlined into one HTML page, where ids share one namespace.

User-supplied strings (the gain-set name, file names) are never drawn into a
figure: they reach the report only through the autoescaped HTML template.
"""

from __future__ import annotations

import functools
import io
import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib
import numpy as np
from matplotlib.figure import Figure

# Paper-like colours: baseline, PPMC, PPC (Figs. 3-5 overlay these three).
COLOURS = {"baseline": "#1f77b4", "ppmc": "#d62728", "ppc": "#2ca02c"}
LABELS = {"baseline": "baseline (22)", "ppmc": "PPMC-QP (21)", "ppc": "PPC (31)"}

_RC = {
    "svg.fonttype": "path",
    "svg.hashsalt": "ppmc-verify",
    "mathtext.fontset": "cm",
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.1,
}

_counter = itertools.count()
_ID_RE = re.compile(r'\bid="([^"]+)"')


def _uniquify(svg: str, prefix: str) -> str:
    """Prefix every id of an SVG document and every reference to it."""
    ids = set(_ID_RE.findall(svg))
    if not ids:
        return svg
    # One pass over '#id' references (url(#id) and xlink:href="#id") and id="..." definitions.
    pattern = re.compile(r'(id="|#)(' + "|".join(re.escape(i) for i in sorted(ids, key=len, reverse=True)) + r')(?=["\)])')
    return pattern.sub(lambda m: f"{m.group(1)}{prefix}{m.group(2)}", svg)


def _strip_prolog(svg: str) -> str:
    # Inline SVG in HTML must not carry the XML declaration or DOCTYPE; drop metadata too.
    start = svg.index("<svg")
    body = svg[start:]
    return re.sub(r"<metadata>.*?</metadata>\s*", "", body, flags=re.S)


def figure_to_svg(fig: Figure, *, tight: bool = False) -> str:
    """Serialise ``fig`` to an inline-ready SVG string with unique ids."""
    buf = io.StringIO()
    with matplotlib.rc_context(_RC):
        fig.savefig(
            buf,
            format="svg",
            bbox_inches="tight" if tight else None,
            pad_inches=0.03,
            transparent=True,
            metadata={"Date": None, "Creator": None},
        )
    svg = _strip_prolog(buf.getvalue())
    return _uniquify(svg, f"f{next(_counter)}-")


def figure_to_png_b64(fig: Figure, dpi: int = 130) -> str:
    """The same figure as a base64 PNG (used by the PDF, where WeasyPrint draws large SVGs slowly)."""
    import base64

    buf = io.BytesIO()
    with matplotlib.rc_context(_RC):
        fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return base64.b64encode(buf.getvalue()).decode("ascii")


def figure_outputs(fig: Figure) -> tuple[str, str]:
    """(inline SVG for the HTML, base64 PNG for the PDF) of one figure."""
    return figure_to_svg(fig), figure_to_png_b64(fig)


def new_figure(width: float = 7.0, height: float = 3.0) -> Figure:
    """A figure with the report's style [inches]."""
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(width, height), layout="constrained")
    return fig


@functools.lru_cache(maxsize=2048)
def _math_svg_cached(tex: str, fontsize: float) -> str:
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(0.01, 0.01))
        fig.text(0, 0, f"${tex}$", fontsize=fontsize)
        buf = io.StringIO()
        fig.savefig(buf, format="svg", bbox_inches="tight", pad_inches=0.02, transparent=True, metadata={"Date": None, "Creator": None})
    return _strip_prolog(buf.getvalue())


def math_svg(tex: str, fontsize: float = 11.0) -> str:
    """Render a mathtext string (without the surrounding ``$``) to inline SVG.

    Raises
    ------
    ValueError
        If mathtext cannot parse ``tex`` (mathtext is a subset of LaTeX: no
        environments such as ``bmatrix``; matrices are laid out by the template).
    """
    return _uniquify(_math_svg_cached(tex, float(fontsize)), f"m{next(_counter)}-")


def _math_extent(tex: str, fontsize: float) -> tuple[float, float, float]:
    """(width, height, depth) [pt] of a mathtext string, without drawing it."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    with matplotlib.rc_context(_RC):
        parsed = MathTextParser("path").parse(f"${tex}$", dpi=72, prop=FontProperties(size=fontsize))
    return float(parsed.width), float(parsed.height), float(parsed.depth)


@functools.lru_cache(maxsize=512)
def _matrix_svg_cached(name_tex: str, cells: tuple[tuple[str, ...], ...], fontsize: float) -> str:
    pad_x, pad_y, gap = 8.0, 4.0, 4.0
    ext = [[_math_extent(c, fontsize) for c in row] for row in cells]
    ncol = max(len(r) for r in cells)
    col_w = [max(ext[r][c][0] for r in range(len(cells)) if c < len(cells[r])) for c in range(ncol)]
    row_h = [max(e[1] - e[2] for e in row) for row in ext]
    row_d = [max(e[2] for e in row) for row in ext]
    nw, nh, nd = _math_extent(name_tex + " =", fontsize)
    body_w = sum(col_w) + pad_x * (ncol + 1)
    body_h = sum(h + d for h, d in zip(row_h, row_d)) + pad_y * (len(cells) + 1)
    width = nw + gap + body_w + 4
    height = max(body_h, nh) + 4
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(width / 72.0, height / 72.0))
        fig.patch.set_alpha(0.0)
        x0 = nw + gap + 2
        y_mid = height / 2.0
        fig.text(2 / width, (y_mid - (nh - nd) / 2.0) / height, f"${name_tex} =$", fontsize=fontsize)
        y = (height + body_h) / 2.0 - pad_y
        for r, row in enumerate(cells):
            y -= row_h[r]
            x = x0 + pad_x
            for c, cell in enumerate(row):
                w = ext[r][c][0]
                fig.text((x + (col_w[c] - w) / 2.0) / width, y / height, f"${cell}$", fontsize=fontsize)
                x += col_w[c] + pad_x
            y -= row_d[r] + pad_y
        top, bot = (height + body_h) / 2.0, (height - body_h) / 2.0
        from matplotlib.lines import Line2D

        for xb, sgn in ((x0, 1), (x0 + body_w, -1)):  # square brackets
            xs = [xb + sgn * 3, xb, xb, xb + sgn * 3]
            ys = [top, top, bot, bot]
            fig.add_artist(Line2D([v / width for v in xs], [v / height for v in ys], color="black", lw=0.8))
        buf = io.StringIO()
        fig.savefig(buf, format="svg", transparent=True, metadata={"Date": None, "Creator": None})
    return _strip_prolog(buf.getvalue())


def matrix_svg(name_tex: str, cells: Sequence[Sequence[str]], fontsize: float = 10.5) -> str:
    """A displayed matrix equation ``name = [cells]`` as one SVG (cells are mathtext strings)."""
    key = tuple(tuple(r) for r in cells)
    return _uniquify(_matrix_svg_cached(name_tex, key, float(fontsize)), f"x{next(_counter)}-")


# --------------------------------------------------------------------------- conditions over t


@dataclass(frozen=True, kw_only=True)
class ConditionCurves:
    """Sampled curves of one condition for plotting only (decisions are exact elsewhere)."""

    label: str
    t: np.ndarray
    lhs: np.ndarray
    rhs: np.ndarray
    lhs_label: str
    rhs_label: str
    worst_t: float | None = None


def _time_grid(rates: Sequence[float], t_end: float | None = None) -> np.ndarray:
    # Log-spaced: the observer transient exp(-L t) lives in milliseconds, p_i(t) in seconds.
    pos = [r for r in rates if r > 0]
    fast = max(pos) if pos else 1.0
    slow = min(pos) if pos else 1.0
    t0 = 1e-2 / fast
    t1 = t_end if t_end is not None else 10.0 / slow
    return np.concatenate([[0.0], np.geomspace(t0, t1, 600)])


def conditions_figure(panels: Sequence[Sequence[ConditionCurves]]) -> tuple[str, str]:
    """Both sides of each condition against t on a log time axis (t = 0 drawn at the left edge).

    ``panels``: one list of curves per panel (e.g. (17) for i = 1 and 2 together).
    """
    n = len(panels)
    fig = new_figure(7.0, 2.3 * n)
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    colours = ("#d62728", "#ff7f0e")
    for ax, group in zip(axes, panels):
        vals_all = []
        rhs_seen: set[str] = set()
        for k, c in enumerate(group):
            tt = np.where(c.t == 0.0, c.t[1] / 2 if len(c.t) > 1 else 1e-6, c.t)
            ax.plot(tt, c.lhs, color=colours[k % 2], label=c.lhs_label)
            if c.rhs_label not in rhs_seen:
                ax.plot(tt, c.rhs, color="#1f77b4", ls="--", label=c.rhs_label)
                rhs_seen.add(c.rhs_label)
            bad = c.lhs < c.rhs
            if bad.any():
                ax.fill_between(tt, c.lhs, c.rhs, where=bad, color=colours[k % 2], alpha=0.2, lw=0,
                                label=f"violated ({c.lhs_label})")
            if c.worst_t is not None and np.isfinite(c.worst_t):
                wt = c.worst_t if c.worst_t > 0 else tt[0]
                ax.axvline(wt, color=colours[k % 2], lw=0.8, ls=":", label=f"worst t = {c.worst_t:.4g} s")
            vals_all.append(np.concatenate([c.lhs, c.rhs]))
        ax.set_xscale("log")
        vals = np.concatenate(vals_all)
        if np.all(vals > 0) and vals.max() / max(vals.min(), 1e-300) > 50:
            ax.set_yscale("log")
        elif vals.min() < 0 < vals.max():
            nz = np.abs(vals[vals != 0])
            if nz.size and nz.max() / nz.min() > 1e3:
                ax.set_yscale("symlog", linthresh=max(nz.max() * 1e-4, 1e-9))
        ax.minorticks_off()
        ax.set_title(group[0].label, loc="left")
        ax.legend(loc="best", frameon=False, fontsize=7)
    axes[-1].set_xlabel("t [s] (log scale; t = 0 at the left edge)")
    return figure_outputs(fig)


# --------------------------------------------------------------------------- phase plane (Fig. 6)


@dataclass(frozen=True, kw_only=True)
class PhasePlaneData:
    """What Fig. 6 shows, with constant performance functions (t -> inf) [rad, rad/s]."""

    E1: np.ndarray
    E2: np.ndarray
    sigma1: float
    sigma2: float
    p1: float
    p2: float
    x1_range: tuple[float, float]
    x2_range: tuple[float, float]
    trajectories: tuple[np.ndarray, ...] = ()
    level_grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    level_values: tuple[float, ...] = ()
    level_label: str = ""
    ultimate_bound: float | None = None
    bound_level: float | None = None
    """The certificate's ultimate-bound level c*: the set {V <= c*} is drawn highlighted."""


def phase_plane_figure(d: PhasePlaneData) -> tuple[str, str]:
    """Regions Omega_0..2 of (25), switching surfaces E_i^T x + sigma_i = 0, envelope, V level sets."""
    fig = new_figure(6.4, 4.6)
    ax = fig.subplots()
    x1 = np.linspace(*d.x1_range, 400)
    x2 = np.linspace(*d.x2_range, 400)
    X1, X2 = np.meshgrid(x1, x2)
    s1 = d.E1[0] * X1 + d.E1[1] * X2 + d.sigma1
    s2 = d.E2[0] * X1 + d.E2[1] * X2 + d.sigma2
    region = np.where((s1 >= 0) & (s2 >= 0), 0, np.where(s1 < 0, 1, 2)).astype(float)
    region[(s1 < 0) & (s2 < 0)] = 3  # QP infeasible (only possible where sigma1 + sigma2 < 0)
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(["#f4f4f4", "#fde0dd", "#deebf7", "#444444"])
    # Filled contours of the region index: a few polygons in the SVG (a pcolormesh would be 10^5 cells).
    ax.contourf(X1, X2, region, levels=[-0.5, 0.5, 1.5, 2.5, 3.5], cmap=cmap, vmin=-0.5, vmax=3.5)
    ax.contour(X1, X2, s1, levels=[0.0], colors=["#d62728"], linewidths=1.3)
    ax.contour(X1, X2, s2, levels=[0.0], colors=["#1f77b4"], linewidths=1.3)
    ax.axvline(-d.p1, color="#555555", ls="--", lw=0.9)
    ax.axvline(d.p2, color="#555555", ls="--", lw=0.9)
    if d.level_grid is not None and d.level_values:
        GX, GY, GV = d.level_grid
        cs = ax.contour(GX, GY, GV, levels=sorted(d.level_values), colors=["#6a3d9a"], linewidths=0.8, linestyles="-")
        ax.clabel(cs, fontsize=6, fmt="%.3g")
    if d.level_grid is not None and d.bound_level is not None and d.bound_level > 0:
        GX, GY, GV = d.level_grid
        if np.nanmin(GV) < d.bound_level < np.nanmax(GV):
            ax.contourf(GX, GY, GV, levels=[0.0, d.bound_level], colors=["#ffd92f"], alpha=0.8)
            ax.contour(GX, GY, GV, levels=[d.bound_level], colors=["#b8860b"], linewidths=1.0)
    for k, tr in enumerate(d.trajectories):
        ax.plot(tr[:, 0], tr[:, 1], color="k", lw=0.8)
        ax.plot(tr[0, 0], tr[0, 1], "o", color="k", ms=2.5)
    ax.set_xlim(*d.x1_range)
    ax.set_ylim(*d.x2_range)
    ax.set_xlabel(r"$x_1 = e$ [rad]")
    ax.set_ylabel(r"$x_2 = \dot e$ [rad/s]")
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Patch(color="#f4f4f4", label=r"$\Omega_0$ (baseline)"),
        Patch(color="#fde0dd", label=r"$\Omega_1$ (C1 active)"),
        Patch(color="#deebf7", label=r"$\Omega_2$ (C2 active)"),
        Line2D([], [], color="#d62728", label=r"$E_1^T x + \sigma_1 = 0$"),
        Line2D([], [], color="#1f77b4", label=r"$E_2^T x + \sigma_2 = 0$"),
        Line2D([], [], color="#555555", ls="--", label=r"$x_1 = -p_1,\ x_1 = p_2$"),
    ]
    if d.level_values:
        handles.append(Line2D([], [], color="#6a3d9a", lw=0.8, label=d.level_label or "level sets of V"))
    if d.bound_level is not None and d.level_grid is not None:
        handles.append(Patch(color="#ffd92f", label=r"ultimate-bound set $V \leq c^*$"))
    if d.trajectories:
        handles.append(Line2D([], [], color="k", lw=0.8, label="trajectories of (26), $e_d = 0$"))
    if np.any(region == 3):
        handles.append(Patch(color="#444444", label="QP (21) infeasible"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=7, frameon=False)
    ax.grid(False)
    return figure_outputs(fig)


# --------------------------------------------------------------------------- cases (Figs. 3-5)


@dataclass(frozen=True, kw_only=True)
class Trace:
    """One run's traces for plotting [s, rad, rad/s, A]."""

    controller: str
    t: np.ndarray
    e: np.ndarray
    omega: np.ndarray
    u_cmd: np.ndarray
    p1: np.ndarray | None = None
    p2: np.ndarray | None = None
    omega_ref: np.ndarray | None = None


def _decimate(t: np.ndarray, y: np.ndarray, n: int = 700) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation: keeps the envelope of a dense trace while bounding the SVG size."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(t) <= 2 * n:
        return t, y
    edges = np.linspace(0, len(t), n + 1).astype(int)
    tt, yy = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        seg = y[a:b]
        if seg.size == 0:
            continue
        finite = np.isfinite(seg)
        if not finite.any():
            tt += [t[a]]
            yy += [np.nan]
            continue
        i0 = a + int(np.nanargmin(np.where(finite, seg, np.nan)))
        i1 = a + int(np.nanargmax(np.where(finite, seg, np.nan)))
        for i in sorted({i0, i1}):
            tt.append(t[i])
            yy.append(y[i])
    return np.array(tt), np.array(yy)


def case_figure(traces: Sequence[Trace], *, i_max: float | None = None, load_switch: float | None = None) -> tuple[str, str]:
    """Like Figs. 3-5: (a) tracking error inside +-p, (b) velocity, (c) current reference."""
    fig = new_figure(7.0, 6.4)
    ax_e, ax_w, ax_i = fig.subplots(3, 1, sharex=True)
    env_done = False
    for tr in traces:
        col = COLOURS.get(tr.controller, None)
        lab = LABELS.get(tr.controller, tr.controller)
        ax_e.plot(*_decimate(tr.t, tr.e), color=col, label=lab)
        ax_w.plot(*_decimate(tr.t, tr.omega), color=col, label=lab)
        ax_i.plot(*_decimate(tr.t, tr.u_cmd), color=col, label=lab)
        if not env_done and tr.p1 is not None and tr.p2 is not None:
            ax_e.plot(*_decimate(tr.t, -tr.p1), color="k", ls="--", lw=0.9, label=r"$-p_1(t),\ p_2(t)$")
            ax_e.plot(*_decimate(tr.t, tr.p2), color="k", ls="--", lw=0.9)
            if tr.omega_ref is not None:
                ax_w.plot(*_decimate(tr.t, tr.omega_ref), color="k", ls=":", lw=0.9, label=r"$\dot\theta_d$")
            env_done = True
    # The envelope matters near zero; the transient may be far larger (Case II starts outside).
    if env_done:
        tr = traces[0]
        p_inf = float(min(np.min(tr.p1), np.min(tr.p2)))
        emax = max(float(np.nanmax(np.abs(t.e))) if np.isfinite(t.e).any() else 0.0 for t in traces)
        if emax > 50 * p_inf:
            ax_e.set_yscale("symlog", linthresh=p_inf)
    if i_max is not None:
        for s in (-1, 1):
            ax_i.axhline(s * i_max, color="grey", ls=":", lw=0.8)
    if load_switch is not None:
        for ax in (ax_e, ax_w, ax_i):
            ax.axvline(load_switch, color="grey", ls="-.", lw=0.8)
    ax_e.set_ylabel("e [rad]")
    ax_w.set_ylabel(r"$\omega$ [rad/s]")
    ax_i.set_ylabel(r"$i_q^*$ [A]")
    ax_i.set_xlabel("t [s]")
    ax_e.set_title("(a) tracking error and envelope", loc="left")
    ax_w.set_title("(b) angular velocity", loc="left")
    ax_i.set_title("(c) q-axis current reference", loc="left")
    fig.legend(*ax_e.get_legend_handles_labels(), loc="outside upper center", ncol=4, frameon=False)
    return figure_outputs(fig)


__all__ = [
    "COLOURS",
    "ConditionCurves",
    "PhasePlaneData",
    "Trace",
    "case_figure",
    "conditions_figure",
    "figure_outputs",
    "figure_to_png_b64",
    "figure_to_svg",
    "matrix_svg",
    "math_svg",
    "new_figure",
    "phase_plane_figure",
]
