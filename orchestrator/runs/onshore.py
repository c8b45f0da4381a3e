"""Onshore runner: the kite unit alone, tether exit point fixed at ``simulation.exit_point_m``.

The kite unit is advanced in chunks of recorded samples (no per-sample Python overhead)
with a progress bar. With ``simulation.duration_s: null`` the run stops once
``simulation.figure_eights`` complete figure-eights follow the transient.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kite_unit.unit import (
    COLUMN_INDEX,
    OUTPUT_COLUMNS,
    OUTPUT_DOCS,
    KiteCrashError,
    KiteUnit,
    TetherOverloadError,
)
from orchestrator.analysis import metrics as analysis
from orchestrator.analysis.results import TimeSeriesWriter, run_times
from orchestrator.analysis.stream import RunDigest
from orchestrator.errors import Problem, RunError
from orchestrator.runs import interrupt
from orchestrator.runs.checks import setup_problems, size_problems
from orchestrator.runs.events import recorder
from orchestrator.runs.registry import progress_bar
from orchestrator.scenario.model import Scenario
from orchestrator.units.kite import SPEC as KITE

log = logging.getLogger(__name__)

CHUNK_S = 100.0  # simulated seconds per compiled call (progress granularity)


def run_length_problems(scenario: Scenario) -> list[Problem]:
    """Checks of the run length shared by the runs that evaluate the kite metrics.

    The run must record at least one sample and extend past the transient (the metrics
    window follows it); ``duration_s: null`` is for onshore runs only, so its cap
    ``max_duration_s`` is checked there.
    """
    sim, interval = scenario.simulation, scenario.output.interval_s
    key, length = "simulation.duration_s", sim.duration_s
    if length is None:
        if scenario.kind != "onshore":
            return []  # estimated from a quick onshore run
        key, length = "simulation.max_duration_s", sim.max_duration_s
    problems = []
    if length < interval:
        problems.append(
            Problem(key, f"got {length!r} s, expected at least output.interval_s = {interval} s")
        )
    if length <= sim.transient_s:
        problems.append(
            Problem(
                key,
                f"got {length!r} s, expected more than simulation.transient_s = "
                f"{sim.transient_s} s (the metrics window follows the transient)",
            )
        )
    return problems


def kite_setup_problems(kite: Any, controller: Any, planner: Any) -> list[Problem]:
    """The kite unit must start with these sections (its initial speed and force, the
    tether's mass): :func:`orchestrator.runs.checks.setup_problems`."""
    assert KITE.setup is not None  # the kite's spec tries its set-up
    return setup_problems(
        dict(zip(KITE.sections, (kite, controller, planner), strict=True)),
        KITE.setup,
        "the kite unit's set-up",
    )


def check_onshore(
    scenario: Scenario,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    out_dir: Path | None = None,
) -> list[Problem]:
    """Every check an onshore run makes on the scenario's values (before it runs);
    ``out_dir``: the output folder, whose file system must hold the time series."""
    sim = scenario.simulation
    key = "simulation.duration_s" if sim.duration_s is not None else "simulation.max_duration_s"
    length = sim.duration_s if sim.duration_s is not None else sim.max_duration_s
    problems = run_length_problems(scenario)
    problems += kite_setup_problems(scenario.kite, scenario.controller, scenario.planner)
    return problems + size_problems(
        scenario,
        duration_s=length,
        duration_key=key,
        columns=len(OUTPUT_COLUMNS),
        waves=False,
        steps=[(KITE.name, length / scenario.kite.internal_step_s)],
        out_dir=out_dir,
    )


def simulate_onshore(
    scenario: Scenario,
    *,
    progress: bool = False,
    sink: Callable[[np.ndarray], None] | None = None,
) -> tuple[np.ndarray, float]:
    """Run the kite unit with a fixed exit point; return (records, wall time [s]).

    ``sink``: called with each chunk of records (``CHUNK_S`` of simulated time) instead
    of keeping them; the records returned are then empty.

    Raises
    ------
    RunError
        If the state becomes non-finite or the tether overload action is ``stop``;
        ``partial`` holds the records computed so far (with a sink: they went to it).
    """
    sim = scenario.simulation
    unit = KiteUnit(scenario.kite, scenario.controller, scenario.planner)
    e = sim.exit_point_m
    unit.reset(e)
    interval = scenario.output.interval_s
    until_cycles = sim.duration_s is None
    duration = sim.max_duration_s if until_cycles else sim.duration_s
    n_total = round(duration / interval)
    per_chunk = max(1, round(CHUNK_S / interval))
    chunks: list[np.ndarray] = []
    i_eights = COLUMN_INDEX["figure_eights"]
    eights_at_transient: float | None = None
    t_wall = time.perf_counter()
    if until_cycles:  # the bar's end: re-estimated from the figure-eight rate as it goes
        duration_bar = min(duration, sim.transient_s + 50.0 * (sim.figure_eights + 1))
    bar = progress_bar(scenario, duration_bar if until_cycles else duration, progress)
    done = 0
    try:
        while done < n_total:
            n = min(per_chunk, n_total - done)
            try:
                rec = unit.run_recorded(n, interval, e)
            except (TetherOverloadError, KiteCrashError, FloatingPointError) as exc:
                records = getattr(exc, "records", np.empty((0, len(OUTPUT_COLUMNS))))
                t_stop = unit.time_s
                if isinstance(exc, TetherOverloadError):
                    # the unit notices at the end of its batch: stop at the first sample
                    # above the breaking load
                    over = records[:, COLUMN_INDEX["tether_force_N"]] > (
                        scenario.kite.tether_breaking_load_n
                    )
                    if over.any():
                        records = records[: int(np.argmax(over)) + 1]
                        t_stop = float(records[-1, 0])
                        # the force at that sample (not the batch's maximum, later)
                        exc = TetherOverloadError(
                            t_stop,
                            float(records[-1, COLUMN_INDEX["tether_force_N"]]),
                            scenario.kite.tether_breaking_load_n,
                        )
                if sink is None:
                    chunks.append(records)
                else:
                    sink(records)
                raise RunError(str(exc), time_s=t_stop, partial=_stack(chunks)) from None
            if sink is None:
                chunks.append(rec)
            else:
                sink(rec)
            done += n
            bar.update(round(n * interval))
            if interrupt.requested() is not None:
                interrupt.check(unit.time_s, partial=_stack(chunks))
            if until_cycles:
                t_rec = rec[:, 0]
                if eights_at_transient is None and t_rec[-1] >= sim.transient_s:
                    k = int(np.searchsorted(t_rec, sim.transient_s))
                    eights_at_transient = float(rec[min(k, len(rec) - 1), i_eights])
                if (
                    eights_at_transient is not None
                    and rec[-1, i_eights] >= eights_at_transient + sim.figure_eights + 1
                ):
                    break
                _update_bar_end(bar, rec, i_eights, eights_at_transient, sim, duration)
    finally:
        bar.close()
    wall = time.perf_counter() - t_wall
    data = _stack(chunks)
    if until_cycles and done >= n_total:
        log.warning(
            "%s: stopped at the cap max_duration_s = %.0f s before %d figure-eights",
            scenario.name,
            sim.max_duration_s,
            sim.figure_eights,
        )
    return data, wall


def _update_bar_end(
    bar: Any,
    rec: np.ndarray,
    i_eights: int,
    eights_at_transient: float | None,
    sim: Any,
    cap_s: float,
) -> None:
    """Move the progress bar's end of a run until ``figure_eights`` figure-eights to the
    time the figure-eights so far predict (at most the cap ``max_duration_s``)."""
    t_now, eights = float(rec[-1, 0]), float(rec[-1, i_eights])
    if eights < 2 or t_now <= 0:
        return
    rate = eights / t_now  # figure-eights per second since the start
    target = (eights_at_transient if eights_at_transient is not None else eights) + (
        sim.figure_eights + 1
    )
    if eights_at_transient is None:
        target = max(target, rate * sim.transient_s + sim.figure_eights + 1)
    end = min(cap_s, t_now + max(0.0, target - eights) / rate)
    total = max(round(end), round(t_now))
    if getattr(bar, "total", None) != total:
        bar.total = total
        bar.refresh()


def _stack(chunks: list[np.ndarray]) -> np.ndarray:
    return np.vstack(chunks) if chunks else np.empty((0, len(OUTPUT_COLUMNS)))


def kite_metrics(
    data: np.ndarray,
    scenario: Scenario,
    *,
    last: np.ndarray | None = None,
    later: tuple[int, bool] = (0, True),
) -> dict[str, Any]:
    """Section-4 metrics plus flight-shape diagnostics from recorded kite outputs.

    ``data`` is the whole record, or its head (:class:`orchestrator.analysis.stream.RunDigest`)
    with the record's ``last`` sample and the azimuth sign changes ``later`` of the
    samples after the head (see :func:`orchestrator.analysis.metrics.is_up_loop`).
    """
    col = {k: data[:, i] for k, i in COLUMN_INDEX.items()}
    t = col["t_s"]
    sim = scenario.simulation
    m = analysis.tether_force_metrics(
        t,
        col["tether_force_N"],
        col["tether_force_y_N"],
        col["phi_rad"],
        transient_s=sim.transient_s,
        max_cycles=sim.figure_eights,
    )
    sel = slice(*np.searchsorted(t, [m["window_start_s"], m["window_end_s"]]))
    peaks = analysis.cycle_maxima(
        t,
        col["tether_force_N"],
        analysis.steady_window(t, col["phi_rad"], sim.transient_s, sim.figure_eights),
    )
    m.update(
        {
            "cycle_peak_std_over_delta": float(
                peaks.std() / max(m["tether_force_delta_kN"] * 1e3, 1e-9)
            ),
            "up_loop": analysis.is_up_loop(
                col["theta_dot_rad_s"], col["phi_rad"], t, m["window_start_s"], later=later
            ),
            "theta_min_rad": float(col["theta_rad"][sel].min()),
            "theta_max_rad": float(col["theta_rad"][sel].max()),
            "phi_min_rad": float(col["phi_rad"][sel].min()),
            "phi_max_rad": float(col["phi_rad"][sel].max()),
            "kite_speed_mean_m_s": float(col["speed_m_s"][sel].mean()),
            "span_final_rad": float(
                col["span_rad"][-1] if last is None else last[COLUMN_INDEX["span_rad"]]
            ),
        }
    )
    return m


def onshore_metrics(scenario: Scenario) -> dict[str, Any]:
    """Run ``scenario`` onshore and return its section-4 metrics."""
    data, wall = simulate_onshore(scenario)
    m = kite_metrics(data, scenario)
    m["wall_time_s"] = wall
    m["sim_time_s"] = float(data[-1, 0])
    return m


def kite_digest(
    columns: Sequence[str], scenario: Scenario, duration_s: float, **options: Any
) -> RunDigest:
    """The digest of a streamed run that records the kite's columns (``columns``): what
    :func:`kite_metrics` and the plots need (envelopes of the force and the motions);
    ``options`` go to :class:`RunDigest` (``head_block_rows``, ``head_reader``)."""
    return RunDigest(
        columns,
        transient_s=scenario.simulation.transient_s,
        figure_eights=scenario.simulation.figure_eights,
        duration_s=duration_s,
        envelope_columns=OVERVIEW_COLUMNS,
        **options,
    )


#: Columns plotted over the whole run (through their min/max envelope); the fairlead
#: tensions of a run with the MoorDyn lines (platform.mooring: moordyn) last.
OVERVIEW_COLUMNS = (
    "tether_force_N",
    "tether_force_y_N",
    "surge_m",
    "sway_m",
    "heave_m",
    *(f"mooring_tension_{i}_N" for i in (1, 2, 3, 4)),
)


def digest_metrics(digest: RunDigest, scenario: Scenario, n_kite: int) -> dict[str, Any]:
    """:func:`kite_metrics` of a streamed run (its first ``n_kite`` columns the kite's)."""
    assert digest.last is not None
    return kite_metrics(
        digest.head[:, :n_kite],
        scenario,
        last=digest.last[:n_kite],
        later=(digest.tail_sign_changes, digest.tail_descending),
    )


def run_onshore(scenario: Scenario, out_dir: Path, *, progress: bool = True) -> dict[str, Any]:
    """Run an onshore scenario; write the time series and plots; return the summary.

    The records are streamed to the time-series file and a :class:`RunDigest`; the
    scenario is expected to have passed :func:`check_onshore`.

    Raises
    ------
    RunError
        If the run stopped early (the time series computed so far is written).
    """
    started = time.perf_counter()
    sim, out = scenario.simulation, scenario.output
    duration = sim.max_duration_s if sim.duration_s is None else sim.duration_s
    if sim.duration_s is None:  # the envelopes' span doubles as needed
        duration = min(duration, sim.transient_s + 50.0 * sim.figure_eights)
    writer = TimeSeriesWriter(
        out_dir, OUTPUT_COLUMNS, OUTPUT_DOCS, fmt=out.timeseries, block_rows=out.block_rows
    )
    digest = kite_digest(OUTPUT_COLUMNS, scenario, duration)
    events = recorder(OUTPUT_COLUMNS, scenario)

    def sink(block: np.ndarray) -> None:
        writer.append(block)
        digest.add(block)
        events.add(block)

    try:
        _, stepping = simulate_onshore(scenario, progress=progress, sink=sink)
    except BaseException:  # failed or interrupted: the blocks so far are kept
        writer.close(failed=True)
        raise
    stepping_started = time.perf_counter() - stepping
    writer.close()
    t_end = float(digest.last[0])
    try:
        metrics = digest_metrics(digest, scenario, len(OUTPUT_COLUMNS))
    except ValueError as exc:
        raise RunError(f"cannot evaluate the metrics: {exc}", time_s=t_end) from None
    summary: dict[str, Any] = {"status": "ok", "name": scenario.name, "kind": scenario.kind}
    summary.update(metrics)
    summary.update(
        {
            "sim_time_s": t_end,
            **run_times(started, stepping_started, stepping, t_end),
            "tether_length_m": scenario.kite.tether_length_m,
            "planner": scenario.planner.name,
        }
    )
    summary["spectra"] = write_kite_plots(
        out_dir, digest.head, scenario, metrics, overview=digest, plot=out.plots
    )
    summary["wall_time_s"] = time.perf_counter() - started
    summary["scenario"] = scenario.to_dict()
    return summary


def write_kite_plots(
    out_dir: Path,
    data: np.ndarray,
    scenario: Scenario,
    metrics: dict[str, Any],
    *,
    overview: RunDigest | None = None,
    plot: bool = True,
) -> dict[str, Any]:
    """The onshore run's spectra, their files and its figures
    (:func:`orchestrator.runs.figures.run_figures`); return the summary's ``spectra``.

    ``data``: the kite's records through the steady window (at least); ``overview``: the
    digest whose envelopes show the whole run (default: ``data`` is the whole run).
    """
    from orchestrator.runs.figures import run_figures

    cols = {k: data[:, i] for k, i in COLUMN_INDEX.items()}
    whole = None
    if overview is not None:
        whole = {c: overview.envelope(c) for c in overview.envelope_columns}
    spectra, _ = run_figures(out_dir, cols, scenario, metrics, whole=whole, plot=plot, keep=False)
    return spectra
