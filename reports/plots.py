"""Figures of the stability report (the only module of flapstab that imports matplotlib).

Every function takes analysis data (a :class:`~stability.analysis.StabilityResult`, its
:class:`~stability.modes.ModalAnalysis` or a mode, a :class:`~models.backends.base.WingbeatHistory`)
and returns a :class:`matplotlib.figure.Figure` drawn on an Agg canvas; no pyplot state, no global
backend switch. Physics is never recomputed here: the only numbers evaluated are linear-system
evaluations of the system matrix (modal time histories ``Re(v e^{lambda t})`` and the
initial-condition responses by python-control) and cycle means of the backend's time histories.

Style: one rc set (:data:`STYLE`), the Okabe-Ito colour-blind palette, and every series has its own
line style and marker as well as its colour, so that the figures read in black and white.
Nondimensional quantities follow 004 (eqs. 2-3, docs/axes-and-scales.md): ``u+ = u/U``, ``q+ = q t_w``,
``t+ = t/t_w`` (wingbeats), eigenvalues per wingbeat (``lambda [1/s] = lambda+ n``).
"""

from __future__ import annotations

import io
import math
import re
import textwrap
from contextlib import contextmanager

import matplotlib as mpl
import numpy as np
from cycler import cycler
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from stability.system import to_statespace

#: Okabe & Ito (2008) colour-blind-safe palette (blue, vermillion, green, purple, orange, sky, black)
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
LINESTYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)))
MARKERS = ("o", "s", "^", "D", "v", "P")
HATCHES = ("", "///", "xx", "\\\\\\")  # dotted hatches would bloat the SVG (one path per dot)
STATE_LABELS = ("u+", "w+", "q+", "θ")
STATE_UNITS = ("u+\n[-]", "w+\n[-]", "q+\n[rad/wingbeat]", "θ\n[rad]")
#: the same palette and line styles in the same order for every figure
STYLE = {
    "axes.prop_cycle": cycler(color=COLORS[:6]) + cycler(linestyle=LINESTYLES),
    "font.family": "DejaVu Sans",
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "figure.titlesize": 11.0,
    "axes.grid": True,
    "grid.color": "#bbbbbb",
    "grid.linewidth": 0.5,
    "grid.linestyle": "-",
    "lines.linewidth": 1.4,
    "lines.markersize": 5.0,
    "legend.framealpha": 0.9,
    "savefig.facecolor": "white",
    "svg.fonttype": "none",  # text stays text in the SVG (searchable, selectable, small)
    "pdf.fonttype": 42,  # embedded TrueType: PDF text is extractable and vector
    "svg.hashsalt": "flapstab",  # deterministic element ids
}
#: A4 width [in]; figures are made this wide so that each is one PDF page
PAGE_WIDTH = 8.27
PAGE_HEIGHT = 11.69
#: size of the initial disturbances of the linear responses (the system is linear: responses scale)
DISTURBANCE_U = 0.1  # u+ = 0.1, a 10 % gust of the reference velocity U
DISTURBANCE_THETA = math.radians(5.0)  # 5 deg nose-up
#: where a linear response stops describing the flyer: the equations are linearised about hover
#: (004, eq. 1) with sin theta ~ theta and cos theta ~ 1 (1.2 % and 3.4 % off at 15 deg), and the
#: derivatives are slopes at u+ = w+ = 0 estimated with steps of a few per cent; beyond |theta| = 15 deg
#: or a velocity of 30 % of the reference U the response is an extrapolation, and the figure says so
LINEAR_THETA_LIMIT = math.radians(15.0)
LINEAR_VELOCITY_LIMIT = 0.3  # |u+| or |w+|
#: sample counts of the linear-system time histories (smooth curves for periods >= a few wingbeats)
N_RESPONSE = 600
N_MODAL = 400
LN2 = math.log(2.0)


@contextmanager
def style():
    """The report's matplotlib rc settings (use around figure creation and saving)."""
    with mpl.rc_context(STYLE):
        yield


def new_figure(width: float = PAGE_WIDTH, height: float = 5.0) -> Figure:
    """A figure on an Agg canvas (size in inches), laid out by :func:`margins` (fixed, fast).

    A layout engine (constrained layout) would double the drawing time of every figure.
    """
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


#: natural heights [in] of the figures (all are PAGE_WIDTH wide)
HEIGHTS = {"wingbeat_angles": 6.6, "wingbeat_loads": 7.4, "derivatives_bar": 3.8, "eigenvalue_map": 5.2,
           "mode_shape": 6.3, "initial_response": 8.4}


def _figure(fig, key: str):
    return new_figure(PAGE_WIDTH, HEIGHTS[key]) if fig is None else fig


def size_inches(fig) -> tuple[float, float]:
    """Width and height [in] of a Figure or SubFigure."""
    if isinstance(fig, Figure):
        w, h = fig.get_size_inches()
        return float(w), float(h)
    dpi = fig.figure.dpi
    return fig.bbox.width / dpi, fig.bbox.height / dpi


def margins(fig, *, left=0.9, right=0.3, top=0.6, bottom=0.6) -> dict:
    """Gridspec keywords from margins in inches around the axes of ``fig`` (a Figure or SubFigure)."""
    width, height = size_inches(fig)
    return {"left": left / width, "right": 1.0 - right / width, "top": 1.0 - top / height, "bottom": bottom / height}


# --------------------------------------------------------------------------------------- output

_ID_RE = re.compile(r'\bid="([^"]+)"')
_SHORT_RE = re.compile(r"(\d\.\d\d)\d+")


def to_svg(fig: Figure, prefix: str) -> str:
    """The figure as an inline ``<svg>`` element for HTML5.

    The XML prolog, DOCTYPE, metadata and namespace declarations (URLs) are dropped, ``xlink:href``
    becomes SVG 2 ``href``, and every element id gets ``prefix`` so that several figures share a page
    without id clashes.
    """
    buf = io.StringIO()
    with style():
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None, "Format": None, "Type": None})
    s = buf.getvalue()
    s = s[s.index("<svg"):]
    s = re.sub(r"<metadata>.*?</metadata>", "", s, flags=re.S)
    s = re.sub(r'\s+xmlns(:\w+)?="[^"]*"', "", s, count=0)
    s = s.replace("xlink:href=", "href=")
    # path coordinates to 0.01 pt (1/7200 in): a third of the size, no visible change
    s = re.sub(r' (?:d|x|y|transform)="[^"]*"', lambda m: _SHORT_RE.sub(r"\1", m.group(0)).replace(" \n", " "), s)
    s = re.sub(r">\n\s+<", ">\n<", s)  # no indentation
    ids = set(_ID_RE.findall(s))
    s = _ID_RE.sub(lambda m: f'id="{prefix}-{m.group(1)}"', s)
    s = re.sub(r'href="#([^"]+)"', lambda m: f'href="#{prefix}-{m.group(1)}"' if m.group(1) in ids else m.group(0), s)
    s = re.sub(r"url\(#([^)]+)\)", lambda m: f"url(#{prefix}-{m.group(1)})" if m.group(1) in ids else m.group(0), s)
    # responsive: keep the viewBox, let CSS set the width
    s = re.sub(r'^<svg width="[^"]*" height="[^"]*"', '<svg class="figure"', s, count=1)
    return s.strip()


def close(fig) -> None:
    """Nothing to release: the figures are not registered with pyplot, so dropping the last reference
    frees them (``Figure.clear()`` would cost as much as drawing)."""


# ------------------------------------------------------------------------------------ helpers

def _si(values, unit: str) -> tuple[float, str]:
    """A factor and prefixed unit so that ``values * factor`` reads in 0.1 .. 1000."""
    peak = float(np.max(np.abs(values))) if np.size(values) else 0.0
    for factor, prefix in ((1.0, ""), (1e3, "m"), (1e6, "µ"), (1e9, "n")):
        if peak * factor >= 0.1 or factor == 1e9:
            return factor, prefix + unit
    return 1.0, unit  # pragma: no cover


def cycle_mean(t: np.ndarray, y: np.ndarray, period: float) -> np.ndarray:
    """Mean over one period of samples ``y[..., T]`` at times ``t`` (periodic trapezoidal rule).

    For the uniform grid without end point that backends use this is the arithmetic mean.
    """
    t = np.asarray(t, dtype=float)
    tt = np.append(t, t[0] + period)
    yy = np.concatenate([y, y[..., :1]], axis=-1)
    dt = np.diff(tt)
    return np.sum(0.5 * (yy[..., 1:] + yy[..., :-1]) * dt, axis=-1) / period


def _closed(t, y, period):
    return np.append(t, t[0] + period), np.concatenate([y, y[..., :1]], axis=-1)


def _seconds_axis(ax, frequency: float | None, which: str = "x", label: str = "time [s]"):
    """A secondary axis in seconds (or 1/s) for an axis in wingbeats (or per wingbeat)."""
    if not frequency:
        return None
    n = float(frequency)
    if which == "x":
        sec = ax.secondary_xaxis("top", functions=(lambda x: x / n, lambda x: x * n))
        sec.set_xlabel(label)
    else:
        sec = ax.secondary_yaxis("right", functions=(lambda y: y / n, lambda y: y * n))
        sec.set_ylabel(label)
    return sec


def _rate_axis(ax, frequency, which, label):
    """Secondary axis for a rate per wingbeat -> per second (multiply by n)."""
    if not frequency:
        return None
    n = float(frequency)
    if which == "x":
        sec = ax.secondary_xaxis("top", functions=(lambda x: x * n, lambda x: x / n))
        sec.set_xlabel(label)
    else:
        sec = ax.secondary_yaxis("right", functions=(lambda y: y * n, lambda y: y / n))
        sec.set_ylabel(label)
    return sec


def _fmt_eig(z: complex, pair: bool) -> str:
    return f"{z.real:.4g} ± {abs(z.imag):.4g}i" if pair else f"{z.real:.4g}"


# ---------------------------------------------------------------------------- wingbeat plots

def _downstroke_shading(ax, h, period):
    """Grey bands where the first pair's positional angle increases (its downstroke; docs/axes-and-scales.md)."""
    phi = np.asarray(h.angles["positional"][0])
    t, p = _closed(h.t, phi, period)
    down = np.diff(p) > 0
    if not np.any(down):
        return
    x = t / period
    ax.fill_between(x[:-1], 0, 1, where=down, step="post", transform=ax.get_xaxis_transform(),
                    color="#000000", alpha=0.07, linewidth=0, label="_downstroke")


def wingbeat_angles_figure(h, frequency: float, fig=None):
    """Positional, pitch and angle of attack at 0.75 R of each pair over one wingbeat [deg].

    Parameters
    ----------
    h : WingbeatHistory
    frequency : float
        Wingbeat frequency n [Hz] (the period is 1/n).
    fig : Figure or SubFigure, optional
        Where to draw (default: a new figure of the natural size).
    """
    period = 1.0 / frequency
    with style():
        fig = _figure(fig, "wingbeat_angles")
        axes = fig.subplots(3, 1, sharex=True, gridspec_kw={"hspace": 0.12, **margins(fig, top=0.95)})
        keys = (("positional", "positional angle φ\n[deg]"), ("pitch", "pitch angle from\nthe stroke plane [deg]"),
                ("aoa_075", "angle of attack\nat 0.75 R [deg]"))
        names = h.pair_names or tuple(f"pair {i + 1}" for i in range(h.force.shape[0]))
        for ax, (key, label) in zip(axes, keys):
            _downstroke_shading(ax, h, period)
            for p, name in enumerate(names):
                t, y = _closed(h.t, np.degrees(np.asarray(h.angles[key][p])), period)
                ax.plot(t / period, y, color=COLORS[p], linestyle=LINESTYLES[p], marker=MARKERS[p],
                        markevery=max(1, len(t) // 12), label=name)
            ax.set_ylabel(label)
        axes[0].legend(loc="best", ncol=len(names))
        axes[-1].set_xlabel("t / T [wingbeats] (shaded: downstroke of the first pair)")
        axes[-1].set_xlim(0.0, 1.0)
        _seconds_axis(axes[0], frequency * 1e-3 if frequency else None, "x", "time [ms]")
        fig.suptitle("Wing angles over one wingbeat")
    return fig


def wingbeat_loads_figure(h, frequency: float, fig=None):
    """X, Z and M of each wing pair and their sum over one wingbeat, cycle means marked.

    The cycle means are drawn as horizontal lines (the sum's thick, each pair's thin in its style) and
    given in the legend; they are the cycle-average loads of the averaged model (004, section 2.1).
    """
    period = 1.0 / frequency
    F = np.asarray(h.force)
    Mo = np.asarray(h.moment)
    series = (("X", F[..., 0], "N"), ("Z", F[..., 2], "N"), ("M", Mo[..., 1], "N m"))
    names = h.pair_names or tuple(f"pair {i + 1}" for i in range(F.shape[0]))
    with style():
        fig = _figure(fig, "wingbeat_loads")
        axes = fig.subplots(3, 1, sharex=True, gridspec_kw={"hspace": 0.12, **margins(fig, top=0.75)})
        for ax, (sym, data, unit) in zip(axes, series):
            total = data.sum(axis=0)
            factor, u = _si(np.concatenate([data.ravel(), total]), unit)
            _downstroke_shading(ax, h, period)
            rows = [(name, data[p], COLORS[p], LINESTYLES[p], MARKERS[p], 1.2) for p, name in enumerate(names)]
            rows.append(("sum", total, "#000000", "-", None, 2.0))
            for name, y, col, ls, mk, lw in rows:
                mean = float(cycle_mean(h.t, y, period))
                t, yc = _closed(h.t, y * factor, period)
                ax.plot(t / period, yc, color=col, linestyle=ls, marker=mk, markevery=max(1, len(t) // 12),
                        linewidth=lw, label=f"{name} (mean {mean * factor:.3g} {u})", gid=f"{sym}-{name}")
                ax.axhline(mean * factor, color=col, linestyle=(0, (2, 2)) if name != "sum" else "-.",
                           linewidth=0.9 if name != "sum" else 1.3, gid=f"mean-{sym}-{name}")
            ax.set_ylabel(f"{sym} [{u}]")
            ax.legend(loc="best", fontsize=7, ncol=2)
        axes[-1].set_xlabel("t / T [wingbeats] (shaded: downstroke of the first pair); horizontal lines: cycle means")
        axes[-1].set_xlim(0.0, 1.0)
        fig.suptitle("Force and pitching moment about the CG over one wingbeat\n"
                     "(stability axes: X forward, Z down, M nose-up)")
    return fig


# ---------------------------------------------------------------------------------- derivatives

def derivatives_bar_figure(derivatives, fig=None):
    """Bar chart of the nine nondimensional derivatives, grouped by force (X, Z, M), hatched by variable."""
    from derivatives.estimator import COLS, ROWS

    d = derivatives.nondimensional
    with style():
        fig = _figure(fig, "derivatives_bar")
        ax = fig.add_subplot(fig.add_gridspec(1, 1, **margins(fig, top=0.45, bottom=0.45))[0])
        width = 0.26
        x = np.arange(len(ROWS))
        for j, c in enumerate(COLS):
            vals = [d[f"{r}_{c}"] for r in ROWS]
            bars = ax.bar(x + (j - 1) * width, vals, width, color=COLORS[j], edgecolor="black", linewidth=0.6,
                          hatch=HATCHES[j], label=f"d/d{c}+")
            for r, b, v in zip(ROWS, bars, vals):
                b.set_gid(f"bar-{r}_{c}")
                ax.annotate(f"{v:.3g}", (b.get_x() + b.get_width() / 2, v), xytext=(0, 3 if v >= 0 else -3),
                            textcoords="offset points", ha="center", va="bottom" if v >= 0 else "top", fontsize=7)
        ax.axhline(0.0, color="black", linewidth=0.8)
        ax.set_xticks(x, [f"{r}+ derivatives" for r in ROWS])
        ax.set_ylabel("derivative, nondimensional [-]")
        ax.legend(title="variable", loc="best")
        ax.margins(y=0.15)
        fig.suptitle("Stability derivatives (nondimensional)")
    return fig


# ------------------------------------------------------------------------------ eigenvalue map

def eigenvalue_map_figure(modal, fig=None):
    """The eigenvalues in the complex plane, per wingbeat, with axes per second; roots labelled by mode.

    Parameters
    ----------
    modal : ModalAnalysis
    """
    n = modal.frequency
    with style():
        fig = _figure(fig, "eigenvalue_map")
        ax = fig.add_subplot(fig.add_gridspec(1, 1, **margins(fig, top=0.95, right=0.95))[0])
        ax.axvline(0.0, color="black", linewidth=1.0)
        ax.axhline(0.0, color="black", linewidth=0.5)
        ax.axvspan(0.0, 1.0, color="#D55E00", alpha=0.06, transform=ax.get_xaxis_transform(), linewidth=0)
        pts = np.array([z for m in modal.modes for z in m.eigenvalues])
        span = max(float(np.max(np.abs(pts))), 1e-6)
        for k, m in enumerate(modal.modes):
            z = np.array(m.eigenvalues)
            ax.plot(z.real, z.imag, linestyle="none", marker=MARKERS[k % len(MARKERS)], color=COLORS[k % 6],
                    markersize=8, markeredgecolor="black", label=f"{m.name}: λ+ = {_fmt_eig(m.eigenvalue, len(z) == 2)}",
                    gid=f"root-{k}")
            top = m.eigenvalue
            dy = 14 if (k % 2 == 0) else -18
            ax.annotate(m.name, (top.real, top.imag), xytext=(6, dy), textcoords="offset points", fontsize=8,
                        arrowprops={"arrowstyle": "-", "color": "#555555", "linewidth": 0.6},
                        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "#999999", "lw": 0.5})
        lim = 1.25 * span
        re_min, re_max = float(np.min(pts.real)), float(np.max(pts.real))
        pad = 0.25 * max(re_max - re_min, 0.2 * span)
        ax.set_xlim(min(re_min, 0.0) - pad, max(re_max, 0.0) + pad)
        ax.set_ylim(-lim * 0.8, lim * 0.8)
        ax.set_xlabel("Re λ+ [1/wingbeat]   (right of the vertical line: growing)")
        ax.set_ylabel("Im λ+ [rad/wingbeat]")
        _rate_axis(ax, n, "x", "Re λ [1/s]")
        _rate_axis(ax, n, "y", "Im λ [rad/s]")
        ax.legend(loc="lower left", fontsize=7)
        fig.suptitle("Eigenvalues of the system matrix (004, eq. 3)" + (f"; λ = λ+ n, n = {n:.4g} Hz" if n else ""))
    return fig


# ---------------------------------------------------------------------------------- mode shapes

def mode_phasors(mode) -> tuple[np.ndarray, str]:
    """The eigenvector as drawn in the phasor diagram and what it is relative to.

    Returns ``(v, reference)``: ``v = mode.relative_to_theta`` (so ``v[3] = 1``) and ``"θ"`` when theta
    takes part in the mode, else the unit eigenvector with its largest component real (``"unit norm"``).
    """
    if mode.relative_to_theta is not None:
        return np.asarray(mode.relative_to_theta, dtype=complex), "θ"
    return np.asarray(mode.eigenvector, dtype=complex), "unit norm"


def modal_history(mode, t: np.ndarray) -> np.ndarray:
    """States ``(u+, w+, q+, theta)`` of the free motion in one mode, ``Re(v e^{lambda+ t+})``, shape (4, N).

    For a complex pair this is the real motion started from ``Re(v)`` (theta(0) = 1 when ``v`` is
    relative to theta); for a real root ``v e^{lambda t}``. ``t`` in wingbeats.
    """
    v, _ = mode_phasors(mode)
    lam = complex(mode.eigenvalue)
    return np.real(np.outer(v, np.exp(lam * np.asarray(t, dtype=float))))


def modal_duration(mode) -> float:
    """Wingbeats to show a mode: two periods (at most five doublings), or four halvings/doublings."""
    re = float(mode.eigenvalue.real)
    if mode.period_wingbeats:
        T = 2.0 * mode.period_wingbeats
        return min(T, 5.0 * LN2 / re) if re > 0 else T
    if abs(re) > 0:
        return 4.0 * LN2 / abs(re)
    return 50.0


def mode_shape_figure(mode, index: int = 0, fig=None):
    """Phasor diagram of ``u+, w+, q+, theta`` relative to ``theta`` and the modal time history."""
    v, ref = mode_phasors(mode)
    n = mode.frequency
    pair = len(mode.eigenvalues) == 2
    with style():
        fig = _figure(fig, "mode_shape")
        gs = fig.add_gridspec(4, 2, width_ratios=(1.0, 1.25), wspace=0.42, hspace=0.14,
                              **margins(fig, top=1.35, left=0.75, bottom=0.5))
        ax = fig.add_subplot(gs[:, 0])
        ax.axhline(0.0, color="black", linewidth=0.5)
        ax.axvline(0.0, color="black", linewidth=0.5)
        rank = np.argsort(np.argsort(-np.abs(v)))  # shorter phasors drawn on top of longer collinear ones
        for k, (label, z) in enumerate(zip(STATE_LABELS, v)):
            mag, ph = abs(z), math.degrees(np.angle(z)) if abs(z) > 0 else 0.0
            ax.plot([0.0, z.real], [0.0, z.imag], color=COLORS[k], linestyle=LINESTYLES[k], marker=MARKERS[k],
                    markevery=[1], markersize=7, linewidth=2.0, label=f"{label}: {mag:.3g} ∠ {ph:+.1f}°",
                    gid=f"phasor-{label}", zorder=3 + int(rank[k]))
        r = max(float(np.max(np.abs(v))), 1e-12) * 1.15
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"real part (relative to {ref})")
        ax.set_ylabel(f"imaginary part (relative to {ref})")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=7.5, title="magnitude ∠ phase")
        ax.set_title("eigenvector phasors" + (" (q+ = λ+ θ)" if ref == "θ" else ""))
        T = modal_duration(mode)
        t = np.linspace(0.0, T, N_MODAL)
        x = modal_history(mode, t)
        axes = [fig.add_subplot(gs[i, 1]) for i in range(4)]
        for k, a in enumerate(axes):
            a.plot(t, x[k], color=COLORS[k], linestyle=LINESTYLES[k], gid=f"modal-{STATE_LABELS[k]}")
            a.axhline(0.0, color="black", linewidth=0.5)
            a.set_ylabel(STATE_UNITS[k], fontsize=8)
            if k < 3:
                a.tick_params(labelbottom=False)
            a.set_xlim(0.0, T)
        for a in axes[1:]:
            a.sharex(axes[0])
        axes[-1].set_xlabel("t+ [wingbeats]")
        _seconds_axis(axes[0], n, "x", "time [s]")
        axes[0].set_title("modal time history Re(v exp(λ+ t+))", fontsize=9)
        lam = mode.eigenvalue
        times = []
        if mode.period_wingbeats:
            times.append(f"period {mode.period_wingbeats:.3g} wingbeats" + (f" ({mode.period_wingbeats / n:.3g} s)" if n else ""))
        for lab, val in (("time to double", mode.time_to_double_wingbeats), ("time to half", mode.time_to_half_wingbeats)):
            if val is not None:
                times.append(f"{lab} {val:.3g} wingbeats" + (f" ({val / n:.3g} s)" if n else ""))
        fig.suptitle(f"Mode {index + 1}: {mode.name}, λ+ = {_fmt_eig(lam, pair)} per wingbeat\n" + ", ".join(times))
    return fig


# ------------------------------------------------------------------------- initial responses

def initial_responses(A: np.ndarray, t: np.ndarray, x0s) -> list[np.ndarray]:
    """Free responses of ``dx/dt+ = A x`` from each initial state in ``x0s`` (python-control), (4, N) each."""
    import control

    sys = to_statespace(np.asarray(A, dtype=float))
    return [np.asarray(control.initial_response(sys, t, np.asarray(x0, dtype=float)).states) for x0 in x0s]


def linear_range_exit(t: np.ndarray, x: np.ndarray) -> tuple[float | None, str]:
    """First time at which a linear response leaves the range the linear model is valid in.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time t+ [wingbeats].
    x : ndarray, shape (4, N)
        The response ``(u+, w+, q+, theta)``: nondimensional velocities, pitch rate per wingbeat,
        theta [rad].

    Returns
    -------
    t_exit : float or None
        First t+ [wingbeats] beyond |theta| > :data:`LINEAR_THETA_LIMIT` [rad] or |u+|, |w+| >
        :data:`LINEAR_VELOCITY_LIMIT`; None when the response stays inside.
    why : str
        The limit crossed first ("" when none).
    """
    limits = ((3, LINEAR_THETA_LIMIT, f"|θ| > {math.degrees(LINEAR_THETA_LIMIT):g}°"),
              (0, LINEAR_VELOCITY_LIMIT, f"|u+| > {LINEAR_VELOCITY_LIMIT:g}"),
              (1, LINEAR_VELOCITY_LIMIT, f"|w+| > {LINEAR_VELOCITY_LIMIT:g}"))
    best, why = None, ""
    for k, lim, text in limits:
        out = np.flatnonzero(np.abs(x[k]) > lim)
        if out.size and (best is None or t[out[0]] < best):
            best, why = float(t[out[0]]), text
    return best, why


def response_duration(modal) -> tuple[float, object | None]:
    """Wingbeats to show the responses and the mode whose doubling (or halving) time is marked.

    Unstable: three times to double of the fastest-growing mode (at least one period of it); stable:
    four times to half of the slowest-decaying mode.
    """
    unstable = [m for m in modal.modes if m.time_to_double_wingbeats is not None]
    if unstable:
        lead = min(unstable, key=lambda m: m.time_to_double_wingbeats)
        T = 3.2 * lead.time_to_double_wingbeats  # three doublings and a little more, so the 3rd mark shows
        if lead.period_wingbeats:
            T = max(T, lead.period_wingbeats)
        return T, lead
    stable = [m for m in modal.modes if m.time_to_half_wingbeats is not None]
    if stable:
        lead = max(stable, key=lambda m: m.time_to_half_wingbeats)
        return 4.2 * lead.time_to_half_wingbeats, lead
    return 100.0, None


def initial_response_figure(A: np.ndarray, modal, fig=None):
    """Responses of the linear system to ``u+(0) = 0.1`` and ``theta(0) = 5 deg``, time to double marked."""
    n = modal.frequency
    T, lead = response_duration(modal)
    t = np.linspace(0.0, T, N_RESPONSE)
    x0s = ([DISTURBANCE_U, 0, 0, 0], [0, 0, 0, DISTURBANCE_THETA])
    titles = (f"disturbance u+(0) = {DISTURBANCE_U:g}", f"disturbance θ(0) = {math.degrees(DISTURBANCE_THETA):g}° "
              f"({DISTURBANCE_THETA:.4g} rad)")
    resp = initial_responses(A, t, x0s)
    if lead is None:
        marks, mark_label = [], ""
    elif lead.time_to_double_wingbeats is not None:
        t2 = lead.time_to_double_wingbeats
        marks = [k * t2 for k in range(1, int(T / t2) + 1)]
        mark_label = f"time to double ({t2:.3g} wingbeats" + (f" = {t2 / n:.3g} s" if n else "") + f") of the {lead.name} mode"
    else:
        t2 = lead.time_to_half_wingbeats
        marks = [k * t2 for k in range(1, int(T / t2) + 1)]
        mark_label = f"time to half ({t2:.3g} wingbeats" + (f" = {t2 / n:.3g} s" if n else "") + f") of the {lead.name} mode"
    with style():
        fig = _figure(fig, "initial_response")
        axes = fig.subplots(4, 2, sharex=True, gridspec_kw={"hspace": 0.12, "wspace": 0.3,
                                                            **margins(fig, top=1.6, left=1.0, bottom=0.5)})
        left = False
        for j, (x, title) in enumerate(zip(resp, titles)):
            t_out, why = linear_range_exit(t, x)
            if t_out is not None:
                left = True
                title = f"{title}\nlinear range left at t+ = {t_out:.3g} ({why})"
            for k in range(4):
                a = axes[k, j]
                a.plot(t, x[k], color=COLORS[k], linestyle=LINESTYLES[k], gid=f"response-{j}-{STATE_LABELS[k]}")
                a.axhline(0.0, color="black", linewidth=0.5)
                if t_out is not None:
                    # beyond this time the linear response is an extrapolation: shaded, with a solid edge
                    a.axvspan(t_out, T, color="#bbbbbb", alpha=0.35, linewidth=0, gid=f"beyond-linear-{j}-{k}")
                    a.axvline(t_out, color="#D55E00", linewidth=1.0, gid=f"linear-exit-{j}-{k}")
                for i, tm in enumerate(marks):
                    a.axvline(tm, color="#444444", linestyle=(0, (1, 2)), linewidth=1.0,
                              gid=f"mark-{j}-{k}-{i}")
                if j == 0:
                    a.set_ylabel(STATE_UNITS[k])
            axes[0, j].set_title(title)
            axes[-1, j].set_xlabel("t+ [wingbeats]")
            axes[-1, j].set_xlim(0.0, T)
            _seconds_axis(axes[0, j], n, "x", "time [s]")
            for i, tm in enumerate(marks):
                axes[-1, j].annotate(f"{i + 1}×", (tm, 0.0), xycoords=("data", "axes fraction"), xytext=(2, 2),
                                     textcoords="offset points", fontsize=7, color="#444444")
        notes = [f"dotted verticals: 1, 2, 3... × the {mark_label}."] if mark_label else []
        if left:
            notes.append(f"Shaded: beyond the linear range (|θ| > {math.degrees(LINEAR_THETA_LIMIT):g}° or |u+|, |w+| > "
                         f"{LINEAR_VELOCITY_LIMIT:g}), an extrapolation.")
        fig.suptitle("Initial-condition responses of the linear system (python-control)"
                     + ("\n" + textwrap.fill(" ".join(notes), 100) if notes else ""))
    return fig


# ------------------------------------------------------------------------------- text pages

def _table_lines(columns, rows, limit: int) -> list[str]:
    """Fixed-width lines of a table: headers wrap to the column widths, the last column wraps to ``limit``."""
    body = [[str(c) for c in r] for r in rows]
    cols = [str(c) for c in columns]
    ncol = len(cols)
    widths = [max([len(r[i]) for r in body] + [max((len(w) for w in cols[i].split()), default=1)]) for i in range(ncol)]
    fixed = sum(widths[:-1]) + 2 * (ncol - 1)
    widths[-1] = min(widths[-1], max(limit - fixed, 16))

    def fmt(cells, wrap_all):
        parts = [textwrap.wrap(c, w) or [""] if (wrap_all or i == ncol - 1) else [c]
                 for i, (c, w) in enumerate(zip(cells, widths))]
        out = []
        for k in range(max(len(p) for p in parts)):
            out.append("  ".join((p[k] if k < len(p) else "").ljust(w) for p, w in zip(parts, widths)).rstrip())
        return out

    lines = fmt(cols, True)
    lines.append("-" * min(limit, fixed + widths[-1]))
    for r in body:
        lines += fmt(r, False)
    return lines


def compose_pages(title: str, blocks, chars: int = 104) -> list[Figure]:
    """A4 pages of headings, paragraphs, fixed-width tables and figures (for the PDF).

    Parameters
    ----------
    title : str
        Printed at the top of the first page.
    blocks : sequence
        ``("h", text)`` heading, ``("p", text)`` paragraph, ``("t", title, columns, rows, note)`` table,
        ``("f", draw, height, caption)`` figure: ``draw(subfigure)`` draws it in a SubFigure of the page
        ``height`` [in] tall, the caption is set below it.
    chars : int
        Characters per line of the fixed-width font.

    Text flows line by line; a figure is never split and a heading stays with what follows it.
    """
    base = {"title": (14.0, 20.0), "h": (11.5, 16.0), "th": (9.0, 13.0), "m": (8.0, 10.5), "p": (8.0, 10.5),
            "c": (7.5, 9.5), "gap": (0.0, 6.0)}  # font size and line height [pt]
    lines = [("title", ln) + base["title"] for ln in textwrap.wrap(title, int(chars * 0.62))] + [("gap", "", 0.0, 6.0)]
    for b in blocks:
        if b[0] == "h":
            lines += [("gap", "") + base["gap"], ("h", b[1]) + base["h"]]
        elif b[0] == "p":
            for para in str(b[1]).strip().split("\n\n"):
                lines += [("p", ln) + base["p"] for ln in textwrap.wrap(" ".join(para.split()), chars) or [""]]
            lines.append(("gap", "") + base["gap"])
        elif b[0] == "t":
            _, ttl, columns, rows, note = b
            if ttl:
                lines += [("th", ln) + base["th"] for ln in textwrap.wrap(ttl, int(chars * 0.85))]
            tab = _table_lines(columns, rows, chars)
            # a table wider than the page is set in a smaller font (at most 25 % smaller), never clipped
            scale = min(1.0, chars / max(len(ln) for ln in tab))
            if scale < 0.75:
                tab = _table_lines(columns, rows, int(chars / 0.75))
                scale = 0.75
            lines += [("m", ln, 8.0 * scale, 10.5 * scale) for ln in tab]
            if note:
                lines += [("p", ln) + base["p"] for ln in textwrap.wrap(" ".join(note.split()), chars)]
            lines.append(("gap", "") + base["gap"])
        elif b[0] == "f":
            _, draw, height, caption = b
            cap = textwrap.wrap(" ".join(str(caption).split()), int(chars * 1.12))
            lines.append(("f", (draw, height, cap), 0.0, height * 72 + len(cap) * base["c"][1] + 8.0))
    top, bottom, left = 0.5 * 72, 0.45 * 72, 0.55 * 72
    usable = PAGE_HEIGHT * 72 - top - bottom
    pages, cur, used = [], [], 0.0
    for i, (kind, text, size, height) in enumerate(lines):
        need = height
        if kind in ("h", "th"):  # keep a heading with the next line or figure
            nxt = next((ln for ln in lines[i + 1:] if ln[0] != "gap"), None)
            need += nxt[3] if nxt else 0.0
        if used + need > usable and cur:
            pages.append(cur)
            cur, used = [], 0.0
        if not cur and kind == "gap":
            continue
        cur.append((kind, text, size, height, used))
        used += height
    if cur:
        pages.append(cur)
    figs = []
    H, W = PAGE_HEIGHT * 72, PAGE_WIDTH * 72
    with style():
        for page in pages:
            fig = Figure(figsize=(PAGE_WIDTH, PAGE_HEIGHT))
            FigureCanvasAgg(fig)
            # consecutive lines of one kind and size become one multi-line text (fewer artists: faster pages)
            runs = []
            for kind, text, size, height, y in page:
                if kind == "gap":
                    continue
                last = runs[-1] if runs else None
                if (last and last[0] == kind and kind in ("m", "p") and last[2] == size
                        and abs(last[4] + height * len(last[1]) - y) < 1e-6):
                    last[1].append(text)
                else:
                    runs.append((kind, [text], size, height, y))
            for kind, texts, size, height, y in runs:
                if kind == "f":
                    draw, h_in, cap = texts[0]
                    y0 = 1.0 - (top + y) / H
                    y1 = y0 - h_in * 72 / H
                    # a SubFigure ignores its gridspec's margins: place it by the row heights instead
                    gs = fig.add_gridspec(3, 1, height_ratios=(1.0 - y0, y0 - y1, max(y1, 1e-6)), hspace=0.0)
                    draw(fig.add_subfigure(gs[1]))
                    if cap:
                        fig.text(left / W, y1 - 2.0 / H, "\n".join(cap), fontsize=base["c"][0], va="top",
                                 linespacing=base["c"][1] / base["c"][0], color="#222222")
                    continue
                fig.text(left / W, 1.0 - (top + y) / H, "\n".join(texts), fontsize=size,
                         va="top", linespacing=height / size if len(texts) > 1 else 1.2,
                         family="DejaVu Sans Mono" if kind == "m" else "DejaVu Sans",
                         weight="bold" if kind in ("title", "h", "th") else "normal")
            figs.append(fig)
    return figs
