"""The figures and spectrum files of a run, from its records or from its saved results.

Every run kind draws its figures here, from the recorded columns (a dict column ->
array), the scenario and the run's metrics, so that a run writes them while it ends and
:func:`replot` writes the same figures again from a saved run directory
(``awe-cosim plot DIR``). Each spectrum figure has its data beside it as a Parquet file
of the same name (:func:`orchestrator.analysis.metrics.write_spectrum_file`: frequency,
PSD per signal with units, the Welch settings), and the summary holds the band
variances (:func:`spectra_summary`).

The figures of a run kind (:data:`FIGURES`):

* onshore: ``kite_path.png``, ``tether_force.png``, ``tether_force_spectrum.png``;
* coupled: those and ``platform_motions.png``, ``platform_spectra.png``;
* platform: ``motions.png``, ``motion_spectra.png``, ``wave_spectrum.png``.
* system with a winch: the pumping-cycle figures (:data:`SYSTEM_FIGURES`, drawn by
  :func:`orchestrator.analysis.cycle.cycle_plots`).

Spectra are in Hz everywhere; the platform's resonances (the magnitude peaks of its
frequency response, :func:`platform_resonances`) and the figure-eight frequency
``f_traj`` are marked with their values.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from kite_unit import ports as kite_ports
from orchestrator.analysis import metrics, plots
from orchestrator.analysis.stream import envelope
from orchestrator.units.kite import SPEC as KITE
from orchestrator.units.platform import SPEC as PLATFORM
from platform_unit import ports as platform_ports

TIME = kite_ports.OUTPUT_COLUMNS[0]
FORCE, FORCE_X, FORCE_Y, FORCE_Z = kite_ports.FORCE_COLUMNS
#: The six displacement columns of the platform (surge ... yaw).
DOF_COLUMNS = tuple(p.column for p in platform_ports.MOTION_OUTPUTS[: len(platform_ports.DOF)])
WAVE = platform_ports.WAVE_OUTPUT.column
#: The fairlead tension columns of a run with the MoorDyn lines (line 1 first).
#: (the columns of platform_unit.moordyn_mooring.tension_outputs)
TENSION_COLUMNS = tuple(f"mooring_tension_{i}_N" for i in (1, 2, 3, 4))

#: The figures each run kind writes: an onshore run the kite's, a coupled run the kite's
#: and the platform's (the figures their specs contribute), a platform run its own.
FIGURES: dict[str, tuple[str, ...]] = {
    "onshore": KITE.figures,
    "coupled": (*KITE.figures, *PLATFORM.figures),
    "platform": ("motions.png", "motion_spectra.png", "wave_spectrum.png"),
}
#: The spectrum files a run can write (``<name>.parquet`` beside ``<name>.png``).
SPECTRUM_FILES = ("tether_force_spectrum", "platform_spectra", "motion_spectra", "wave_spectrum")
#: Welch settings of the wave-elevation spectrum (shorter segments: a smooth estimate to
#: compare with the JONSWAP target).
WAVE_WELCH = metrics.WelchSettings(segment_s=200.0)


def _unit(column: str) -> str:
    from orchestrator.analysis.results import column_unit, port_units

    return port_units().get(column) or column_unit(column)


def _dof_name(column: str) -> str:
    return platform_ports.DOF[DOF_COLUMNS.index(column)]


@dataclass
class Spectra:
    """The spectra of one figure: ``psd`` column -> PSD [unit^2/Hz] on ``f`` [Hz]."""

    stem: str  # figure and data file name without suffix
    f: np.ndarray
    psd: dict[str, np.ndarray]
    record_s: tuple[float, float]  # the part of the run analysed [s]
    welch: metrics.WelchSettings
    segment_s: float
    markers: dict[str, float] = field(default_factory=dict)

    def meta(self, bands: Mapping[str, Any]) -> dict[str, Any]:
        return {
            "welch": {**self.welch.as_dict(), "segment_used_s": self.segment_s},
            "record_s": list(self.record_s),
            "markers_hz": self.markers,
            "bands_hz": dict(bands),
        }

    def note(self) -> str:
        w = self.welch
        return (
            f"Welch: {self.segment_s:.0f} s {w.window} segments, {w.overlap:.0%} overlap, "
            f"detrend {w.detrend}; record {self.record_s[0]:.0f}-{self.record_s[1]:.0f} s"
        )


def platform_resonances(scenario: Any) -> dict[str, float]:
    """The platform's resonances [Hz]: magnitude peaks of its frequency response at the
    exit point (surge, sway, heave; ``platform_unit.frf.frequency_report``) for the
    scenario's platform; empty if the model cannot be built."""
    from platform_unit.cummins import CumminsModel
    from platform_unit.frf import frequency_report
    from platform_unit.parameters import WaveParameters

    try:
        model = CumminsModel(scenario.platform, WaveParameters(enabled=False))
        rep = frequency_report(model, n=800)
    except Exception:  # a figure annotation is not worth failing a run for
        return {}
    return {f"{dof} resonance": float(rep[f"{dof}_hz"]) for dof in ("surge", "sway", "heave")}


def _wave_peak_hz(scenario: Any) -> float | None:
    waves = getattr(scenario, "waves", None)
    if scenario.kind == "onshore" or waves is None or not waves.enabled:
        return None
    return 1.0 / float(waves.peak_period_s)


def compute_spectra(
    cols: Mapping[str, np.ndarray],
    scenario: Any,
    metrics_: Mapping[str, Any],
    resonances: Mapping[str, float] | None = None,
) -> list[Spectra]:
    """The spectra of a run of ``scenario`` (the columns it recorded, its metrics)."""
    t = np.asarray(cols[TIME])
    out: list[Spectra] = []
    res = dict(resonances or {})
    if scenario.kind in ("onshore", "coupled") and FORCE in cols:
        t0, t1 = metrics_["window_start_s"], metrics_["window_end_s"]
        sel = (t >= t0) & (t <= t1)
        force = {c: cols[c][sel] for c in kite_ports.FORCE_COLUMNS if c in cols}
        f, psd, seg = metrics.run_spectra(t[sel], force)
        marks = {"f_traj": float(metrics_["f_traj_hz"])}
        if scenario.kind == "coupled":
            marks.update(res)
        out.append(Spectra("tether_force_spectrum", f, psd, (t0, t1), metrics.WELCH, seg, marks))
        motions = {c: cols[c][sel] for c in DOF_COLUMNS[:3] if c in cols}
        if scenario.kind == "coupled" and motions:
            f, psd, seg = metrics.run_spectra(t[sel], motions)
            out.append(
                Spectra(
                    "platform_spectra",
                    f,
                    psd,
                    (t0, t1),
                    metrics.WELCH,
                    seg,
                    {"f_traj": float(metrics_["f_traj_hz"]), **res},
                )
            )
    if scenario.kind == "platform":
        t0 = float(metrics_.get("statistics_after_s", t[0]))
        sel = t >= t0
        motions = {c: cols[c][sel] for c in DOF_COLUMNS if c in cols}
        f, psd, seg = metrics.run_spectra(t[sel], motions)
        out.append(Spectra("motion_spectra", f, psd, (t0, float(t[-1])), metrics.WELCH, seg, res))
        if WAVE in cols:
            f, psd, seg = metrics.run_spectra(t, {WAVE: cols[WAVE]}, WAVE_WELCH)
            marks = {}
            if _wave_peak_hz(scenario):
                marks["wave peak 1/T_p"] = _wave_peak_hz(scenario)
            out.append(
                Spectra(
                    "wave_spectrum", f, psd, (float(t[0]), float(t[-1])), WAVE_WELCH, seg, marks
                )
            )
    return out


def spectra_summary(
    spectra: list[Spectra], scenario: Any, metrics_: Mapping[str, Any]
) -> dict[str, Any]:
    """The summary's ``spectra`` entry: the Welch settings, the bands [Hz] and per
    spectrum and signal the variance in each band and in total [unit^2]
    (:func:`orchestrator.analysis.metrics.band_variances`), the marked frequencies."""
    bands = metrics.spectral_bands(metrics_.get("f_traj_hz"), _wave_peak_hz(scenario))
    out: dict[str, Any] = {"welch": metrics.WELCH.as_dict(), "bands_hz": bands}
    variances: dict[str, Any] = {}
    for s in spectra:
        var = metrics.band_variances(s.f, s.psd, bands)
        variances[s.stem] = {c: {"unit": f"{_unit(c)}^2", **v} for c, v in var.items()}
    out["band_variance"] = variances
    markers: dict[str, float] = {}
    for s in spectra:
        markers.update(s.markers)
    out["markers_hz"] = markers
    return out


def _write_spectra(out_dir: Path, s: Spectra, bands: Mapping[str, Any]) -> None:
    metrics.write_spectrum_file(
        out_dir / f"{s.stem}.parquet", s.f, s.psd, {c: _unit(c) for c in s.psd}, s.meta(bands)
    )


def _kite_series_jobs(
    out_dir: Path,
    cols: Mapping[str, np.ndarray],
    scenario: Any,
    metrics_: Mapping[str, Any],
    whole: Mapping[str, tuple[np.ndarray, np.ndarray]] | None,
) -> list[Callable[[], Any]]:
    """The kite path with its targets and the tether force over time, each as a call
    that writes the figure and returns it. ``cols``: the kite's records through the
    steady window (at least); ``whole``: column -> the min/max envelope of the whole run
    (None: ``cols`` hold the whole run)."""
    t = np.asarray(cols[TIME])
    t0, t1 = metrics_["window_start_s"], metrics_["window_end_s"]
    sel = (t >= t0) & (t <= t1)
    pl = scenario.planner
    if pl.name == "baseline":
        targets = np.array([pl.target_minus, pl.target_plus])
    else:
        th = pl.target_minus[0]
        span = metrics_["span_final_rad"]
        targets = np.array([[th, -span / 2], [th, span / 2]])
    period = 1.0 / metrics_["f_traj_hz"]
    names = {"|F|": FORCE, "F_y": FORCE_Y}
    if whole is None:
        env = {k: envelope(t, cols[c] / 1e3) for k, c in names.items()}
    else:
        env = {k: (whole[c][0], whole[c][1] / 1e3) for k, c in names.items()}
    return [
        partial(
            plots.plot_kite_path,
            out_dir / "kite_path.png",
            [(f"{scenario.name} (steady window)", cols["phi_rad"][sel], cols["theta_rad"][sel])],
            [("target points", targets)],
            title=f"Kite path, L = {scenario.kite.tether_length_m:.0f} m, planner {pl.name}",
        ),
        partial(
            plots.plot_time_series,
            out_dir / "tether_force.png",
            t,
            {k: cols[c] / 1e3 for k, c in names.items()},
            "tether force [kN]",
            title=f"Tether force, {scenario.name}",
            zoom_s=(max(t1 - 3 * period, t0), t1),
            whole=env,
            window_s=(t0, t1),
        ),
    ]


def _kite_spectrum_jobs(
    out_dir: Path, scenario: Any, metrics_: Mapping[str, Any], spectra: list[Spectra]
) -> list[Callable[[], Any]]:
    """The tether force spectrum (a call that writes it)."""
    s = next(x for x in spectra if x.stem == "tether_force_spectrum")
    labels = {FORCE: "|F|", FORCE_X: "F_x", FORCE_Y: "F_y", FORCE_Z: "F_z"}
    return [
        partial(
            plots.plot_spectra,
            out_dir / "tether_force_spectrum.png",
            s.f,
            {labels[c]: p / 1e6 for c, p in s.psd.items()},
            "PSD [kN^2/Hz]",
            title=f"Tether force spectrum, {scenario.name}",
            fmax=max(0.5, 6 * float(metrics_["f_traj_hz"])),
            markers=s.markers,
            styles={"|F|": {"color": "k", "lw": 1.6, "zorder": 5}},
            note=s.note(),
        )
    ]


def _coupled_platform_series_jobs(
    out_dir: Path,
    cols: Mapping[str, np.ndarray],
    scenario: Any,
    metrics_: Mapping[str, Any],
    whole: Mapping[str, tuple[np.ndarray, np.ndarray]] | None,
) -> list[Callable[[], Any]]:
    """The platform motions of a coupled run (one row per DOF, the whole run and the end
    of the window; none without platform motions); with the MoorDyn lines also a row per
    line of its fairlead tension [kN]."""
    motions = {c: cols[c] for c in DOF_COLUMNS[:3] if c in cols}
    if not motions:
        return []
    t = np.asarray(cols[TIME])
    period = 1.0 / metrics_["f_traj_hz"]
    t0, t1 = metrics_["window_start_s"], metrics_["window_end_s"]
    signals = {_dof_name(c): x for c, x in motions.items()}
    wholes = None if whole is None else {_dof_name(c): whole[c] for c in motions}
    labels = {_dof_name(c): f"{_dof_name(c)} [{_unit(c)}]" for c in motions}
    for i, c in enumerate(c for c in TENSION_COLUMNS if c in cols):
        label = f"tension {i + 1}"
        signals[label] = np.asarray(cols[c]) / 1e3
        labels[label] = f"fairlead {i + 1} [kN]"
        if wholes is not None and c in whole:
            wholes[label] = (whole[c][0], np.asarray(whole[c][1]) / 1e3)
    title = "Platform motions" + (" and fairlead tensions" if len(signals) > len(motions) else "")
    return [
        partial(
            plots.plot_time_series,
            out_dir / "platform_motions.png",
            t,
            signals,
            "",
            title=f"{title}, {scenario.name}",
            zoom_s=(max(t1 - 5 * period, t0), t1),
            whole=wholes,
            window_s=(t0, t1),
            separate=labels,
        )
    ]


def _coupled_platform_spectrum_jobs(
    out_dir: Path, scenario: Any, spectra: list[Spectra]
) -> list[Callable[[], Any]]:
    """The platform motion spectra of a coupled run (none without platform motions)."""
    s = next((x for x in spectra if x.stem == "platform_spectra"), None)
    if s is None:
        return []
    return [
        partial(
            plots.plot_spectra,
            out_dir / "platform_spectra.png",
            s.f,
            {f"{_dof_name(c)} [{_unit(c)}^2/Hz]": p for c, p in s.psd.items()},
            "PSD [m^2/Hz]",
            title=f"Platform motion spectra, {scenario.name}",
            markers=s.markers,
            note=s.note(),
        )
    ]


def _platform_series_jobs(
    out_dir: Path, cols: Mapping[str, np.ndarray], scenario: Any
) -> list[Callable[[], Any]]:
    """A platform run's six motions over time."""
    dofs = [c for c in DOF_COLUMNS if c in cols]
    return [
        partial(
            plots.plot_time_series,
            out_dir / "motions.png",
            np.asarray(cols[TIME]),
            {_dof_name(c): cols[c] for c in dofs},
            "",
            title=f"{scenario.name}: platform motions",
            separate={_dof_name(c): f"{_dof_name(c)} [{_unit(c)}]" for c in dofs},
        )
    ]


def _platform_spectrum_jobs(
    out_dir: Path, scenario: Any, spectra: list[Spectra]
) -> list[Callable[[], Any]]:
    """A platform run's motion spectra and its wave spectrum against the JONSWAP target
    (all in Hz)."""
    s = next(x for x in spectra if x.stem == "motion_spectra")
    jobs: list[Callable[[], Any]] = [
        partial(
            plots.plot_panels_spectra,
            out_dir / "motion_spectra.png",
            s.f,
            {_dof_name(c): p for c, p in s.psd.items()},
            {_dof_name(c): f"PSD [{_unit(c)}^2/Hz]" for c in s.psd},
            title=f"{scenario.name}: motion spectra ({s.note()})",
            markers=s.markers,
        )
    ]
    w = next((x for x in spectra if x.stem == "wave_spectrum"), None)
    if w is not None:
        jobs.append(partial(_wave_spectrum_figure, out_dir / "wave_spectrum.png", w, scenario))
    return jobs


def _wave_spectrum_figure(path: Path, w: Spectra, scenario: Any) -> Any:
    """The wave elevation spectrum of a platform run against its JONSWAP target."""
    from platform_unit.waves import jonswap

    fig = plots.new_figure(figsize=(8, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(w.f, w.psd[WAVE], label=f"simulated elevation ({w.note()})")
    waves = scenario.waves
    fmax = 1.0
    if waves.enabled:
        f_target = np.linspace(0.0, 1.0, 2001)[1:]
        omega = 2 * np.pi * f_target
        s_target = jonswap(omega, waves.significant_height_m, waves.peak_period_s, waves.gamma) * (
            2 * np.pi
        )
        ax.plot(f_target, s_target, "--", label="JONSWAP target")
        fmax = min(1.0, 4.0 / waves.peak_period_s)
    plots.mark_frequencies(ax, w.markers)
    ax.set_xlim(0, fmax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("S(f) [m^2/Hz]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"{scenario.name}: wave elevation spectrum", fontsize=10)
    return plots.save_figure(fig, path, dpi=100)


def draw_figures(
    jobs: Sequence[Callable[[], Any]],
    *,
    keep: bool = True,
    here: Callable[[], Sequence[Callable[[], Any]]] | None = None,
) -> list[Any]:
    """Draw figures: call ``jobs`` (each writes one figure and returns it), then the
    jobs that ``here()`` returns (``here`` may first compute what its figures need);
    return the figures (``keep``), or free each once written (its artists and canvas
    hold the plotted data, and a run's figures kept together add up in memory) and
    return none.

    Without ``keep``, on Linux with two or more CPUs and no other thread running (see
    :func:`_can_fork`), ``jobs`` are drawn by a forked copy of this process while this
    one calls ``here`` and draws its jobs (without ``here``: every second job is drawn
    here). Matplotlib draws in Python, so threads would not draw in parallel. The copy
    shares this process's memory until either writes to it; it only draws and writes
    its figures. If it fails, its figures are drawn here, so that an error is raised as
    it would be in one process.
    """
    figs: list[Any] = []
    jobs = list(jobs)
    if keep or not jobs or not _can_fork():
        for job in [*jobs, *(here() if here is not None else [])]:
            _collect(figs, job(), keep)
        return figs
    if here is None:
        jobs, mine = jobs[1::2], jobs[0::2]
        here = lambda: mine  # noqa: E731
    with warnings.catch_warnings():  # Python >= 3.12 warns about any fork of a process
        # whose libraries keep threads; the copy takes none of their locks
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the copy: draw, and leave without running this process's exit code
        code = 1
        try:
            for job in jobs:
                _collect(figs, job(), False)
            code = 0
        finally:
            os._exit(code)
    try:
        for job in here():
            _collect(figs, job(), False)
    except BaseException:
        os.kill(pid, signal.SIGTERM)
        os.waitpid(pid, 0)
        raise
    _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        for job in jobs:
            _collect(figs, job(), False)
    return figs


def _can_fork() -> bool:
    """Whether :func:`draw_figures` may draw in a forked copy: on Linux (elsewhere a
    fork may break the system's libraries), with two or more CPUs for this process,
    and no Python thread but this one (and the progress bar's monitor, which the copy
    never uses), so that the copy inherits no lock another thread holds."""
    if not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2:
        return False
    return all(
        t is threading.main_thread() or type(t).__name__ == "TMonitor"
        for t in threading.enumerate()
    )


def _collect(figs: list[Any], fig: Any, keep: bool) -> None:
    """Add a written figure to ``figs`` (``keep``), or free it at once
    (:func:`draw_figures`)."""
    if keep:
        figs.append(fig)
        return
    fig.clear()
    if hasattr(fig.canvas, "renderer"):  # the Agg canvas's pixel buffer
        del fig.canvas.renderer


def run_figures(
    out_dir: Path,
    cols: Mapping[str, np.ndarray],
    scenario: Any,
    metrics_: Mapping[str, Any],
    *,
    whole: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    plot: bool = True,
    resonances: Mapping[str, float] | None = None,
    keep: bool = True,
) -> tuple[dict[str, Any], list[Any]]:
    """The spectra of a run, their files and its figures (``plot``: else only the
    summary's spectra entry); return ``(spectra summary, figures)``.

    ``cols``: column -> records (for a streamed run those through the steady window);
    ``whole``: column -> min/max envelope over the whole run; ``resonances``: label ->
    Hz (default with ``plot``: :func:`platform_resonances` for runs with a platform);
    ``keep``: return the figures (false: each is freed once written and the list is
    empty, so that their memory does not add up; the figures over time may then be
    drawn while the spectra are computed, :func:`draw_figures`).
    """
    if not plot:  # (the resonances only mark the figures: a sweep without plots skips them)
        spectra = compute_spectra(cols, scenario, metrics_, resonances or {})
        return spectra_summary(spectra, scenario, metrics_), []
    series: list[Callable[[], Any]] = []
    if scenario.kind in ("onshore", "coupled"):
        series += _kite_series_jobs(out_dir, cols, scenario, metrics_, whole)
    if scenario.kind == "coupled":
        series += _coupled_platform_series_jobs(out_dir, cols, scenario, metrics_, whole)
    if scenario.kind == "platform":
        series += _platform_series_jobs(out_dir, cols, scenario)
    done: dict[str, Any] = {}

    def spectrum_jobs() -> list[Callable[[], Any]]:
        res = resonances
        if res is None:
            res = platform_resonances(scenario) if scenario.kind != "onshore" else {}
        spectra = compute_spectra(cols, scenario, metrics_, res)
        done["summary"] = summary = spectra_summary(spectra, scenario, metrics_)
        for s in spectra:
            _write_spectra(out_dir, s, summary["bands_hz"])
        if scenario.kind == "platform":
            done["jobs"] = _platform_spectrum_jobs(out_dir, scenario, spectra)
            return done["jobs"]
        jobs = _kite_spectrum_jobs(out_dir, scenario, metrics_, spectra)
        if scenario.kind == "coupled":
            jobs += _coupled_platform_spectrum_jobs(out_dir, scenario, spectra)
        done["jobs"] = jobs
        return jobs

    figs = draw_figures(series, keep=keep, here=spectrum_jobs)
    if figs:  # (kept) in the order of FIGURES
        names = [job.args[0].name for job in [*series, *done["jobs"]]]
        order = FIGURES[scenario.kind]
        figs = [
            f for _, f in sorted(zip(names, figs, strict=True), key=lambda x: order.index(x[0]))
        ]
    return done["summary"], figs


#: The figures a system run with a winch draws (of its complete pumping cycles,
#: :func:`orchestrator.analysis.cycle.cycle_plots`; the last one only with reel-out
#: figure-eights).
SYSTEM_FIGURES = ("cycle_timeseries.png", "cycle_force_speed.png", "cycle_reel_out_by_length.png")


@dataclass
class SavedRun:
    """A saved run checked for a re-plot (:func:`saved_run`)."""

    path: Path
    summary: dict[str, Any]
    scenario: Any
    cols: dict[str, np.ndarray]
    metrics: dict[str, Any]

    @property
    def own_files(self) -> tuple[str, ...]:
        """The files a re-plot of this run may write (and replace in its own folder):
        its figures and, for the kinds with spectra, their spectrum files."""
        if self.scenario.kind == "system":
            return SYSTEM_FIGURES
        names = FIGURES[self.scenario.kind]
        stems = {n.removesuffix(".png") for n in names}
        return (*names, *(f"{s}.parquet" for s in SPECTRUM_FILES if s in stems))


def _finite_number(summary_file: Path, summary: Mapping[str, Any], key: str) -> float:
    from orchestrator.errors import RunFolderError

    v = summary.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        got = "missing" if key not in summary else f"got {v!r}"
        raise RunFolderError(summary_file, f"{key}: expected a finite number, {got}")
    return float(v)


def _needed_columns(run_dir: Path, run: Any, names: Sequence[str], why: str) -> None:
    from orchestrator.errors import RunFolderError

    missing = [c for c in names if c not in run.data.columns]
    if missing:
        raise RunFolderError(run.path, f"no column {', '.join(missing)} ({why})")


def _check_record(run: Any, cols: Mapping[str, np.ndarray], used: Sequence[str]) -> None:
    """The columns ``used`` finite, the time finite and increasing, two samples at least."""
    from orchestrator.errors import RunFolderError

    t = cols[TIME]
    if len(t) < 2:
        raise RunFolderError(run.path, f"{len(t)} sample(s); a figure needs two at least")
    for c in used:
        if not np.all(np.isfinite(cols[c])):
            raise RunFolderError(run.path, f"column {c}: non-finite values in a completed run")
    if not np.all(np.diff(t) > 0):
        raise RunFolderError(run.path, f"column {TIME}: the time does not increase")


def saved_run(run_dir: str | Path) -> SavedRun:
    """A completed run's folder read and checked for a re-plot: its summary, scenario
    and time series, with every field and column its figures use (nothing is written).

    Raises
    ------
    UserError
        The folder is missing, holds no completed run with a time series, or of a kind
        without figures.
    RunFolderError
        A file of the run is damaged or lacks what the figures need (one line naming
        the file and what is wrong).
    """
    from orchestrator.analysis.cycle import cycle_bounds, cycle_columns
    from orchestrator.analysis.results import SUMMARY_FILE, completed, load_run
    from orchestrator.errors import NoTimeSeries, RunFolderError, ScenarioError, UserError
    from orchestrator.scenario.model import scenario_from_data

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UserError(f"{run_dir}: not a directory (expected a run's output directory)")
    try:
        run = load_run(run_dir)
    except NoTimeSeries as exc:
        raise UserError(f"{exc} (the run kept no time series: output.timeseries: none)") from None
    summary = run.summary
    summary_file = run_dir / SUMMARY_FILE
    if summary is None or "scenario" not in summary:
        raise UserError(f"{run_dir}: no summary.json with the run's scenario")
    if not completed(summary):
        raise UserError(
            f"{run_dir}: the run's status is {summary.get('status')!r}; only a completed run "
            "has the metrics its figures need"
        )
    data = dict(summary["scenario"])
    if data.get("kind") == "system" and isinstance(data.get("coupling"), dict):
        # a system's resolved scenario carries the coupling's backend, which a system
        # takes from its units
        data["coupling"] = {k: v for k, v in data["coupling"].items() if k != "backend"}
    try:
        scenario = scenario_from_data(data, str(summary_file))
    except ScenarioError as exc:  # one line: the first problem, the others counted
        first = exc.problems[0] if exc.problems else None
        where = f"scenario.{first.path}" if first is not None and first.path else "scenario"
        what = first.message if first is not None else str(exc)
        more = len(exc.problems) - 1
        raise RunFolderError(
            summary_file, f"{where}: {what}" + (f" (and {more} more problems)" if more else "")
        ) from None
    kind = scenario.kind
    if kind not in FIGURES and kind != "system":
        raise UserError(f"{run_dir}: a {kind} run has no figures to re-plot")
    cols = {c: np.asarray(run.data[c].to_numpy(), dtype=float) for c in run.data.columns}
    _needed_columns(run_dir, run, [TIME], "the time")
    metrics_ = dict(summary)
    if kind in ("onshore", "coupled"):
        _needed_columns(run_dir, run, [FORCE, FORCE_Y, "phi_rad", "theta_rad"], "kite figures")
        t0, t1, f = (
            _finite_number(summary_file, summary, k)
            for k in ("window_start_s", "window_end_s", "f_traj_hz")
        )
        if f <= 0 or t1 <= t0:
            raise RunFolderError(
                summary_file, "expected f_traj_hz > 0 and window_end_s > window_start_s"
            )
        if scenario.planner.name != "baseline":
            _finite_number(summary_file, summary, "span_final_rad")
        used = [c for c in (*kite_ports.FORCE_COLUMNS, "phi_rad", "theta_rad") if c in cols]
        if kind == "coupled":
            used += [c for c in DOF_COLUMNS[:3] if c in cols]
        _check_record(run, cols, used)
        t = cols[TIME]
        if np.count_nonzero((t >= t0) & (t <= t1)) < 2:
            raise RunFolderError(
                summary_file, f"the steady window {t0:g}-{t1:g} s holds no record of the run"
            )
    elif kind == "platform":
        if "statistics_after_s" in summary:
            t0 = _finite_number(summary_file, summary, "statistics_after_s")
        else:
            t0 = metrics_["statistics_after_s"] = float(scenario.simulation.transient_s)
        dofs = [c for c in DOF_COLUMNS if c in cols]
        if not dofs:
            _needed_columns(run_dir, run, DOF_COLUMNS, "platform figures")
        _check_record(run, cols, [*dofs, *([WAVE] if WAVE in cols else [])])
        if np.count_nonzero(cols[TIME] >= t0) < 2:
            raise RunFolderError(
                summary_file, f"statistics_after_s: {t0:g} s leaves no record of the run"
            )
    else:  # a system run: the pumping-cycle figures of a run with a winch
        found = cycle_columns(list(cols))
        if found is None:
            raise UserError(
                f"{run_dir}: a system run without a winch (recorded *.winch.phase, "
                "tether_length, reel_speed, tether_power and the kite's "
                "tether_force.magnitude) has no figures to re-plot"
            )
        _check_record(run, cols, list(found.values()))
        if len(cycle_bounds(np.rint(cols[found["phase"]]).astype(int))) < 2:
            raise UserError(
                f"{run_dir}: the run has no complete pumping cycle, so no figures to re-plot"
            )
    return SavedRun(run_dir, summary, scenario, cols, metrics_)


def _draw_saved(run: SavedRun, out: Path) -> tuple[list[Path], list[Any]]:
    """Draw the figures of a checked saved run into ``out``; (paths, figures)."""
    from orchestrator.analysis.provenance import figure_footer, provenance_text

    scenario = run.scenario
    if scenario.kind == "system":
        from orchestrator.analysis.cycle import cycle_plots, cycle_series

        names = list(run.cols)
        series = cycle_series(names, np.column_stack([run.cols[c] for c in names]))
        assert series is not None  # (saved_run checked the columns)
        return [out / n for n in cycle_plots(out, *series)], []
    resonances = None
    spec = run.summary.get("spectra")
    if isinstance(spec, dict) and isinstance(spec.get("markers_hz"), dict):
        resonances = {
            k: float(v)
            for k, v in spec["markers_hz"].items()
            if "resonance" in k
            and isinstance(v, int | float)
            and not isinstance(v, bool)
            and np.isfinite(v)
        }
    with figure_footer(provenance_text(run.summary)):  # the run's own footer
        _, figs = run_figures(out, run.cols, scenario, run.metrics, resonances=resonances)
    return [out / n for n in FIGURES[scenario.kind] if (out / n).is_file()], figs


def _replot(
    run_dir: str | Path, out_dir: str | Path | None, *, force: bool
) -> tuple[list[Path], list[Any]]:
    """Re-plot a saved run (:func:`replot` has the rules); (paths, figures)."""
    from orchestrator.errors import UserError
    from orchestrator.runs.outdir import locked_dir, output_dir

    run_dir = Path(run_dir)
    same = out_dir is None
    if not same:
        try:
            same = Path(out_dir).resolve() == run_dir.resolve()
        except (OSError, RuntimeError):
            same = False
    if same:  # in place: under the run folder's lock, only the run's own figures
        if not run_dir.is_dir():
            raise UserError(f"{run_dir}: not a directory (expected a run's output directory)")
        if not os.access(run_dir, os.W_OK | os.X_OK):
            raise UserError(f"{run_dir}: the run folder is not writable (choose an --out)")
        with locked_dir(run_dir, option="--out (or wait)"):
            return _draw_saved(saved_run(run_dir), run_dir)
    run = saved_run(run_dir)  # every check before the output directory is touched
    with output_dir(out_dir, kind="plot", force=force, inputs=[run_dir]) as out:
        return _draw_saved(run, out)


def replot_figures(
    run_dir: str | Path, out_dir: str | Path | None = None, *, force: bool = False
) -> list[Any]:
    """Write every figure (and spectrum file) of a saved run again, from its
    ``summary.json`` and time series, with the run's provenance footer, into ``out_dir``
    (default: the run directory); return the figures (matplotlib Figures, e.g. to check
    them; none for a system run, whose pumping-cycle figures are closed once written).
    :func:`replot` has the rules of ``out_dir`` and the errors."""
    return _replot(run_dir, out_dir, force=force)[1]


def replot(
    run_dir: str | Path, out_dir: str | Path | None = None, *, force: bool = False
) -> list[Path]:
    """Write every figure (and spectrum file) of a saved run again, from its
    ``summary.json`` and time series, into ``out_dir``; return the figure paths.

    Every file of the run is read and checked before anything is written. Without
    ``out_dir`` (or with the run's own folder) the figures are redrawn in place, under
    the folder's lock: only the run's own figures and spectrum files
    (:attr:`SavedRun.own_files`) are replaced, nothing else of the folder is touched.
    Another ``out_dir`` follows the rules of every output directory
    (:func:`orchestrator.runs.outdir.output_dir`): never the working directory or a
    parent of it, nor the run's folder's parent; a non-empty one only with ``force``
    and only if it is this project's (it is then emptied).

    Raises
    ------
    UserError
        The run cannot be re-plotted (:func:`saved_run`) or ``out_dir`` cannot be used.
    RunFolderError
        A file of the run is damaged (one line naming it and what is wrong).
    """
    return _replot(run_dir, out_dir, force=force)[0]


#: Quantities overlaid by :func:`compare_figures` over time (when every run has them).
COMPARED_SERIES = (FORCE, *DOF_COLUMNS[:3], WAVE)
#: Figure-eights of each run's steady window overlaid over time (the start of the
#: window; platform runs: ``COMPARED_SPAN_S`` seconds after the transient).
COMPARED_PERIODS = 5
COMPARED_SPAN_S = 300.0
#: Highest frequency of the overlaid spectra (or 1.15 times the highest marker) [Hz].
COMPARED_FMAX_HZ = 0.6


def _summary_number(s: Mapping[str, Any], key: str) -> float | None:
    v = s.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        return None
    return float(v)


def _record(run: Any) -> tuple[float, float]:
    """The span of a run overlaid over time: from the start of its steady window."""
    s = run.summary or {}
    t0, t1, f = (_summary_number(s, k) for k in ("window_start_s", "window_end_s", "f_traj_hz"))
    if t0 is not None and f is not None and f > 0:
        return t0, min(t1 if t1 is not None else math.inf, t0 + COMPARED_PERIODS / f)
    t0 = _summary_number(s, "statistics_after_s") or 0.0
    return t0, t0 + COMPARED_SPAN_S


@dataclass
class ComparedRuns:
    """What :func:`compare_figures` draws, read from the run folders
    (:func:`read_compared`): stem -> one spectrum frame per run (the spectra every run
    saved), and each run loaded (None: the run kept no time series)."""

    spectra: dict[str, list[Any]]
    runs: list[Any]


def read_compared(run_dirs: Sequence[Path]) -> ComparedRuns:
    """Read the spectrum files and time series of ``run_dirs`` for
    :func:`compare_figures` (nothing is written).

    Raises
    ------
    RunFolderError
        A spectrum file or time series is damaged (one line naming it).
    """
    from orchestrator.analysis.metrics import read_spectrum_file
    from orchestrator.analysis.results import load_run
    from orchestrator.errors import NoTimeSeries

    spectra = {}
    for stem in SPECTRUM_FILES:
        files = [Path(d) / f"{stem}.parquet" for d in run_dirs]
        if all(f.is_file() for f in files):
            spectra[stem] = [read_spectrum_file(f) for f in files]
    runs = []
    for d in run_dirs:
        try:
            runs.append(load_run(d))
        except NoTimeSeries:
            runs.append(None)
    return ComparedRuns(spectra, runs)


def compare_figures(
    run_dirs: list[Path],
    labels: list[str],
    out_dir: Path,
    compared: ComparedRuns | None = None,
) -> list[Path]:
    """Overlaid figures of saved runs into ``out_dir``: ``compare_<spectrum>.png`` for
    every spectrum file all runs have (one panel per signal) and ``compare_timeseries.png``
    (:data:`COMPARED_SERIES` that all runs recorded, from the start of each steady
    window, :func:`_record`); return the paths written. ``compared``: what
    :func:`read_compared` read of ``run_dirs`` (read here if None)."""
    from orchestrator.analysis.metrics import FREQUENCY_COLUMN, psd_column

    if compared is None:
        compared = read_compared(run_dirs)
    written: list[Path] = []
    for stem, frames in compared.spectra.items():
        signals = [c for c in frames[0].columns if c != FREQUENCY_COLUMN]
        signals = [c for c in signals if all(c in fr.columns for fr in frames)]
        panels = {}
        for c in signals:
            name = c.removeprefix(psd_column(""))
            ylabel = f"PSD of {name} [{frames[0].attrs['units'].get(c, '-')}]"
            panels[ylabel] = {
                lab: (fr[FREQUENCY_COLUMN].to_numpy(), fr[c].to_numpy())
                for lab, fr in zip(labels, frames, strict=True)
            }
        if not panels:
            continue
        markers = {
            f"{k} ({labels[0]})": float(v)
            for k, v in frames[0].attrs["spectrum"].get("markers_hz", {}).items()
        }
        top = max([COMPARED_FMAX_HZ, *(1.15 * v for v in markers.values())])
        path = out_dir / f"compare_{stem}.png"
        plots.plot_overlaid(
            path,
            panels,
            "frequency [Hz]",
            title=f"{stem.replace('_', ' ')}: {', '.join(labels)}",
            log_y=True,
            markers=markers,
            xmax=top,
        )
        written.append(path)
    runs = compared.runs
    common = []
    if all(r is not None and TIME in r.data.columns for r in runs):
        common = [c for c in COMPARED_SERIES if all(c in r.data.columns for r in runs)]
    if common:
        panels = {}
        for c in common:
            per_run = {}
            for lab, r in zip(labels, runs, strict=True):
                t = r.data[TIME].to_numpy()
                t0, t1 = _record(r)
                sel = (t >= t0) & (t <= t1)
                per_run[lab] = (t[sel] - t0, r.data[c].to_numpy()[sel])
            panels[f"{c} [{_unit(c)}]"] = per_run
        path = out_dir / "compare_timeseries.png"
        plots.plot_overlaid(
            path,
            panels,
            "time since the start of the steady window [s]",
            title=f"Time series: {', '.join(labels)}",
        )
        written.append(path)
    return written


__all__ = [
    "FIGURES",
    "SPECTRUM_FILES",
    "SYSTEM_FIGURES",
    "ComparedRuns",
    "SavedRun",
    "Spectra",
    "compare_figures",
    "compute_spectra",
    "platform_resonances",
    "read_compared",
    "replot",
    "replot_figures",
    "run_figures",
    "saved_run",
    "spectra_summary",
]
