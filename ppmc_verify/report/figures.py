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
import re
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from .figcache import counter as _counter, fresh_ids, on_disk, uniquify as _uniquify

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


MAX_MATH_WIDTH_PT = 400.0
"""Widest displayed equation [pt]: an A4 page's text column less the label column (about 150 mm)."""


def _display_style(tex: str) -> str:
    # mathtext sets \frac in text style (small numerators); a displayed equation wants \dfrac
    return re.sub(r"\\frac(?![a-zA-Z])", r"\\dfrac", tex)


def split_top_level(tex: str) -> list[str]:
    """Split a LaTeX expression before each binary ``+``/``-`` outside any bracket.

    Brackets: ``{}``, ``()``, ``[]`` and ``\\left``/``\\right``; every part but the first
    starts with its operator, so ``"".join(parts) == tex``.
    """
    parts, depth, start, i = [], 0, 0, 0
    while i < len(tex):
        if tex.startswith("\\left", i) and not tex[i + 5: i + 6].isalpha():
            depth += 1
            i += 6
            continue
        if tex.startswith("\\right", i) and not tex[i + 6: i + 7].isalpha():
            depth -= 1
            i += 7
            continue
        ch = tex[i]
        if ch == "\\":
            i += 2  # an escaped character or the start of a command: never an operator
            continue
        if ch in "{([":
            depth += 1
        elif ch in "})]":
            depth -= 1
        elif ch in "+-" and depth == 0 and tex[i - 1: i] == " " and tex[i + 1: i + 2] == " " and tex[:i].strip() \
                and not tex[:i].rstrip().endswith(("=", "+", "-")):
            parts.append(tex[start:i])
            start = i
        i += 1
    parts.append(tex[start:])
    return parts


def wrap_math(tex: str, fontsize: float, max_width: float = MAX_MATH_WIDTH_PT) -> list[str]:
    """Lines of a displayed equation no wider than ``max_width`` [pt] where it can be broken.

    Broken before a top-level ``+``/``-`` (:func:`split_top_level`); continuation lines
    are drawn indented under the right-hand side.  A single term wider than the page
    stays whole (the page's CSS then scales the equation down).
    """
    parts = split_top_level(tex)
    if len(parts) == 1:
        return [tex]
    # pack by the parts' own widths (one parse each), then measure each line as drawn
    widths = [_math_extent(p.strip(), fontsize)[0] for p in parts]
    if sum(widths) <= 0.9 * max_width:
        return [tex]
    groups: list[list[int]] = [[0]]
    used = widths[0]
    for k in range(1, len(parts)):
        if used + widths[k] <= 0.97 * max_width:
            groups[-1].append(k)
            used += widths[k]
        else:
            groups.append([k])
            used = widths[k]
    lines: list[str] = []
    queue = list(groups)
    while queue:
        g = queue.pop(0)
        line = "".join(parts[k] for k in g).strip()
        if len(g) > 1 and _math_extent(line, fontsize)[0] > max_width:  # the estimate was short
            queue[:0] = [g[:-1], g[-1:] + (queue.pop(0) if queue else [])]
            continue
        lines.append(line)
    return lines


@functools.lru_cache(maxsize=2048)
@on_disk("math_svg", 0, fresh_ids)
def _math_svg_cached(tex: str, fontsize: float, max_width: float) -> str:
    tex = _display_style(tex)
    lines = wrap_math(tex, fontsize, max_width)
    if len(lines) == 1:
        with matplotlib.rc_context(_RC):
            fig = Figure(figsize=(0.01, 0.01))
            fig.text(0, 0, f"${tex}$", fontsize=fontsize)
            buf = io.StringIO()
            fig.savefig(buf, format="svg", bbox_inches="tight", pad_inches=0.02, transparent=True,
                        metadata={"Date": None, "Creator": None})
        return _strip_prolog(buf.getvalue())
    # several lines: continuation lines indented by the width of "lhs =" (or 2 em without one)
    lhs = lines[0].split("=", 1)[0] + "=" if "=" in lines[0] else ""
    indent = (_math_extent(lhs, fontsize)[0] + 0.3 * fontsize) if lhs else 2 * fontsize
    ext = [_math_extent(x, fontsize) for x in lines]
    gap = 0.6 * fontsize
    width = max(e[0] + (indent if k else 0.0) for k, e in enumerate(ext)) + 4
    height = sum(e[1] for e in ext) + gap * (len(lines) - 1) + 4
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(width / 72.0, height / 72.0))
        fig.patch.set_alpha(0.0)
        y = height - 2
        for k, (line, e) in enumerate(zip(lines, ext)):
            y -= e[1] - e[2]  # down to the baseline
            fig.text(((indent if k else 0.0) + 2) / width, y / height, f"${line}$", fontsize=fontsize)
            y -= e[2] + gap
        buf = io.StringIO()
        fig.savefig(buf, format="svg", transparent=True, metadata={"Date": None, "Creator": None})
    return _strip_prolog(buf.getvalue())


def math_svg(tex: str, fontsize: float = 11.0, max_width: float = MAX_MATH_WIDTH_PT) -> str:
    """Render a mathtext string (without the surrounding ``$``) to inline SVG.

    Displayed style (``\\frac`` as ``\\dfrac``); wider than ``max_width`` [pt], the
    equation is broken into lines (:func:`wrap_math`).

    Raises
    ------
    ValueError
        If mathtext cannot parse ``tex`` (mathtext is a subset of LaTeX: no
        environments such as ``bmatrix``; matrices are laid out by the template).
    """
    return _uniquify(_math_svg_cached(tex, float(fontsize), float(max_width)), f"m{next(_counter)}-")


@functools.lru_cache(maxsize=4096)
def _math_extent(tex: str, fontsize: float) -> tuple[float, float, float]:
    """(width, height, depth) [pt] of a mathtext string, without drawing it."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    with matplotlib.rc_context(_RC):
        parsed = MathTextParser("path").parse(f"${tex}$", dpi=72, prop=FontProperties(size=fontsize))
    return float(parsed.width), float(parsed.height), float(parsed.depth)


@functools.lru_cache(maxsize=512)
@on_disk("matrix_svg", 0, fresh_ids)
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
    unit: str = r"rad/s$^2$"
    """Unit of both sides (every condition of Theorems 1-2 is an acceleration: sigma_i, (28))."""


def _time_grid(rates: Sequence[float], t_end: float | None = None) -> np.ndarray:
    # Log-spaced: the observer transient exp(-L t) lives in milliseconds, p_i(t) in seconds.
    pos = [r for r in rates if r > 0]
    fast = max(pos) if pos else 1.0
    slow = min(pos) if pos else 1.0
    t0 = 1e-2 / fast
    t1 = t_end if t_end is not None else 10.0 / slow
    return np.concatenate([[0.0], np.geomspace(t0, t1, 600)])


@on_disk("conditions", 2, fresh_ids)
def conditions_figure(panels: Sequence[Sequence[ConditionCurves]]) -> tuple[str, str]:
    """(SVG, PNG) of :func:`draw_conditions`."""
    return figure_outputs(draw_conditions(panels))


def draw_conditions(panels: Sequence[Sequence[ConditionCurves]]) -> Figure:
    """Both sides of each condition against t on a log time axis (t = 0 drawn at the left edge).

    ``panels``: one list of curves per panel (e.g. (17) for i = 1 and 2 together).  The
    legend of each panel sits beside it, never over the shaded violation.
    """
    n = len(panels)
    fig = new_figure(7.0, 2.3 * n)
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    colours = ("#d62728", "#ff7f0e")
    for ax, group in zip(axes, panels):
        vals_all = []
        rhs_seen: set[str] = set()
        worst_seen: set[str] = set()  # one legend entry per worst t (i = 1 and 2 often share t = 0)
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
                lab = f"worst t = {c.worst_t:.4g} s"
                ax.axvline(wt, color=colours[k % 2], lw=0.8, ls=":", label=None if lab in worst_seen else lab)
                worst_seen.add(lab)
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
        ax.set_ylabel(f"[{group[0].unit}]")
        # beside the plot, never over the shaded violation
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=7, borderaxespad=0.0)
    axes[-1].set_xlabel("t [s] (log scale; t = 0 at the left edge)")
    return fig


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


@on_disk("phase plane", 2, fresh_ids)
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


# Line styles as well as colours (a trace hidden under another, a grey-scale print):
# the baseline wide and light underneath, PPMC dashed on top, PPC dash-dotted.
STYLES = {
    "baseline": {"ls": "-", "lw": 2.2, "alpha": 0.55, "zorder": 2},
    "ppmc": {"ls": "--", "lw": 1.2, "alpha": 1.0, "zorder": 4},
    "ppc": {"ls": "-.", "lw": 1.0, "alpha": 0.9, "zorder": 3},
}


@dataclass(frozen=True, kw_only=True)
class Trace:
    """One run's traces for plotting [s, rad, rad/s, A].

    ``u_cmd`` is the controller's unsaturated command i_q*, ``u_applied`` the current
    after the saturation |i_q| <= i_max (None: not available, the panel says so).
    """

    controller: str
    t: np.ndarray
    e: np.ndarray
    omega: np.ndarray
    u_cmd: np.ndarray
    p1: np.ndarray | None = None
    p2: np.ndarray | None = None
    omega_ref: np.ndarray | None = None
    u_applied: np.ndarray | None = None


def _decimate(t: np.ndarray, y: np.ndarray, n: int = 700) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation: keeps the envelope of a dense trace while bounding the SVG size.

    The samples are cut into ``n`` bins; each bin keeps its smallest and largest finite
    sample in time order; a bin with none keeps one NaN (a gap in the line).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(t) <= 2 * n:
        return t, y
    k = -(-len(t) // n)  # samples per bin (the last bin padded)
    n = -(-len(t) // k)  # bins that hold samples
    pad = n * k - len(t)
    Y = np.concatenate([y, np.full(pad, np.nan)]).reshape(n, k)
    finite = np.isfinite(Y)
    i0 = np.argmin(np.where(finite, Y, np.inf), axis=1)
    i1 = np.argmax(np.where(finite, Y, -np.inf), axis=1)
    lo, hi = np.minimum(i0, i1), np.maximum(i0, i1)
    base = np.arange(n) * k
    idx = np.stack([base + lo, base + hi], axis=1)
    keep = np.stack([np.ones(n, bool), hi != lo], axis=1)  # one point where min and max coincide
    idx = np.minimum(idx[keep], len(t) - 1)
    yy = y[idx].copy()
    has = np.repeat(finite.any(axis=1), keep.sum(axis=1))
    yy[~has] = np.nan
    return t[idx], yy


def _window(t: np.ndarray, y: np.ndarray, t0: float, t1: float, n: int = 500) -> tuple[np.ndarray, np.ndarray]:
    """The samples in [t0, t1], decimated (a zoom keeps its own resolution)."""
    m = (t >= t0) & (t <= t1)
    return _decimate(t[m], y[m], n)


@dataclass(frozen=True, kw_only=True)
class CaseWindows:
    """The time windows and y-ranges of the zoomed panels of :func:`draw_case` [s, rad]."""

    t_end: float
    transient: tuple[float, float]
    steady: tuple[float, float]
    steady_ylim: float
    """Half-height of the steady-state panel: the error's own range (1.25 max |e|) when the envelope lies beyond it,
    else about 2 p_inf, more when the error is larger (at most 5 p_inf)."""
    steady_clipped: bool
    switch: tuple[float, float] | None
    switch_ylim: float | None
    p_inf: float
    steady_e_max: float = 0.0
    """max |e| over the steady state (every controller)."""
    steady_envelope: float = 0.0
    """The envelope's nearest distance from 0 over the steady state, min over t of min(p1, p2)."""

    @property
    def steady_off_scale(self) -> bool:
        """The steady-state panel is on the error's own scale and the envelope lies beyond it (its distance is stated)."""
        return 0.0 < self.steady_e_max and 1.25 * self.steady_e_max < self.steady_envelope


def case_windows(traces: Sequence[Trace], load_switch: float | None = None) -> CaseWindows:
    """Where the transient ends, the steady state, and the window around a load switch.

    The transient lasts until the envelope p(t) = p0 exp(-a t) + p_inf of (7) is down to
    1.5 p_inf, and at least until every error stays within 2 p_inf; the steady state is
    the rest of the run, up to a load switch.
    """
    tr = traces[0]
    t = np.asarray(tr.t, dtype=float)
    t_end = float(t[-1])
    if tr.p1 is not None and tr.p2 is not None:
        p1, p2 = np.asarray(tr.p1, float), np.asarray(tr.p2, float)
        p_inf = float(max(p1[-1], p2[-1]))
        # the envelope has come down to 1.5 p_inf: from there the +-2 p_inf panel contains it
        decayed = np.maximum(p1, p2) <= 1.5 * p_inf
        t_env = float(t[np.argmax(decayed)]) if decayed.any() else 0.5 * t_end
    else:
        p_inf = float(np.nanmax(np.abs(tr.e[len(tr.e) // 2:]))) or 1.0
        t_env = 0.0
    t_in = 0.0
    for x in traces:
        outside = ~(np.abs(np.asarray(x.e, float)) <= 2 * p_inf)  # NaN (not reached) counts as outside
        if outside.any():
            last = int(np.flatnonzero(outside)[-1])
            t_in = max(t_in, float(x.t[min(last + 1, len(x.t) - 1)]))
    t_tr = min(max(t_env, t_in, 1e-3 * t_end), 0.5 * t_end)
    ss_end = load_switch if load_switch is not None and t_tr < load_switch < t_end else t_end
    steady = (t_tr, ss_end)
    e_ss = 0.0
    for x in traces:
        m = (x.t >= steady[0]) & (x.t <= steady[1])
        seg = np.abs(np.asarray(x.e, float)[m])
        if seg.size and np.isfinite(seg).any():
            e_ss = max(e_ss, float(np.nanmax(seg)))
    env_ss = 0.0
    if tr.p1 is not None and tr.p2 is not None:
        m = (t >= steady[0]) & (t <= steady[1])
        if m.any():
            env_ss = float(np.nanmin(np.minimum(np.asarray(tr.p1, float)[m], np.asarray(tr.p2, float)[m])))
    want = max(2.0 * p_inf, 1.15 * e_ss)
    ylim = min(want, 5.0 * p_inf)
    if 0.0 < e_ss and 1.25 * e_ss < env_ss:  # a thin wiggle at the envelope's scale: show the data's own
        ylim = want = 1.25 * e_ss
    switch = switch_ylim = None
    if load_switch is not None and 0 < load_switch < t_end:
        span = min(0.1 * t_end, max(0.05 * t_end, 10 * (t[1] - t[0]) if len(t) > 1 else 0.1))
        switch = (max(0.0, load_switch - 0.5 * span), min(t_end, load_switch + 1.5 * span))
        e_sw = 0.0
        for x in traces:
            m = (x.t >= switch[0]) & (x.t <= switch[1])
            seg = np.abs(np.asarray(x.e, float)[m])
            if seg.size and np.isfinite(seg).any():
                e_sw = max(e_sw, float(np.nanmax(seg)))
        switch_ylim = max(1.2 * p_inf, 1.15 * e_sw)
    return CaseWindows(t_end=t_end, transient=(0.0, t_tr), steady=steady, steady_ylim=ylim,
                       steady_clipped=want > ylim, switch=switch, switch_ylim=switch_ylim, p_inf=p_inf,
                       steady_e_max=e_ss, steady_envelope=env_ss)


def _plot_controllers(ax, traces: Sequence[Trace], attr: str, window: tuple[float, float] | None = None) -> None:
    for tr in traces:
        y = getattr(tr, attr)
        if y is None:
            continue
        t = np.asarray(tr.t, float)
        xs, ys = _decimate(t, np.asarray(y, float)) if window is None else _window(t, np.asarray(y, float), *window)
        ax.plot(xs, ys, color=COLOURS.get(tr.controller), label=LABELS.get(tr.controller, tr.controller),
                **STYLES.get(tr.controller, {}))


def _plot_envelope(ax, tr: Trace, window: tuple[float, float] | None = None, label: bool = True) -> None:
    if tr.p1 is None or tr.p2 is None:
        return
    t = np.asarray(tr.t, float)
    for k, y in enumerate((-np.asarray(tr.p1, float), np.asarray(tr.p2, float))):
        xs, ys = _decimate(t, y) if window is None else _window(t, y, *window)
        ax.plot(xs, ys, color="k", ls=(0, (4, 2)), lw=0.9, zorder=5,
                label=r"envelope $-p_1(t),\ p_2(t)$" if (label and k == 0) else None)


CASE_PANELS = ("error-full", "transient", "steady-state", "switch", "velocity", "current-applied-transient",
               "current-applied", "current-command-transient", "current-command")
"""The panels of :func:`draw_case` in reading order (the switch panel only in a case with a load switch)."""


def case_panel_letters(with_switch: bool) -> dict[str, str]:
    """Panel label -> its letter: a, b, c, ... in :data:`CASE_PANELS` order, with no gap and no letter twice."""
    panels = [p for p in CASE_PANELS if with_switch or p != "switch"]
    out = {p: chr(ord("a") + k) for k, p in enumerate(panels)}
    out.setdefault("switch", "")
    return out


def draw_case(traces: Sequence[Trace], *, i_max: float | None = None, load_switch: float | None = None) -> Figure:
    """Figs. 3-5 and more: the full run and zoomed panels of one case (axes labelled for tests).

    Panels (axes labels in parentheses), lettered in reading order with no gap (:func:`case_panel_letters`):
    (a) error over the whole run ("error-full", symlog when the transient dwarfs the envelope);
    (b) the transient ("transient"); (c) the steady state ("steady-state") on the error's own
    scale, the envelope's distance stated in its title when it lies beyond (else at about
    +-2 p_inf with the envelope); in a case with a load switch (d) the switch ("switch"); then
    the angular velocity ("velocity"), the applied current after saturation over its transient
    and the whole run ("current-applied-transient", "current-applied") and the unsaturated
    command i_q* likewise ("current-command-transient", "current-command").  8.0 in high at
    7.0 in wide: with its heading and caption it fits one printed A4 page.
    """
    w = case_windows(traces, load_switch)
    L = case_panel_letters(w.switch is not None)
    fig = new_figure(7.0, 8.0)
    gs = fig.add_gridspec(5, 6, height_ratios=[1.0, 1.0, 0.9, 0.9, 0.9])
    ax_full = fig.add_subplot(gs[0, :], label="error-full")
    if w.switch is not None:
        zooms = [fig.add_subplot(gs[1, 0:2], label="transient"), fig.add_subplot(gs[1, 2:4], label="steady-state"),
                 fig.add_subplot(gs[1, 4:6], label="switch")]
    else:
        zooms = [fig.add_subplot(gs[1, 0:3], label="transient"), fig.add_subplot(gs[1, 3:6], label="steady-state")]
    ax_w = fig.add_subplot(gs[2, :], label="velocity", sharex=ax_full)
    # the currents twice: over the transient (where Case II saturates) and over the whole run
    ax_ia0 = fig.add_subplot(gs[3, 0:2], label="current-applied-transient")
    ax_ia = fig.add_subplot(gs[3, 2:6], label="current-applied", sharex=ax_full)
    ax_ic0 = fig.add_subplot(gs[4, 0:2], label="current-command-transient", sharex=ax_ia0)
    ax_ic = fig.add_subplot(gs[4, 2:6], label="current-command", sharex=ax_full)
    ref = traces[0]

    _plot_controllers(ax_full, traces, "e")
    _plot_envelope(ax_full, ref)
    emax = max((float(np.nanmax(np.abs(x.e))) if np.isfinite(x.e).any() else 0.0) for x in traces)
    if emax > 50 * w.p_inf:
        ax_full.set_yscale("symlog", linthresh=w.p_inf)
        ax_full.set_title(f"({L['error-full']}) " + r"tracking error $e$, whole run (symmetric log scale: linear within "
                          r"$\pm p_\infty$)", loc="left")
    else:
        ax_full.set_title(f"({L['error-full']}) " + r"tracking error $e$, whole run", loc="left")
    ax_full.set_ylabel("e [rad]")

    steady_title = f"({L['steady-state']}) steady state, {w.steady[0]:.2g}–{w.steady[1]:.3g} s"
    if w.steady_off_scale:  # the panel is on the error's scale: say how far the envelope is
        steady_title += f"\nenvelope at ±{w.steady_envelope:.2g} rad = {w.steady_envelope / w.steady_e_max:.0f}× max|e|"
    titles = {"transient": f"({L['transient']}) transient, 0–{w.transient[1]:.2g} s",
              "steady-state": steady_title,
              "switch": f"({L['switch']}) load switch, {load_switch:.3g} s" if load_switch is not None else ""}
    for ax in zooms:
        win = {"transient": w.transient, "steady-state": w.steady, "switch": w.switch}[ax.get_label()]
        _plot_controllers(ax, traces, "e", win)
        _plot_envelope(ax, ref, win, label=False)
        ax.set_xlim(*win)
        ax.set_title(titles[ax.get_label()], loc="left", fontsize=8 if (len(zooms) == 3 or w.steady_off_scale) else None)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("e [rad]")
    # the transient at the envelope's scale (Case II starts outside it: then the error's own range)
    tr_lim = max(float(np.nanmax(np.r_[ref.p1[: max(1, np.searchsorted(ref.t, w.transient[1]))],
                                       ref.p2[: max(1, np.searchsorted(ref.t, w.transient[1]))]]))
                 if ref.p1 is not None and ref.p2 is not None else 0.0, 1e-12)
    m = max((float(np.nanmax(np.abs(np.asarray(x.e)[(x.t <= w.transient[1])]))) if np.isfinite(x.e).any() else 0.0)
            for x in traces)
    zooms[0].set_ylim(-1.1 * max(tr_lim, m), 1.1 * max(tr_lim, m))
    zooms[1].set_ylim(-w.steady_ylim, w.steady_ylim)
    if w.steady_clipped:
        zooms[1].text(0.02, 0.04, "error exceeds 5 p_inf: clipped", transform=zooms[1].transAxes, fontsize=7,
                      color="#b42318")
    if w.switch is not None and w.switch_ylim is not None:
        zooms[2].set_ylim(-w.switch_ylim, w.switch_ylim)

    _plot_controllers(ax_w, traces, "omega")
    if ref.omega_ref is not None:
        xs, ys = _decimate(ref.t, ref.omega_ref)
        ax_w.plot(xs, ys, color="k", ls=":", lw=0.9, label=r"reference $\dot\theta_d$", zorder=5)
    ax_w.set_ylabel(r"$\omega$ [rad/s]")
    ax_w.set_title(f"({L['velocity']}) " + r"angular velocity $\omega$ and reference $\dot\theta_d$", loc="left")

    have_applied = any(x.u_applied is not None for x in traces)
    # the currents' own transient: up to 5x the last sample beyond the bound (Case II: milliseconds)
    t_sat = 0.0
    if i_max is not None:
        for x in traces:
            over = np.flatnonzero(np.abs(np.asarray(x.u_cmd, float)) > i_max)
            if over.size:
                t_sat = max(t_sat, float(x.t[over[-1]]))
    cur_win = (0.0, min(w.transient[1], max(5.0 * t_sat, 0.1 * w.transient[1])))
    for ax, win in ((ax_ia0, cur_win), (ax_ia, None)):
        _plot_controllers(ax, traces, "u_applied", win)
        if not have_applied:
            ax.text(0.5, 0.5, "applied current not recorded", transform=ax.transAxes, ha="center", va="center")
    for ax, win in ((ax_ic0, cur_win), (ax_ic, None)):
        _plot_controllers(ax, traces, "u_cmd", win)
    ax_ia0.set_xlim(*cur_win)
    if i_max is not None:
        for ax in (ax_ia0, ax_ia, ax_ic0, ax_ic):
            for s in (-1, 1):
                ax.axhline(s * i_max, color="grey", ls=":", lw=0.9, label=r"$\pm i_{max}$" if s == 1 else None)
            ax.set_ylim(-1.25 * i_max, 1.25 * i_max)
        umax = max((float(np.nanmax(np.abs(x.u_cmd))) if np.isfinite(x.u_cmd).any() else 0.0) for x in traces)
        if umax > 1.25 * i_max:  # the command beyond the bound: a symmetric log scale shows its peak
            for ax in (ax_ic0, ax_ic):
                ax.set_yscale("symlog", linthresh=i_max)
                ax.set_ylim(-1.5 * umax, 1.5 * umax)
    for ax in (ax_ia0, ax_ia):
        ax.set_ylabel(r"$i_q$ [A]")
    for ax in (ax_ic0, ax_ic):
        ax.set_ylabel(r"$i_q^*$ [A]")
        ax.set_xlabel("t [s]")
    ax_ia0.set_title(f"({L['current-applied-transient']}) applied, 0–{cur_win[1]:.2g} s", loc="left")
    ax_ia.set_title(f"({L['current-applied']}) " + r"applied current $i_q$ (saturated), whole run", loc="left")
    ax_ic0.set_title(f"({L['current-command-transient']}) command, 0–{cur_win[1]:.2g} s", loc="left")
    ax_ic.set_title(f"({L['current-command']}) " + r"unsaturated command $i_q^*$, whole run", loc="left")
    ax_ia0.tick_params(labelbottom=False)
    ax_full.set_xlim(0.0, w.t_end)
    if load_switch is not None:
        for ax in (ax_full, ax_w, ax_ia, ax_ic, *zooms[1:]):
            ax.axvline(load_switch, color="grey", ls=(0, (3, 1, 1, 1)), lw=0.8)
    for ax in (ax_full, ax_w, ax_ia):
        ax.tick_params(labelbottom=False)
    # one legend for the figure: controllers (colour and line style), envelope, reference, bounds
    handles, labels = [], []
    for ax in (ax_full, ax_w, ax_ic):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if load_switch is not None:
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], color="grey", ls=(0, (3, 1, 1, 1)), lw=0.8))
        labels.append("load switch")
    fig.legend(handles, labels, loc="outside upper center", ncol=4, frameon=False)
    return fig


@on_disk("case", 2, fresh_ids)
def case_figure(traces: Sequence[Trace], *, i_max: float | None = None, load_switch: float | None = None) -> tuple[str, str]:
    """(SVG, PNG) of :func:`draw_case`."""
    return figure_outputs(draw_case(traces, i_max=i_max, load_switch=load_switch))


__all__ = [
    "CASE_PANELS",
    "COLOURS",
    "case_panel_letters",
    "ConditionCurves",
    "PhasePlaneData",
    "Trace",
    "STYLES",
    "CaseWindows",
    "case_figure",
    "case_windows",
    "draw_case",
    "conditions_figure",
    "draw_conditions",
    "figure_outputs",
    "figure_to_png_b64",
    "figure_to_svg",
    "matrix_svg",
    "math_svg",
    "new_figure",
    "phase_plane_figure",
]
