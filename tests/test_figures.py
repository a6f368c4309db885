"""The report's figures: zoomed panels that show the envelope, every controller visible, the legend off the data.

Synthetic traces make the windows' rules testable at their edges; one real (short) PMSM
run checks the same on the simulator's output.
"""

from __future__ import annotations

import numpy as np
import pytest

from ppmc_verify.report import figures as F


def _traces(e_ss: float, p_inf: float = 0.1, t_end: float = 10.0, n: int = 4001, switch: float | None = None):
    t = np.linspace(0.0, t_end, n)
    p1 = 2 * np.pi * np.exp(-6 * t) + p_inf
    p2 = 0.4 * np.pi * np.exp(-6 * t) + p_inf
    e = -4.0 * np.exp(-20 * t) + e_ss * np.sin(2 * np.pi * t)
    if switch is not None:
        e = e + 0.6 * p_inf * np.exp(-8 * np.clip(t - switch, 0, None)) * (t >= switch)
    u = 3 * np.sin(t)
    base = F.Trace(controller="baseline", t=t, e=e, omega=np.cos(t), u_cmd=u, p1=p1, p2=p2, u_applied=np.clip(u, -10, 10))
    ppmc = F.Trace(controller="ppmc", t=t, e=0.9 * e, omega=np.cos(t), u_cmd=u * 40, p1=p1, p2=p2,
                   u_applied=np.clip(u * 40, -10, 10))
    return [base, ppmc]


def _axes(fig):
    return {ax.get_label(): ax for ax in fig.axes}


@pytest.mark.parametrize("e_ss", [0.005, 0.02, 0.08, 0.3])
def test_steady_state_panel_shows_the_data_and_where_the_envelope_is(e_ss: float) -> None:
    """Issue 25: a ±0.005 rad error is not drawn as a thin wiggle on the envelope's ±0.2 rad scale.

    Where the error stays well inside the envelope, the panel is on the error's own scale and its
    title states the envelope's distance; otherwise the envelope is inside the panel (within 5x).
    """
    traces = _traces(e_ss)
    fig = F.draw_case(traces, i_max=10.0)
    ax = _axes(fig)["steady-state"]
    lo, hi = ax.get_ylim()
    t0, t1 = ax.get_xlim()
    t = traces[0].t
    m = (t >= t0) & (t <= t1)
    env = max(traces[0].p1[m].max(), traces[0].p2[m].max())
    env_near = min(traces[0].p1[m].min(), traces[0].p2[m].min())
    p_inf = 0.1
    e_max = max(np.abs(tr.e[m]).max() for tr in traces)
    title = ax.get_title(loc="left")
    if 1.25 * e_max < env_near:  # the data's own scale: the error fills most of the panel
        assert hi >= e_max and -lo >= e_max and max(-lo, hi) <= 1.6 * e_max, (lo, hi, e_max)
        assert "envelope at ±0.1 rad" in title
        ratio = float(title.split("= ")[-1].split("×")[0])
        assert ratio == pytest.approx(env_near / e_max, rel=0.05)
    else:
        assert lo <= -env and hi >= env  # the envelope is inside the panel ...
        assert hi - lo <= 5 * 2 * env and max(-lo, hi) <= 5 * p_inf  # ... and the panel within 5x of it
        if e_max <= 5 * p_inf:
            assert hi >= e_max
        assert "envelope at" not in title
    w = F.case_windows(traces)
    assert w.steady_off_scale == (1.25 * e_max < env_near)
    assert w.steady_clipped == (not w.steady_off_scale and 1.15 * e_max > 5 * p_inf)
    assert e_ss != 0.005 or w.steady_off_scale  # the case is on its own scale


@pytest.mark.parametrize("switch", [None, 10.0])
def test_panel_letters_run_in_order_without_gaps_and_titles_do_not_touch(switch) -> None:
    import re

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    traces = _traces(0.02, t_end=20.0, n=8001, switch=switch)
    fig = F.draw_case(traces, i_max=10.0, load_switch=switch)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    letters = []
    for ax in fig.axes:
        title = ax.get_title(loc="left")
        mt = re.match(r"\(([a-z])\) ", title)
        assert mt, (ax.get_label(), title)
        letters.append(mt.group(1))
    assert sorted(letters) == [chr(ord("a") + k) for k in range(len(letters))]  # a, b, c, ... once each, no gap
    assert len(letters) == (9 if switch else 8)
    # reading order: left to right within a row, rows top to bottom
    pos = sorted(((-round(ax.get_position().y1, 2), ax.get_position().x0, ax.get_title(loc="left")[1]) for ax in fig.axes))
    assert [p[2] for p in pos] == sorted(letters)
    # no two titles overlap (Case III's three zoomed panels share one row)
    boxes = [ax._left_title.get_window_extent(r) for ax in fig.axes]  # the loc="left" title's Text
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (fig.axes[i].get_label(), fig.axes[j].get_label())


def test_steady_state_window_starts_after_the_transient() -> None:
    traces = _traces(0.02)
    w = F.case_windows(traces)
    t = traces[0].t
    after = t >= w.steady[0]
    for tr in traces:
        assert np.all(np.abs(tr.e[after]) <= 2 * 0.1)
    assert w.steady[0] < 2.0  # not the whole run either: p(t) reaches 1.5 p_inf after ~0.7 s


def test_switch_panel_in_case_iii() -> None:
    traces = _traces(0.02, t_end=20.0, n=8001, switch=10.0)
    fig = F.draw_case(traces, i_max=10.0, load_switch=10.0)
    axes = _axes(fig)
    sw = axes["switch"]
    t0, t1 = sw.get_xlim()
    assert t0 < 10.0 < t1 and t1 - t0 <= 4.0
    lo, hi = sw.get_ylim()
    assert hi >= 0.6 * 0.1  # the switch's error bump is inside
    assert axes["steady-state"].get_xlim()[1] <= 10.0  # the steady state ends at the switch
    assert "switch" not in _axes(F.draw_case(_traces(0.02), i_max=10.0))


def test_every_controller_has_its_own_line_style_and_both_currents_are_drawn() -> None:
    fig = F.draw_case(_traces(0.02), i_max=10.0)
    axes = _axes(fig)
    styles = {ln.get_label(): (ln.get_linestyle(), ln.get_linewidth()) for ln in axes["error-full"].get_lines()}
    assert styles[F.LABELS["baseline"]] != styles[F.LABELS["ppmc"]]
    applied = axes["current-applied"]
    command = axes["current-command"]
    ys_app = np.concatenate([ln.get_ydata() for ln in applied.get_lines() if ln.get_label() == F.LABELS["ppmc"]])
    ys_cmd = np.concatenate([ln.get_ydata() for ln in command.get_lines() if ln.get_label() == F.LABELS["ppmc"]])
    assert np.nanmax(np.abs(ys_app)) <= 10.0 + 1e-12 and np.nanmax(np.abs(ys_cmd)) > 100.0
    assert "applied" in applied.get_title(loc="left") and "unsaturated" in command.get_title(loc="left")
    assert command.get_ylim()[1] >= np.nanmax(np.abs(ys_cmd))  # the command's peak is in the panel
    for ax in fig.axes:  # units on every axis
        assert "[" in ax.get_ylabel(), ax.get_label()


def test_conditions_legend_is_beside_the_panel() -> None:
    t = np.concatenate([[0.0], np.geomspace(1e-5, 10, 200)])
    curves = [F.ConditionCurves(label="(28)", t=t, lhs=1 - np.exp(-t), rhs=0.5 + 0 * t, lhs_label=f"lhs i={i}",
                                rhs_label="rhs", worst_t=0.0) for i in (1, 2)]
    fig = F.draw_conditions([curves])
    fig.canvas.draw() if hasattr(fig.canvas, "draw") else None
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    ax = fig.axes[0]
    leg = ax.get_legend()
    assert not leg.get_window_extent(r).overlaps(ax.get_window_extent(r))
    labels = [tx.get_text() for tx in leg.get_texts()]
    assert labels.count("worst t = 0 s") == 1  # i = 1 and 2 share it: listed once
    assert ax.get_ylabel()


def test_long_equation_is_broken_within_the_page_width() -> None:
    import re

    terms = " + ".join(f"l_{{{k}}} x_{{{k}}}" for k in range(24))
    tex = r"\mathcal{L} = - \lambda_{1} \left(b u + \hat{d}\right) + " + terms
    assert F._math_extent(tex, 10.5)[0] > F.MAX_MATH_WIDTH_PT  # would run past the page as one line
    lines = F.wrap_math(tex, 10.5)
    assert len(lines) > 1 and all(F._math_extent(x, 10.5)[0] <= F.MAX_MATH_WIDTH_PT for x in lines)
    assert "".join(lines).replace(" ", "") == tex.replace(" ", "")  # nothing lost
    svg = F.math_svg(tex, 10.5)
    width_pt = float(re.search(r'width="([\d.]+)pt"', svg).group(1))
    assert width_pt <= F.MAX_MATH_WIDTH_PT + 40  # the continuation indent and padding only
    # brackets are never split: \left( ... \right) stays on one line
    for x in F.split_top_level(r"a = \left(b + c\right) - \frac{d + e}{f} + g"):
        assert x.count(r"\left") == x.count(r"\right") and x.count("{") == x.count("}")


def test_real_case_run_steady_panel() -> None:
    # a short real run (Case I, PPMC, 2 s): the same panel rule on the simulator's output
    from ppmc_verify.sim.simulate import simulate
    from ppmc_verify.theory.gainset import default_gainset

    gs = default_gainset()
    r = simulate(gs, "I", "ppmc", duration=2.0)
    tr = F.Trace(controller="ppmc", t=r.t, e=r.e, omega=r.omega, u_cmd=r.u_cmd, p1=r.p1, p2=r.p2,
                 u_applied=r.traces()["u_applied"])
    ax = _axes(F.draw_case([tr], i_max=gs.plant.i_max))["steady-state"]
    lo, hi = ax.get_ylim()
    p_inf = max(r.p1[-1], r.p2[-1])
    m = (r.t >= ax.get_xlim()[0]) & (r.t <= ax.get_xlim()[1])
    e_max = float(np.abs(r.e[m]).max())
    near = float(min(r.p1[m].min(), r.p2[m].min()))
    if "envelope at" in ax.get_title(loc="left"):  # on the error's own scale, the envelope's distance stated
        assert 1.25 * e_max < near and e_max <= hi <= 1.6 * e_max
    else:
        assert hi >= max(r.p1[m].max(), r.p2[m].max()) and -lo >= max(r.p1[m].max(), r.p2[m].max())
        assert hi <= 5 * p_inf


def test_decimation_keeps_each_bins_extremes_and_gaps() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 5003)
    y = rng.normal(size=t.size)
    y[1000:1400] = np.nan
    tt, yy = F._decimate(t, y, n=100)
    assert np.all(np.diff(tt) >= 0) and len(tt) <= 200
    k = -(-len(t) // 100)
    for b in range(-(-len(t) // k)):  # naive reference, bin by bin
        seg = y[b * k:(b + 1) * k]
        inside = (tt >= t[b * k]) & (tt <= t[min((b + 1) * k, len(t)) - 1])
        if np.isfinite(seg).any():
            assert np.nanmax(yy[inside]) == np.nanmax(seg) and np.nanmin(yy[inside]) == np.nanmin(seg)
        else:
            assert np.isnan(yy[inside]).all()
