"""Plots of recorded runs (PNG files).

The figures are plain :class:`matplotlib.figure.Figure` objects drawn on an Agg canvas:
no pyplot state and no backend switch, so importing or calling this module never changes
the backend of the caller (a notebook keeps its own) and works under any backend. Every
plotting function returns its figure after writing it (for checks of its layout). The
figures of each run kind are assembled in :mod:`orchestrator.runs.figures`.

Conventions: spectra over frequency in Hz with a log PSD axis of at most
:data:`PSD_DECADES` decades; marked frequencies in the legend with their values
(:func:`mark_frequencies`); legends beside the axes; every axis label with its unit.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatterSciNotation

from orchestrator.analysis.stream import envelope


def new_figure(**kwargs) -> Figure:
    """A figure on its own Agg canvas (``kwargs``: of :class:`~matplotlib.figure.Figure`,
    e.g. ``figsize``), independent of pyplot and of the current backend."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


#: Height of a line of text at the foot of a figure (a note, the provenance footer) [in].
FOOT_LINE_IN = 0.12
#: Space below the lowest line at the foot of a figure [in].
FOOT_PAD_IN = 0.03


def save_figure(fig: Figure, path: Path, dpi: int = 120, *, notes: Sequence[str] = ()) -> Figure:
    """Lay out ``fig``, with ``notes`` (lines such as a spectrum's Welch settings) and
    the run's provenance footer at its foot, and write it to ``path`` with its Agg
    canvas (atomically); return it (for checks of its texts and limits).

    The foot lines get their own strip below the axes (the layout keeps out of it); a
    title wider than the room the layout leaves it is broken into lines and the layout
    made again. The layout is made once at ``dpi`` and the figure then drawn once with
    it (a figure without a layout engine gets ``tight_layout``).
    """
    from orchestrator.analysis.provenance import current_footer

    footer = current_footer()  # the run's provenance line (analysis.provenance)
    lines = [*notes, *([footer] if footer else [])]
    height = fig.get_figheight()
    for i, text in enumerate(reversed(lines)):  # the footer lowest
        y = (FOOT_PAD_IN + i * FOOT_LINE_IN) / height
        fig.text(0.005, y, text, fontsize=6, color="0.35", ha="left", va="bottom")
    bottom = (FOOT_PAD_IN + len(lines) * FOOT_LINE_IN) / height if lines else 0.0
    _literal_texts(fig)
    _unicode_log_labels(fig)
    fig.set_dpi(dpi)  # the layout at the resolution written
    _wrap_titles(fig)
    engine = fig.get_layout_engine()
    if engine is None:
        fig.tight_layout(rect=(0, bottom, 1, 1) if lines else None)
        _write_png(fig, path, dpi)
        return fig
    if lines:  # (left, bottom, width, height) of the layout's part of the figure
        engine.set(rect=(0, bottom, 1, 1 - bottom))
    fig.draw_without_rendering()
    for _ in range(2):  # a title broken into lines: the layout again
        if not _wrap_titles(fig, laid_out=True):
            break
        fig.draw_without_rendering()
    fig.set_layout_engine("none")  # drawn as laid out (savefig would lay it out again)
    try:
        _write_png(fig, path, dpi)
    finally:
        fig.set_layout_engine(engine)
    return fig


def _literal_texts(fig: Figure) -> None:
    """Show the texts this project sets (titles, axis labels, legends, notes, footers,
    annotations) as written: a run's name or a column like ``cost_$5$`` is never read as
    matplotlib mathtext (an unbalanced ``$`` would fail the drawing, a balanced pair
    would be typeset). The tick labels, which matplotlib's formatters write in mathtext,
    keep it."""
    texts = [*fig.texts]
    if fig._suptitle is not None:
        texts.append(fig._suptitle)
    legends = [*fig.legends]
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        texts += ax.texts
        if ax.get_legend() is not None:
            legends.append(ax.get_legend())
    for legend in legends:
        texts += [*legend.get_texts(), legend.get_title()]
    for t in texts:
        t.set_parse_math(False)


def _write_png(fig: Figure, path: Path, dpi: int) -> None:
    """Draw ``fig`` into ``path`` (its suffix the format) atomically."""
    from orchestrator.analysis.results import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=Path(path).suffix.lstrip(".") or "png")


#: Superscript characters of the exponent digits and sign (for UnicodeLogFormatter).
_SUPERSCRIPT = {
    "0": "\u2070",
    "1": "\u00b9",
    "2": "\u00b2",
    "3": "\u00b3",
    "4": "\u2074",
    "5": "\u2075",
    "6": "\u2076",
    "7": "\u2077",
    "8": "\u2078",
    "9": "\u2079",
    "-": "\u207b",
}


class UnicodeLogFormatter(LogFormatterSciNotation):
    """Matplotlib's log-axis labels (``10^-4``, ``2x10^3`` where it labels them) written
    with Unicode superscripts instead of mathtext: the same labels without building
    matplotlib's mathtext parser (about 0.3 s in every process that draws a log axis)."""

    def __call__(self, x: float, pos: int | None = None) -> str:
        label = super().__call__(x, pos)
        if not label.startswith("$"):
            return label
        body = label.removeprefix("$\\mathdefault{").removesuffix("}$")
        body = re.sub(
            r"\^\{([-0-9]+)\}", lambda m: "".join(_SUPERSCRIPT[c] for c in m.group(1)), body
        )
        return body.replace("\\times", "\u00d7")


def _unicode_log_labels(fig: Figure) -> None:
    """Give every log axis of ``fig`` labelled by matplotlib's default formatter the
    same labels through :class:`UnicodeLogFormatter`."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() != "log":
                continue
            for get, put in (
                (axis.get_major_formatter, axis.set_major_formatter),
                (axis.get_minor_formatter, axis.set_minor_formatter),
            ):
                f = get()
                if type(f) is LogFormatterSciNotation:
                    put(
                        UnicodeLogFormatter(
                            base=f._base,
                            labelOnlyBase=f.labelOnlyBase,
                            minor_thresholds=f.minor_thresholds,
                            linthresh=f._linthresh,
                        )
                    )


def _titles(fig: Figure) -> list[Any]:
    titles = [fig._suptitle] if fig._suptitle is not None else []
    for ax in fig.axes:
        if ax.get_visible():
            titles += [ax.title, ax._left_title, ax._right_title]
    return [t for t in titles if t.get_text() and "\n" not in t.get_text()]


def _wrap_titles(fig: Figure, *, laid_out: bool = False) -> bool:
    """Break titles wider than their room (a run name with overrides can be long) into
    lines at word boundaries, so that no title runs off the figure; return whether one
    was broken.

    Before the layout (``laid_out`` false) the room of an axes title is its axes' width
    (less the legends beside it, which the layout will make room for); after it, the
    width it can take without leaving the figure from where it is anchored."""
    renderer = fig.canvas.get_renderer()
    fig_w = fig.bbox.width
    broken = False
    for t in _titles(fig):
        text = t.get_text()
        width = t.get_window_extent(renderer).width
        if t is fig._suptitle:
            room = 0.96 * fig_w
        elif not laid_out:
            ax, beside = t.axes, 0.0
            if ax.get_legend() is not None:
                e = ax.get_legend().get_window_extent(renderer)
                beside = e.width if e.x0 >= ax.bbox.x1 - 1 else 0.0
            room = 0.96 * min(fig_w, 1.1 * ax.bbox.width - beside)
        else:
            x0, x1 = t.axes.bbox.x0, t.axes.bbox.x1
            if t.get_ha() == "left":
                room = 0.98 * (fig_w - x0)
            elif t.get_ha() == "right":
                room = 0.98 * x1
            else:
                room = 0.98 * 2.0 * min(0.5 * (x0 + x1), fig_w - 0.5 * (x0 + x1))
        if width > room:
            t.set_text(wrap_title(text, max(20, int(len(text) * room / width))))
            broken = True
    return broken


def wrap_title(text: str, chars: int) -> str:
    """``text`` in as few lines of at most ``chars`` characters as it needs, as even as
    they can be, broken after a space or a ``+`` (a run name joins its overrides with
    ``+``) and inside a word only if a word is longer than ``chars``."""
    pieces = [p for p in re.split(r"(?<=[ +])", text) if p]

    def fill(width: int) -> tuple[list[str], bool]:
        lines = [""]
        for p in pieces:
            if lines[-1] and len(lines[-1] + p.rstrip()) > width:
                lines.append("")
            lines[-1] += p
        out, split = [], False
        for line in lines:
            line = line.rstrip()
            if len(line) > width:  # a word longer than the line
                out += textwrap.wrap(line, width)
                split = True
            else:
                out.append(line)
        return out, split

    widest, split = fill(chars)
    for width in range(max(1, -(-len(text) // len(widest))), chars):
        lines, s = fill(width)
        if len(lines) <= len(widest) and (split or not s):
            return "\n".join(lines)
    return "\n".join(widest)


#: A signal whose largest absolute deviation from its mean stays below this is drawn as
#: "no motion" instead of as numerical noise (1e-17 m of an unforced DOF) [signal unit].
NO_MOTION = 1e-9
#: Decades of PSD shown below the largest value of a spectrum figure [-].
PSD_DECADES = 8.0


def _is_envelope(t: np.ndarray) -> bool:
    """Whether ``t`` is that of a min/max envelope (every bin centre twice)."""
    return len(t) >= 2 and len(t) % 2 == 0 and bool(np.all(t[0::2] == t[1::2]))


def _draw(ax, t: np.ndarray, x: np.ndarray, color: str, label: str, lw: float = 0.8) -> None:
    """A line, or for an envelope the band between the bins' minima and maxima."""
    if _is_envelope(t):
        tc, lo, hi = t[0::2], x[0::2], x[1::2]
        ax.fill_between(tc, lo, hi, color=color, alpha=0.35, lw=0)
        ax.plot(tc, lo, lw=0.5, color=color, label=label)
        ax.plot(tc, hi, lw=0.5, color=color)
    else:
        ax.plot(t, x, lw=lw, color=color, label=label)


def _no_motion(x: np.ndarray) -> bool:
    x = np.asarray(x, dtype=float)
    return len(x) == 0 or float(np.nanmax(np.abs(x - np.nanmean(x)))) < NO_MOTION


def plot_kite_path(
    path: Path,
    series: Sequence[tuple[str, np.ndarray, np.ndarray]],
    targets: Sequence[tuple[str, np.ndarray]] = (),
    title: str = "",
) -> Figure:
    """Kite path(s) in the (phi, theta) plane with target points, in radians (the unit of
    the scenario's angles, so that target points can be read off the figure).

    ``series``: (label, phi [rad], theta [rad]); ``targets``: (label, (n, 2) array of
    (theta, phi) target points [rad]).
    """
    fig = new_figure(figsize=(7, 4.5))
    ax = fig.subplots()
    for i, (label, phi, theta) in enumerate(series):
        ax.plot(phi, theta, lw=0.8, color=f"C{i}", label=label)
    markers = "*o^s"
    for i, (label, pts) in enumerate(targets):
        pts = np.atleast_2d(pts)
        ax.plot(
            pts[:, 1],
            pts[:, 0],
            markers[i % 4],
            ms=10,
            color=f"C{i}",
            mec="k",
            label=label,
        )
    ax.set_xlabel("azimuth phi [rad]")
    ax.set_ylabel("elevation theta [rad]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_aspect("equal", adjustable="datalim")
    return save_figure(fig, path)


def plot_time_series(
    path: Path,
    t: np.ndarray,
    signals: Mapping[str, np.ndarray],
    ylabel: str,
    title: str = "",
    zoom_s: tuple[float, float] | None = None,
    whole: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    *,
    window_s: tuple[float, float] | None = None,
    separate: Mapping[str, str] | None = None,
) -> Figure:
    """Signals over time; with ``zoom_s`` a second column (or row) shows that interval.

    ``whole``: label -> (t, x) drawn in the whole-run panel instead of ``(t, signals)``,
    e.g. the min/max envelopes of a streamed run (:mod:`orchestrator.analysis.stream`).
    A line of more than ``2 ENVELOPE_BINS`` samples is drawn as the band between its
    per-bin minima and maxima (the same picture at the figure's resolution).
    ``window_s``: the steady window, shaded in the whole-run panel. ``separate``: label
    -> y-axis label; each signal gets its own row (so a small one is not hidden under a
    large one) and ``ylabel`` is unused. A signal that does not move (:data:`NO_MOTION`)
    is drawn as a note, not as its numerical noise.
    """
    rows = list(signals) if separate else [None]
    ncol = 2 if zoom_s else 1
    if separate:
        row_in = 2.2 if len(rows) <= 3 else 1.5  # height of a row [in]
        fig = new_figure(figsize=(10, row_in * len(rows) + 0.6), layout="constrained")
        axes = fig.subplots(len(rows), ncol, squeeze=False, sharex="col")
    else:
        fig = new_figure(figsize=(9, 3.2 * ncol), layout="constrained")
        axes = fig.subplots(ncol, 1, squeeze=False).T
    colors = {label: f"C{i}" for i, label in enumerate(signals)}
    for r, row in enumerate(rows):
        labels = list(signals) if row is None else [row]
        for c, rng in enumerate([None, zoom_s][:ncol]):
            ax = axes[r, c]
            for label in labels:
                x = signals[label]
                if rng is None and whole is not None and label in whole:
                    tl, xl = whole[label]
                else:
                    sel = slice(None) if rng is None else (t >= rng[0]) & (t <= rng[1])
                    tl, xl = envelope(t[sel], x[sel])
                if separate and _no_motion(x):
                    ax.text(
                        0.5,
                        0.5,
                        f"no motion (|deviation| < {NO_MOTION:g})",
                        ha="center",
                        va="center",
                        transform=ax.transAxes,
                        fontsize=8,
                    )
                    if len(t):
                        ax.set_xlim(float(t[0]), float(t[-1]))
                    ax.set_yticks([])
                    continue
                _draw(ax, tl, xl, colors[label], "_nolegend_" if separate else label)
            if rng is None and window_s is not None:
                ax.axvspan(*window_s, color="0.5", alpha=0.15, lw=0, label="steady window")
            if rng is not None:
                ax.set_xlim(*rng)
            ax.set_ylabel(separate[row] if separate else ylabel, fontsize=8)
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=8)
        for c in range(ncol):
            if r == len(rows) - 1 or not separate:
                axes[r, c].set_xlabel("time [s]", fontsize=8)
    axes[0, 0].set_title(f"{title}: whole run" if zoom_s and title else title, fontsize=9)
    if zoom_s:
        span = zoom_s[1] - zoom_s[0]
        axes[0, 1].set_title(f"end of the steady window: last {span:.0f} s", fontsize=9)
    if (len(signals) > 1 and not separate) or window_s is not None:
        # beside the panel: the legend covers no data
        axes[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return save_figure(fig, path)


def _marker_label(label: str, f_hz: float) -> str:
    return f"{label} = {f_hz:.4g} Hz"


def mark_frequencies(ax, markers: Mapping[str, float]) -> None:
    """Vertical lines at the frequencies ``markers`` (label -> Hz), each with its label and
    value in the legend (so labels neither overlap nor leave the axes); equal
    frequencies (surge and sway resonance) share a line."""
    merged: dict[float, list[str]] = {}
    for label, fm in markers.items():
        if fm is None or not np.isfinite(fm) or fm <= 0:
            continue
        key = next((k for k in merged if abs(k - fm) <= 1e-3 * fm), float(fm))
        merged.setdefault(key, []).append(label)
    styles = ("--", ":", "-.", (0, (5, 2, 1, 2)))
    for i, (fm, labels) in enumerate(sorted(merged.items())):
        ax.axvline(
            fm,
            ls=styles[i % len(styles)],
            lw=1.0,
            color=f"0.{2 + 2 * (i % 3)}",
            label=_marker_label(" / ".join(labels), fm),
        )


def plot_spectra(
    path: Path,
    f: np.ndarray,
    psd: Mapping[str, np.ndarray],
    ylabel: str,
    title: str = "",
    fmax: float = 0.5,
    markers: Mapping[str, float] | None = None,
    *,
    styles: Mapping[str, Mapping[str, object]] | None = None,
    note: str = "",
) -> Figure:
    """Welch PSDs on a log scale over frequency [Hz], with vertical frequency markers.

    ``psd``: legend label -> PSD (on ``f``); ``styles``: label -> keyword arguments of
    the line (e.g. a thicker black line drawn on top for the magnitude); ``markers``:
    label -> frequency [Hz] (:func:`mark_frequencies`). The y range spans at most
    :data:`PSD_DECADES` decades below the largest value shown; the x range holds every
    marker. ``note``: a line under the axes (e.g. the Welch settings).
    """
    fig = new_figure(figsize=(9, 4.2), layout="constrained")
    ax = fig.subplots()
    marks = {k: v for k, v in (markers or {}).items() if v is not None and np.isfinite(v)}
    top = max([fmax, *(1.15 * v for v in marks.values())])
    sel = (f > 0) & (f <= top)
    peak = 0.0
    for p in psd.values():
        y = np.asarray(p)[sel]
        if y.size and np.any(y > 0):
            peak = max(peak, float(np.nanmax(y)))
    for i, (label, p) in enumerate(psd.items()):
        kw = {"lw": 0.9, "color": f"C{i}", **dict((styles or {}).get(label, {}))}
        y = np.asarray(p)[sel]
        if peak > 0:
            y = np.maximum(y, peak * 10 ** (-PSD_DECADES - 1))
        ax.semilogy(f[sel], y, label=label, **kw)
    mark_frequencies(ax, marks)
    if peak > 0:
        ax.set_ylim(peak * 10 ** (-PSD_DECADES), peak * 3)
    if np.any(sel):
        ax.set_xlim(0, top)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return save_figure(fig, path, notes=[note] if note else [])


def plot_panels_spectra(
    path: Path,
    f: np.ndarray,
    psd: Mapping[str, np.ndarray],
    ylabels: Mapping[str, str],
    title: str = "",
    fmax: float = 0.6,
    markers: Mapping[str, float] | None = None,
) -> Figure:
    """One log-scale PSD panel per signal (label -> PSD on ``f`` [Hz]; ``ylabels``: label
    -> axis label with unit); a signal without motion is a note (:data:`NO_MOTION`,
    applied to the PSD's integral)."""
    n = len(psd)
    ncol = 2
    nrow = (n + 1) // ncol
    fig = new_figure(figsize=(10, 2.5 * nrow + 0.8), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False)
    sel = (f > 0) & (f <= fmax)
    for ax, (label, p) in zip(axes.T.ravel(), psd.items(), strict=False):
        y = np.asarray(p)[sel]
        variance = float(np.trapezoid(p, f)) if len(f) > 1 else 0.0
        ax.set_title(label, fontsize=9)
        ax.set_xlim(0, fmax)
        ax.set_xlabel("frequency [Hz]", fontsize=8)
        ax.set_ylabel(ylabels[label], fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if not y.size or variance < NO_MOTION**2 or not np.any(y > 0):
            ax.text(
                0.5,
                0.5,
                "no motion in this DOF",
                ha="center",
                va="center",
                transform=ax.transAxes,
                fontsize=8,
            )
            ax.set_yticks([])
            continue
        peak = float(np.nanmax(y))
        ax.semilogy(f[sel], np.maximum(y, peak * 10 ** (-PSD_DECADES - 1)), lw=0.8)
        ax.set_ylim(peak * 10 ** (-PSD_DECADES), peak * 3)
        mark_frequencies(ax, markers or {})
    for ax in axes.T.ravel()[n:]:
        ax.set_visible(False)
    if markers:  # the markers' legend, from the first panel that drew them
        drawn = [a.get_legend_handles_labels() for a in axes.T.ravel() if a.lines]
        handles, labels = drawn[0] if drawn else ([], [])
        if handles:
            fig.legend(handles, labels, loc="outside lower center", fontsize=7, ncols=3)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi=100)


def plot_onshore_table(
    path: Path,
    rows: Sequence[dict],
    force_targets: dict[float, tuple[float, float, float]],
    frequency_targets: Sequence[tuple[float, float]],
    tolerances: dict[str, float],
    title: str = "",
) -> Figure:
    """The onshore length table against target values, with the tolerance bands.

    ``rows``: table rows with ``tether_length_m``, ``tether_force_mean_kN``,
    ``tether_force_peaks_mean_kN``, ``tether_force_delta_kN``, ``f_traj_hz``;
    ``force_targets``: L [m] -> (F_mean, Peaks_mean, Delta_F) [kN];
    ``frequency_targets``: (L [m], f_traj [Hz]); ``tolerances``: relative, by column.
    """
    fig = new_figure(figsize=(10, 4.2))
    ax_f, ax_d, ax_hz = fig.subplots(1, 3)
    L = np.array([r["tether_length_m"] for r in rows])
    tl = np.array(sorted(force_targets))
    tv = np.array([force_targets[x] for x in tl])
    for j, (col, label, ax, color) in enumerate(
        (
            ("tether_force_mean_kN", "F_mean", ax_f, "C0"),
            ("tether_force_peaks_mean_kN", "Peaks_mean", ax_f, "C1"),
            ("tether_force_delta_kN", "Delta_F", ax_d, "C2"),
        )
    ):
        tol = tolerances[col]
        ax.fill_between(tl, tv[:, j] * (1 - tol), tv[:, j] * (1 + tol), color=color, alpha=0.15)
        ax.plot(tl, tv[:, j], "s--", color=color, mfc="none", label=f"{label} paper (+-{tol:.0%})")
        ax.plot(L, [r[col] for r in rows], "o-", color=color, label=f"{label} model")
    ax_f.set_ylabel("tether force [kN]")
    ax_d.set_ylabel("Delta_F = Peaks_mean - F_mean [kN]")
    ax_d.set_ylim(bottom=0)
    ax_hz.plot(L, [r["f_traj_hz"] for r in rows], "o-", color="C3", label="f_traj model")
    fl = np.array([t[0] for t in frequency_targets])
    fv = np.array([t[1] for t in frequency_targets])
    tol = tolerances["f_traj_hz"]
    ax_hz.errorbar(
        fl,
        fv,
        yerr=tol * fv,
        fmt="s",
        color="k",
        mfc="none",
        capsize=4,
        label=f"f_traj paper (+-{tol:.0%})",
    )
    ax_hz.set_ylabel("figure-eight frequency [Hz]")
    for ax in (ax_f, ax_d, ax_hz):
        ax.set_xlabel("tether length L [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def plot_overlaid(
    path: Path,
    panels: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    xlabel: str,
    *,
    title: str = "",
    log_y: bool = False,
    markers: Mapping[str, float] | None = None,
    xmax: float | None = None,
) -> Figure:
    """Runs overlaid, one panel per quantity: ``panels``: y-axis label (with its unit)
    -> run label -> (x, y). ``log_y``: spectra (a log y axis over at most
    :data:`PSD_DECADES` decades, shown from 0 to ``xmax``); ``markers``: vertical lines
    (label -> x, e.g. Hz)."""
    n = max(1, len(panels))
    fig = new_figure(figsize=(10, 2.6 * n + 0.8), layout="constrained")
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    for ax, (ylabel, runs) in zip(axes, panels.items(), strict=False):
        peak = 0.0
        for i, (label, (x, y)) in enumerate(runs.items()):
            x, y = np.asarray(x), np.asarray(y)
            if log_y:
                keep = (x > 0) & (x <= (xmax if xmax is not None else np.inf))
                x, y = x[keep], y[keep]
                peak = max(peak, float(np.nanmax(y))) if y.size else peak
                ax.semilogy(x, np.maximum(y, 1e-300), lw=0.9, color=f"C{i}", label=label)
            else:
                xe, ye = envelope(x, y)
                _draw(ax, xe, ye, f"C{i}", label)
        if log_y and peak > 0:
            ax.set_ylim(peak * 10 ** (-PSD_DECADES), peak * 3)
        if xmax is not None:
            ax.set_xlim(0, xmax)
        if markers:
            mark_frequencies(ax, markers)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.tick_params(labelsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[0].set_title(title, fontsize=10)
    return save_figure(fig, path)


def plot_bode_with_spectrum(
    path: Path,
    f_hz: np.ndarray,
    gain_m_per_n: np.ndarray,
    pair: str,
    f_psd_hz: np.ndarray,
    psd_kn2_hz: np.ndarray,
    force: str,
    *,
    title: str = "",
) -> Figure:
    """A Bode magnitude ``|pair|`` [m/N] over ``f_hz`` with the PSD of the tether force
    component ``force`` [kN^2/Hz] on a second axis (the part inside the Bode range); the
    legend sits beside the axes, so it covers neither the title nor the curves."""
    fig = new_figure(figsize=(9.5, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.loglog(f_hz, gain_m_per_n, label=f"|{pair}| (BEM) [m/N]")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|H| [m/N]")
    ax2 = ax.twinx()
    m = (f_psd_hz >= f_hz[0]) & (f_psd_hz <= f_hz[-1]) & (psd_kn2_hz > 0)
    ax2.loglog(f_psd_hz[m], psd_kn2_hz[m], color="C1", lw=0.8, label=f"PSD of {force} [kN^2/Hz]")
    ax2.set_ylabel(f"PSD of {force} [kN^2/Hz]")
    if np.any(m):
        peak = float(psd_kn2_hz[m].max())
        ax2.set_ylim(peak * 10 ** (-PSD_DECADES), peak * 3)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    fig.legend(h1 + h2, l1 + l2, fontsize=8, loc="outside lower center", ncols=2)
    return save_figure(fig, path)


def plot_sweep(
    path: Path,
    rows: Sequence[Mapping[str, object]],
    swept: Sequence[str],
    metrics: Sequence[str],
    units: Mapping[str, str],
    *,
    title: str = "",
) -> Figure:
    """A sweep's metrics against its first swept key (``swept[0]``), one panel per
    metric, one line per combination of the other swept keys; ``rows``: the table's
    rows (override values and metrics; a non-numeric metric value, e.g. of a failed
    case, is left out). A non-numeric swept value (a planner name) is placed on a
    categorical axis."""
    x_key, others = swept[0], list(swept[1:])

    def num(v: object) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool)

    xs = [r.get(x_key, "") for r in rows]
    categorical = not all(num(v) for v in xs)
    cats = list(dict.fromkeys(str(v) for v in xs))
    groups: dict[str, list[Mapping[str, object]]] = {}
    for r in rows:
        label = ", ".join(f"{k}={r.get(k, '') or '(base)'}" for k in others) or "cases"
        groups.setdefault(label, []).append(r)
    n = len(metrics)
    ncol = min(3, n)
    nrow = (n + ncol - 1) // ncol
    fig = new_figure(figsize=(4.2 * ncol + 1.5, 3.0 * nrow + 0.6), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, m in zip(axes, metrics, strict=False):
        for i, (label, rs) in enumerate(groups.items()):
            pts = [
                (cats.index(str(r.get(x_key))) if categorical else float(r[x_key]), float(r[m]))
                for r in rs
                if num(r.get(m)) and np.isfinite(float(r[m]))
            ]
            if not pts:
                continue
            pts.sort()
            ax.plot(*zip(*pts, strict=True), "o-", ms=4, lw=1.0, color=f"C{i}", label=label)
        if categorical:
            ax.set_xticks(range(len(cats)), cats, fontsize=7)
        ax.set_xlabel(f"{x_key} [{column_unit_of(x_key)}]", fontsize=8)
        wrapped = textwrap.wrap(m.replace(".", ". "), 45)  # break long dotted keys at dots
        ax.set_title("\n".join(wrapped).replace(". ", "."), fontsize=8)
        ax.set_ylabel(f"{m.rsplit('.', 1)[-1]} [{units.get(m, '-')}]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    if len(groups) > 1:
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", fontsize=7, ncols=2)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def column_unit_of(key: str) -> str:
    """The unit a (dotted) parameter or column name carries as its suffix, or ``-``."""
    from orchestrator.analysis.results import column_unit

    last = key.rsplit(".", 1)[-1]
    return "Hz" if last.endswith("_hz") else column_unit(last)
