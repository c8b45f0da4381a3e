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
* mooring load: the mean, standard deviation and maximum of the horizontal magnitude
  sqrt(F_x^2 + F_y^2) of the mooring force on the platform and the standard deviation of
  its vertical component, the force counted from the still-water equilibrium
  (:func:`mooring_force_metrics`).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
    The estimate uses :data:`WELCH` (Hann windows, half-overlapping segments).
    """
    dt = float(t[1] - t[0])
    n = len(x)
    nper = max(16, n // 4) if segment_s is None else min(n, max(16, round(segment_s / dt)))
    from scipy import signal  # (scipy.signal loaded only when used)

    f, p = signal.welch(
        x - np.mean(x),
        fs=1.0 / dt,
        window=WELCH.window,
        nperseg=nper,
        noverlap=round(WELCH.overlap * nper),
        detrend=WELCH.detrend,
    )
    return f, p


@dataclass(frozen=True)
class WelchSettings:
    """How the spectra of a run are estimated (saved with every spectrum file).

    ``scipy.signal.welch`` on the signal minus its mean: segments of ``segment_s``
    seconds, capped at ``max_fraction`` of the record (so at least two segments are
    averaged), each with a ``window`` taper and ``detrend`` removed, successive
    segments overlapping by ``overlap``; one-sided PSD in unit^2/Hz.
    """

    segment_s: float = 2000.0  # segment length, at most max_fraction of the record [s]
    max_fraction: float = 0.5  # longest segment as a fraction of the record [-]
    window: str = "hann"  # taper of each segment
    overlap: float = 0.5  # overlap of successive segments [-]
    detrend: str = "constant"  # removed from each segment

    def segment_for(self, duration_s: float) -> float:
        """The segment length used on a record of ``duration_s`` [s]."""
        return float(min(self.segment_s, self.max_fraction * duration_s))

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


#: The Welch settings of every spectrum a run writes (figures, spectrum files, band
#: variances).
WELCH = WelchSettings()

#: Frequency bands of the band variances, as multiples of the band's reference
#: frequency: the trajectory band around f_traj (the figure-eight frequency and its
#: second harmonic, at which |F| peaks twice per figure-eight), the wave band around the
#: wave peak frequency 1 / T_p [-].
TRAJECTORY_BAND = (0.5, 2.5)
WAVE_BAND = (0.5, 2.0)


def run_spectra(
    t: np.ndarray,
    signals: Mapping[str, np.ndarray],
    welch: WelchSettings = WELCH,
) -> tuple[np.ndarray, dict[str, np.ndarray], float]:
    """Welch PSDs of ``signals`` over ``t`` with ``welch``: ``(f [Hz], {name: psd},
    segment_s)`` (each psd in the signal's unit^2/Hz)."""
    seg = welch.segment_for(float(t[-1] - t[0]))
    psd: dict[str, np.ndarray] = {}
    f = np.zeros(0)
    for name, x in signals.items():
        f, psd[name] = spectrum(t, np.asarray(x, dtype=float), segment_s=seg)
    return f, psd, seg


def band_variance(f: np.ndarray, psd: np.ndarray, band_hz: tuple[float, float]) -> float:
    """Variance of a signal in the frequency band ``band_hz`` [Hz]: the integral of its
    one-sided PSD over the band (trapezoidal, band edges interpolated) [unit^2]."""
    lo, hi = float(band_hz[0]), float(band_hz[1])
    if not hi > lo or len(f) < 2:
        return 0.0
    lo, hi = max(lo, float(f[0])), min(hi, float(f[-1]))
    if not hi > lo:
        return 0.0
    inner = (f > lo) & (f < hi)
    ff = np.concatenate([[lo], f[inner], [hi]])
    pp = np.concatenate([[np.interp(lo, f, psd)], psd[inner], [np.interp(hi, f, psd)]])
    return float(np.trapezoid(pp, ff))


def spectral_bands(f_traj_hz: float | None, wave_peak_hz: float | None) -> dict[str, list[float]]:
    """The bands of the band variances [Hz] (:data:`TRAJECTORY_BAND`, :data:`WAVE_BAND`):
    ``trajectory`` (with an ``f_traj_hz``) and ``wave`` (with a ``wave_peak_hz``)."""
    bands: dict[str, list[float]] = {}
    if f_traj_hz and np.isfinite(f_traj_hz) and f_traj_hz > 0:
        bands["trajectory"] = [TRAJECTORY_BAND[0] * f_traj_hz, TRAJECTORY_BAND[1] * f_traj_hz]
    if wave_peak_hz and np.isfinite(wave_peak_hz) and wave_peak_hz > 0:
        bands["wave"] = [WAVE_BAND[0] * wave_peak_hz, WAVE_BAND[1] * wave_peak_hz]
    return bands


def band_variances(
    f: np.ndarray, psd: Mapping[str, np.ndarray], bands: Mapping[str, Sequence[float]]
) -> dict[str, dict[str, float]]:
    """``{signal: {band: variance [unit^2]}}`` plus ``total`` (the whole spectrum)."""
    out: dict[str, dict[str, float]] = {}
    for name, p in psd.items():
        row = {b: band_variance(f, p, (lo, hi)) for b, (lo, hi) in bands.items()}
        row["total"] = band_variance(f, p, (float(f[0]), float(f[-1]))) if len(f) > 1 else 0.0
        out[name] = row
    return out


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


def mooring_force_metrics(
    force_x: np.ndarray, force_y: np.ndarray, force_z: np.ndarray | None = None
) -> dict[str, float]:
    """Statistics of the mooring lines' force on the platform over the samples given
    (its change from the still-water equilibrium, docs/model.md, mooring).

    Parameters
    ----------
    force_x, force_y : (n,) ndarray
        Horizontal components [N].
    force_z : (n,) ndarray, optional
        Vertical component [N].

    Returns
    -------
    dict
        ``mooring_force_horizontal_mean_kN``, ``mooring_force_horizontal_std_kN``,
        ``mooring_force_horizontal_max_kN`` (of the magnitude sqrt(F_x^2 + F_y^2)) and,
        with ``force_z``, ``mooring_force_z_std_kN``.
    """
    h = np.hypot(np.asarray(force_x, dtype=float), np.asarray(force_y, dtype=float)) / 1e3
    out = {
        "mooring_force_horizontal_mean_kN": float(h.mean()),
        "mooring_force_horizontal_std_kN": float(h.std()),
        "mooring_force_horizontal_max_kN": float(h.max()),
    }
    if force_z is not None:
        out["mooring_force_z_std_kN"] = float(np.std(np.asarray(force_z, dtype=float))) / 1e3
    return out


def fairlead_tension_metrics(tensions: np.ndarray) -> dict[str, Any]:
    """Statistics of the fairlead tensions of the lines over the samples given.

    Parameters
    ----------
    tensions : (n, n_lines) ndarray
        Fairlead tension of each line [N].

    Returns
    -------
    dict
        ``mooring_tension_mean_kN``, ``mooring_tension_std_kN``, ``mooring_tension_max_kN``
        and ``mooring_tension_min_kN``: one value per line (lists, line 1 first);
        ``mooring_tension_peak_kN`` and ``mooring_tension_peak_line``: the highest
        tension of any line and which (1-based).
    """
    x = np.asarray(tensions, dtype=float) / 1e3
    peak = np.unravel_index(int(np.argmax(x)), x.shape)
    return {
        "mooring_tension_mean_kN": [float(v) for v in x.mean(axis=0)],
        "mooring_tension_std_kN": [float(v) for v in x.std(axis=0)],
        "mooring_tension_max_kN": [float(v) for v in x.max(axis=0)],
        "mooring_tension_min_kN": [float(v) for v in x.min(axis=0)],
        "mooring_tension_peak_kN": float(x[peak]),
        "mooring_tension_peak_line": int(peak[1]) + 1,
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


#: Name of the frequency column of a spectrum file.
FREQUENCY_COLUMN = "frequency_Hz"


def psd_column(column: str) -> str:
    """The column of a spectrum file holding the PSD of the time-series ``column``."""
    return f"psd_{column}"


def write_spectrum_file(
    path: str | Path,
    f: np.ndarray,
    psd: Mapping[str, np.ndarray],
    units: Mapping[str, str],
    meta: Mapping[str, Any],
) -> Path:
    """Write spectra as a Parquet file: ``frequency_Hz``, then ``psd_<column>`` per
    signal, each field with its ``unit`` (``<unit>^2/Hz``) and ``description``; the file
    metadata ``spectrum`` holds ``meta`` as JSON (the Welch settings, the record used,
    the marked frequencies). Written under a temporary name and renamed."""
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from orchestrator.analysis.results import atomic_path, float64_array

    fields = [pa.field(FREQUENCY_COLUMN, pa.float64(), metadata={"unit": "Hz"})]
    arrays = [float64_array(f)]
    for col, p in psd.items():
        unit = units.get(col, "-")
        fields.append(
            pa.field(
                psd_column(col),
                pa.float64(),
                metadata={"unit": f"{unit}^2/Hz", "description": f"one-sided Welch PSD of {col}"},
            )
        )
        arrays.append(float64_array(p))
    schema = pa.schema(fields, metadata={"spectrum": json.dumps(dict(meta), default=float)})
    path = Path(path)
    with atomic_path(path) as tmp:
        pq.write_table(pa.Table.from_arrays(arrays, schema=schema), tmp)
    return path


def read_spectrum_file(path: str | Path) -> Any:
    """A spectrum file (:func:`write_spectrum_file`) as a pandas DataFrame;
    ``attrs["units"]``: column -> unit, ``attrs["spectrum"]``: its metadata (Welch
    settings ...).

    Raises
    ------
    RunFolderError
        If the file is not a readable Parquet file of float64 columns starting with
        ``frequency_Hz``, or its ``spectrum`` metadata is not a JSON object (with
        ``markers_hz``, if any, an object of frequencies in Hz).
    """
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from orchestrator.errors import RunFolderError

    path = Path(path)

    def damaged(what: str) -> RunFolderError:
        return RunFolderError(path, what[:200])

    try:
        table = pq.read_table(path)
    except (OSError, ValueError, pa.ArrowException) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise damaged(f"not a readable Parquet file ({first})") from None
    names = table.schema.names
    if not names or names[0] != FREQUENCY_COLUMN or len(set(names)) != len(names):
        raise damaged(f"expected the columns {FREQUENCY_COLUMN}, psd_<signal> ..., got {names}")
    for name, typ in zip(names, table.schema.types, strict=True):
        if typ != pa.float64():
            raise damaged(f"column {name!r} is {typ}, expected double (float64)")
    try:
        meta = json.loads((table.schema.metadata or {}).get(b"spectrum", b"{}"))
    except (ValueError, RecursionError) as exc:
        raise damaged(f"its spectrum metadata is not valid JSON ({exc})") from None
    markers = meta.get("markers_hz", {}) if isinstance(meta, dict) else None
    if not isinstance(markers, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)
        for v in markers.values()
    ):
        raise damaged("its spectrum metadata is not an object with markers_hz of frequencies")
    frame = table.to_pandas()
    frame.attrs["units"] = {
        fld.name: (fld.metadata or {}).get(b"unit", b"-").decode("utf-8", "replace")
        for fld in table.schema
    }
    frame.attrs["spectrum"] = meta
    return frame
