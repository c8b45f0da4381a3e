"""Metrics (docs/model.md, metrics), computed only from recorded time series.

All functions take plain arrays (time [s] and signals) so they apply equally to onshore,
platform and coupled runs. The steady window starts at the first azimuth zero
up-crossing after the transient and spans an integer number of figure-eights.

Definitions (documented once, here):

* figure-eight: the interval between two consecutive zero up-crossings of the azimuth
  phi (the kite crosses phi = 0 towards +phi once per figure-eight); crossing times are
  interpolated linearly between samples.
* ``f_traj``: number of figure-eights in the window divided by its duration; cross-checked
  with the dominant peak of the Welch spectrum of F_y (the lateral force oscillates once
  per figure-eight).
* tether-force peaks: local maxima of |F| found with ``scipy.signal.find_peaks`` with a
  minimum distance of 0.3 / f_traj and a prominence of ``peak_prominence`` times the
  force range in the window, so wave ripple does not count as a kite peak.
* ``F_y,peak``: mean over the figure-eights of the per-cycle maximum of |F_y|; the same
  definition for the sway peak ``y_P,peak`` (of |y_P - mean(y_P)|) gives
  ``eta = y_P,peak / F_y,peak`` [m/kN].
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SteadyWindow:
    """An integer number of figure-eights after the transient."""

    crossings_s: np.ndarray  # interpolated up-crossing times bounding each figure-eight [s]
    i0: int  # first sample index in the window
    i1: int  # one past the last sample index

    @property
    def n_cycles(self) -> int:
        return len(self.crossings_s) - 1

    @property
    def start_s(self) -> float:
        return float(self.crossings_s[0])

    @property
    def end_s(self) -> float:
        return float(self.crossings_s[-1])


def up_crossings(t: np.ndarray, phi: np.ndarray, after_s: float = 0.0) -> np.ndarray:
    """Times of zero up-crossings of ``phi`` at or after ``after_s`` [s] (interpolated)."""
    i = np.flatnonzero((phi[:-1] < 0.0) & (phi[1:] >= 0.0))
    frac = -phi[i] / (phi[i + 1] - phi[i])
    tc = t[i] + frac * (t[i + 1] - t[i])
    return tc[tc >= after_s]


def steady_window(
    t: np.ndarray, phi: np.ndarray, transient_s: float, max_cycles: int | None = None
) -> SteadyWindow:
    """The steady window: from the first up-crossing after the transient, whole cycles.

    Raises
    ------
    ValueError
        If fewer than two up-crossings follow the transient.
    """
    tc = up_crossings(t, phi, transient_s)
    if len(tc) < 2:
        raise ValueError(
            f"fewer than one complete figure-eight after the transient of {transient_s} s "
            f"(run of {t[-1] - t[0]:.0f} s)"
        )
    if max_cycles is not None:
        tc = tc[: max_cycles + 1]
    i0 = int(np.searchsorted(t, tc[0]))
    i1 = int(np.searchsorted(t, tc[-1]))
    return SteadyWindow(tc, i0, i1)


def cycle_maxima(t: np.ndarray, x: np.ndarray, window: SteadyWindow) -> np.ndarray:
    """Per-figure-eight maximum of ``x`` over the window's cycles."""
    edges = np.searchsorted(t, window.crossings_s)
    return np.array([x[a:b].max() for a, b in itertools.pairwise(edges)])


def spectrum(t: np.ndarray, x: np.ndarray, segment_s: float | None = None):
    """One-sided Welch power spectral density of ``x`` (mean removed).

    Returns ``(f [Hz], psd [unit^2/Hz])``. ``segment_s`` defaults to a quarter of the record.
    """
    dt = float(t[1] - t[0])
    n = len(x)
    nper = max(16, n // 4) if segment_s is None else min(n, max(16, round(segment_s / dt)))
    from scipy import signal  # (scipy.signal loaded only when used)

    f, p = signal.welch(x - np.mean(x), fs=1.0 / dt, nperseg=nper, detrend="constant")
    return f, p


def dominant_frequency(t: np.ndarray, x: np.ndarray, fmin: float = 1e-3) -> float:
    """Frequency of the largest Welch PSD peak of ``x`` above ``fmin`` [Hz]."""
    duration = t[-1] - t[0]
    f, p = spectrum(t, x, segment_s=duration / 2.0)
    sel = f >= fmin
    return float(f[sel][np.argmax(p[sel])])


def tether_force_metrics(
    t: np.ndarray,
    force: np.ndarray,
    force_y: np.ndarray,
    phi: np.ndarray,
    *,
    transient_s: float,
    max_cycles: int | None = None,
    peak_prominence: float = 0.25,
) -> dict[str, float]:
    """Tether-force statistics (docs/model.md, metrics) over the steady window.

    Parameters
    ----------
    t : (n,) ndarray
        Time [s], uniformly sampled.
    force, force_y : (n,) ndarray
        Tether force magnitude and its y component [N].
    phi : (n,) ndarray
        Kite azimuth [rad].
    transient_s : float
        Start-up transient excluded [s].
    max_cycles : int, optional
        Use at most this many figure-eights.
    peak_prominence : float
        Minimum peak prominence as a fraction of the force range in the window [-].

    Returns
    -------
    dict
        Keys with units: ``f_traj_hz``, ``f_traj_spectral_hz``, ``n_figure_eights``,
        ``tether_force_mean_kN``, ``tether_force_peaks_mean_kN``, ``tether_force_delta_kN``,
        ``tether_force_peaks_std_kN``, ``tether_force_y_peak_kN``, ``tether_force_max_kN``,
        ``n_force_peaks``, ``window_start_s``, ``window_end_s``.
    """
    w = steady_window(t, phi, transient_s, max_cycles)
    f_traj = w.n_cycles / (w.end_s - w.start_s)
    ts, fs, fys = t[w.i0 : w.i1], force[w.i0 : w.i1], force_y[w.i0 : w.i1]
    dt = float(t[1] - t[0])
    distance = max(1, int(0.3 / f_traj / dt))
    prominence = peak_prominence * float(fs.max() - fs.min())
    from scipy import signal

    peaks, _ = signal.find_peaks(fs, distance=distance, prominence=max(prominence, 1e-9))
    peak_values = fs[peaks] if len(peaks) else np.array([fs.max()])
    f_mean = float(fs.mean())
    fy_peak = float(cycle_maxima(t, np.abs(force_y), w).mean())
    return {
        "f_traj_hz": f_traj,
        "f_traj_spectral_hz": dominant_frequency(ts, fys, fmin=0.25 * f_traj),
        "n_figure_eights": w.n_cycles,
        "tether_force_mean_kN": f_mean / 1e3,
        "tether_force_peaks_mean_kN": float(peak_values.mean()) / 1e3,
        "tether_force_delta_kN": (float(peak_values.mean()) - f_mean) / 1e3,
        "tether_force_peaks_std_kN": float(peak_values.std()) / 1e3,
        "tether_force_y_peak_kN": fy_peak / 1e3,
        "tether_force_max_kN": float(fs.max()) / 1e3,
        "n_force_peaks": len(peaks),
        "window_start_s": w.start_s,
        "window_end_s": w.end_s,
    }


def is_up_loop(
    theta_dot: np.ndarray,
    phi: np.ndarray,
    t: np.ndarray,
    transient_s: float,
    *,
    later: tuple[int, bool] = (0, True),
) -> bool:
    """True if the kite descends through the middle (theta_dot < 0 at every phi = 0 crossing).

    ``later``: for samples that follow these ones (not held in memory), the number of
    sign changes of phi among them and whether theta_dot < 0 at every one
    (:class:`orchestrator.analysis.stream.RunDigest`).
    """
    sel = t >= transient_s
    th_dot, ph = theta_dot[sel], phi[sel]
    i = np.flatnonzero(np.sign(ph[:-1]) != np.sign(ph[1:]))
    n_later, later_descending = later
    return bool(len(i) + n_later > 0 and np.all(th_dot[i] < 0.0) and later_descending)
