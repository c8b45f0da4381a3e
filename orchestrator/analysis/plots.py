"""Plots of recorded runs (PNG files).

The figures are plain :class:`matplotlib.figure.Figure` objects drawn on an Agg canvas:
no pyplot state and no backend switch, so importing or calling this module never changes
the backend of the caller (a notebook keeps its own) and works under any backend.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from orchestrator.analysis.metrics import spectrum
from orchestrator.analysis.stream import envelope


def new_figure(**kwargs) -> Figure:
    """A figure on its own Agg canvas (``kwargs``: of :class:`~matplotlib.figure.Figure`,
    e.g. ``figsize``), independent of pyplot and of the current backend."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: Path, dpi: int = 120) -> None:
    """Lay out ``fig`` and write it to ``path`` with its Agg canvas (atomically)."""
    from orchestrator.analysis.provenance import current_footer
    from orchestrator.analysis.results import atomic_path

    footer = current_footer()  # the run's provenance line (analysis.provenance)
    if footer:
        fig.text(0.005, 0.003, footer, fontsize=6, color="0.35", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.025, 1, 1) if footer else None)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=Path(path).suffix.lstrip(".") or "png")


def plot_kite_path(
    path: Path,
    series: Sequence[tuple[str, np.ndarray, np.ndarray]],
    targets: Sequence[tuple[str, np.ndarray]] = (),
    title: str = "",
) -> None:
    """Kite path(s) in the (phi, theta) plane with target points.

    ``series``: (label, phi [rad], theta [rad]); ``targets``: (label, (n, 2) array of
    (theta, phi) target points [rad]).
    """
    fig = new_figure(figsize=(7, 4.5))
    ax = fig.subplots()
    for i, (label, phi, theta) in enumerate(series):
        ax.plot(np.degrees(phi), np.degrees(theta), lw=0.8, color=f"C{i}", label=label)
    markers = "*o^s"
    for i, (label, pts) in enumerate(targets):
        pts = np.atleast_2d(pts)
        ax.plot(
            np.degrees(pts[:, 1]),
            np.degrees(pts[:, 0]),
            markers[i % 4],
            ms=10,
            color=f"C{i}",
            mec="k",
            label=label,
        )
    ax.set_xlabel("azimuth phi [deg]")
    ax.set_ylabel("elevation theta [deg]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_aspect("equal", adjustable="datalim")
    save_figure(fig, path)


def plot_time_series(
    path: Path,
    t: np.ndarray,
    signals: Mapping[str, np.ndarray],
    ylabel: str,
    title: str = "",
    zoom_s: tuple[float, float] | None = None,
    whole: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
) -> None:
    """Signals over time; with ``zoom_s`` a second panel shows that interval.

    ``whole``: label -> (t, x) drawn in the first panel instead of ``(t, signals)``, e.g.
    the min/max envelopes of a streamed run (:mod:`orchestrator.analysis.stream`). A line
    of more than ``2 ENVELOPE_BINS`` samples is drawn through its min/max envelope (the
    same picture at the figure's resolution); the legend has a fixed place.
    """
    n = 2 if zoom_s else 1
    fig = new_figure(figsize=(9, 3.2 * n))
    axes = fig.subplots(n, 1, squeeze=False)
    for ax, rng in zip(axes[:, 0], [None, zoom_s][:n], strict=True):
        if rng is None and whole is not None:
            lines = dict(whole)
        else:
            sel = slice(None) if rng is None else (t >= rng[0]) & (t <= rng[1])
            lines = {label: envelope(t[sel], x[sel]) for label, x in signals.items()}
        for label, (tl, xl) in lines.items():
            ax.plot(tl, xl, lw=0.8, label=label)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_title(title)
    if len(signals) > 1:
        axes[0, 0].legend(fontsize=8, loc="upper right")
    save_figure(fig, path)


def plot_spectra(
    path: Path,
    t: np.ndarray,
    signals: Mapping[str, np.ndarray],
    ylabel: str,
    title: str = "",
    fmax: float = 0.5,
    markers: Mapping[str, float] | None = None,
) -> None:
    """Welch PSDs of the signals on a log scale, with optional vertical frequency markers."""
    fig = new_figure(figsize=(8, 4))
    ax = fig.subplots()
    for label, x in signals.items():
        f, p = spectrum(t, x, segment_s=min(2000.0, (t[-1] - t[0]) / 2))
        sel = (f > 0) & (f <= fmax)
        ax.semilogy(f[sel], p[sel], lw=0.9, label=label)
    for label, fm in (markers or {}).items():
        ax.axvline(fm, ls="--", lw=0.8, color="k")
        ax.text(fm, ax.get_ylim()[1], f" {label}", va="top", fontsize=8)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    save_figure(fig, path)


def plot_onshore_table(
    path: Path,
    rows: Sequence[dict],
    force_targets: dict[float, tuple[float, float, float]],
    frequency_targets: Sequence[tuple[float, float]],
    tolerances: dict[str, float],
    title: str = "",
) -> None:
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
    save_figure(fig, path)
