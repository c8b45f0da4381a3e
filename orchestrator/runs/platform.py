"""Runner of ``kind: platform`` scenarios: the platform unit alone in irregular waves.

The tether force is prescribed (``tether_load``: constant plus an optional sinusoid, held
over each internal step). Streams the time series through
:mod:`orchestrator.analysis.results` (``timeseries.parquet`` or ``.csv``, and
``columns.json``, with the column names of a coupled run for the same quantities),
writes plots of the motions, their spectra and the wave elevation spectrum against
the JONSWAP target, and returns the summary (motion statistics per DOF after the
transient as flat keys ``surge_mean_m`` ... ``yaw_max_abs_rad``, measured Hs, wall
time, real-time factor, the resolved scenario; names: docs/results.md).
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from kite_unit import ports as kite_ports
from orchestrator.analysis.results import TimeSeriesWriter, run_times
from orchestrator.analysis.vocabulary import stat_key
from orchestrator.errors import Problem, RunError, UserError
from orchestrator.runs import interrupt
from orchestrator.runs.checks import (
    nonfinite_message,
    size_problems,
    wave_band_problems,
    wave_record_length,
    wave_repeat_warning,
)
from orchestrator.scenario.model import Scenario
from orchestrator.units.platform import SPEC as PLATFORM
from platform_unit import ports as platform_ports

log = logging.getLogger(__name__)

#: Ports recorded by a platform run, in column order after the time: the displacements,
#: the exit point and its velocity, the wave elevation, the tether force applied.
RECORDED = (
    *(f"platform.{d}" for d in platform_ports.DOF),
    *platform_ports.EXIT_POINT_PORTS,
    platform_ports.WAVE_OUTPUT.name,
    *platform_ports.TETHER_FORCE_PORTS,
)


def _columns() -> tuple[tuple[str, ...], dict[str, str]]:
    """The columns of a platform run and their meaning: the names of a coupled run's
    columns for the same quantities (platform_unit.ports; the time and the tether force
    as the kite unit records them, kite_unit.ports)."""
    ports = {p.name: p for p in platform_ports.OUTPUTS if p.column}
    ports.update({p.name: p for p in kite_ports.OUTPUTS if p.name in RECORDED})
    time_port = kite_ports.OUTPUTS[0]
    cols = (time_port.column, *(ports[name].column for name in RECORDED))
    docs = {p.column: p.description for p in (time_port, *(ports[n] for n in RECORDED))}
    return cols, docs


#: Time-series columns of a platform run (t_s, surge_m ... tether_force_z_N), their meaning.
COLUMNS, COLUMN_DOCS = _columns()
#: The platform displacement columns (surge_m ... yaw_rad).
DOF_COLUMNS = COLUMNS[1 : 1 + len(platform_ports.DOF)]
# first column of each group (column 0 is the time)
_I_EXIT = 1 + RECORDED.index(platform_ports.EXIT_POINT_PORTS[0])
_I_WAVE = 1 + RECORDED.index(platform_ports.WAVE_OUTPUT.name)
_I_FORCE = 1 + RECORDED.index(platform_ports.TETHER_FORCE_PORTS[0])
#: Columns the analysis keeps of the whole run: the time, the motions, the wave elevation.
_KEPT = [0, *range(1, 1 + len(platform_ports.DOF)), _I_WAVE, _I_EXIT + 2]
_K_WAVE = 1 + len(platform_ports.DOF)  # (position in _KEPT)
_K_EXIT_Z = _K_WAVE + 1
#: Recorded samples after the transient a run's motion statistics need at least.
STATISTICS_SAMPLES = 10
#: Significant digits of the CSV (this runner's precision since its first version).
CSV_DIGITS = 9


def check_platform(
    scenario: Scenario,
    *,
    source: str = "<scenario>",
    base_dir: Path | None = None,
    out_dir: Path | None = None,
) -> list[Problem]:
    """Every check a platform run makes on the scenario's values (before it runs);
    ``out_dir``: the output folder, whose file system must hold the time series."""
    sim, pp = scenario.simulation, scenario.platform
    dt, interval = pp.internal_step_s, scenario.output.interval_s
    problems: list[Problem] = []
    if sim.duration_s is None:
        problems.append(Problem("simulation.duration_s", "a platform scenario needs a duration"))
    elif sim.duration_s < interval:
        problems.append(
            Problem(
                "simulation.duration_s",
                f"got {sim.duration_s!r} s, expected at least output.interval_s = {interval} s",
            )
        )
    elif sim.duration_s < sim.transient_s + STATISTICS_SAMPLES * interval:
        problems.append(
            Problem(
                "simulation.duration_s",
                f"got {sim.duration_s!r} s, expected at least simulation.transient_s + "
                f"{STATISTICS_SAMPLES} output.interval_s = "
                f"{sim.transient_s + STATISTICS_SAMPLES * interval:g} s (the motion "
                "statistics are taken after the transient)",
            )
        )
    every = round(interval / dt)
    if every < 1 or abs(interval / dt - every) > 1e-9 * every:
        problems.append(
            Problem(
                "output.interval_s",
                f"got {interval!r} s, expected an integer multiple of "
                f"platform.internal_step_s = {dt} s",
            )
        )
    problems += wave_record_problems(scenario, sim.duration_s)
    problems += database_problems(scenario)
    problems += size_problems(
        scenario,
        duration_s=sim.duration_s,
        duration_key="simulation.duration_s",
        columns=len(COLUMNS),
        waves=True,
        held_columns=len(_KEPT),
        kite=False,
        steps=[(PLATFORM.name, (sim.duration_s or 0.0) / dt)],
        out_dir=out_dir,
    )
    return problems


def database_problems(scenario: Scenario) -> list[Problem]:
    """The platform's hydrodynamic database must load (file, format, consistency)."""
    from platform_unit.database import DatabaseError, load_database

    try:
        load_database(scenario.platform.database)
    except DatabaseError as exc:
        return [Problem("platform.database", str(exc))]
    return []


def wave_record_problems(scenario: Scenario, duration_s: float | None) -> list[Problem]:
    """The wave record (``waves.record_length_s``, else the fixed default, whatever the
    run's duration) must hold 4 steps and represent the spectral peak
    (:func:`orchestrator.runs.checks.wave_band_problems`)."""
    dt = scenario.platform.internal_step_s
    key = "waves.record_length_s"
    length = wave_record_length(scenario)
    if round(length / dt) < 4:
        return [
            Problem(
                key,
                f"got {length!r} s, expected a wave record of at least 4 "
                f"platform.internal_step_s = {4 * dt} s",
            )
        ]
    omega_max = None
    try:
        from platform_unit.database import DatabaseError, load_database

        omega_max = float(load_database(scenario.platform.database).omega[-1])
    except (DatabaseError, IndexError):
        pass  # reported by database_problems
    return wave_band_problems(scenario, duration_s, omega_max)


def unit_problems(scenario: Scenario, duration_s: float | None) -> list[Problem]:
    """The problems of the builtin platform of a scenario that need no unit built: its
    database (:func:`database_problems`) and its wave record for a run of ``duration_s``
    [s] (:func:`wave_record_problems`; None: not known yet). The platform unit's spec
    names it (:attr:`orchestrator.units.spec.UnitSpec.problems`)."""
    return database_problems(scenario) + wave_record_problems(scenario, duration_s)


def platform_validity(
    db: Any,
    waves: Any,
    record: Any,
    t: np.ndarray,
    cols: dict[str, np.ndarray],
) -> dict[str, Any]:
    """The validity quantities and warnings (:mod:`platform_unit.validity`) of a run of
    the builtin platform from its recorded columns (``heave_m``, ``roll_rad``,
    ``pitch_rad``, ``exit_point_z_m``) at the times ``t``; the incident wave at the water
    line comes from the run's wave record (None: no deck-wetting or exit-point check)."""
    from platform_unit.database import DatabaseError
    from platform_unit.drag import hull_geometry
    from platform_unit.validity import incident_elevations, validity

    try:
        geo = hull_geometry(db)
    except DatabaseError:
        geo = None
    kwargs: dict[str, Any] = {}
    if geo is not None and record is not None:
        wall, eta0 = incident_elevations(record, waves.heading_rad, geo["radius_m"], t)
        kwargs["eta_waterline_m"] = wall
        if "exit_point_z_m" in cols:
            kwargs["exit_height_m"] = cols["exit_point_z_m"] - geo["swl_z_m"]
            kwargs["eta_origin_m"] = eta0
    return validity(
        heave_m=cols["heave_m"],
        roll_rad=cols["roll_rad"],
        pitch_rad=cols["pitch_rad"],
        freeboard_m=math.inf if geo is None else geo["freeboard_m"],
        radius_m=0.0 if geo is None else geo["radius_m"],
        **kwargs,
    )


def run_validity(
    t: np.ndarray,
    cols: dict[str, np.ndarray],
    *,
    platform: Any | None,
    waves: Any | None,
    duration_s: float,
    db: Any | None = None,
    record: Any | None = None,
) -> dict[str, Any]:
    """The validity keys of the summary of any run with a platform (rule (n) of
    docs/reliability.md): the quantities and warnings of :func:`platform_validity` from
    the recorded motions ``cols`` (``heave_m``, ``roll_rad``, ``pitch_rad``, optionally
    ``exit_point_z_m``) at the times ``t`` [s] of the evaluated window (the command line
    prints the warnings with the summary).

    With the builtin platform (``platform`` and ``waves`` the run's
    :class:`~platform_unit.parameters.PlatformParameters` and
    :class:`~platform_unit.parameters.WaveParameters`) the incident wave at the water line
    is the run's own realisation (``record``, else realised again: the record depends on
    the waves and the internal step, not on the duration), ``wave_record_length_s`` is
    given and a run of ``duration_s`` [s] longer than its record is warned about. With
    another platform (``platform`` None) only the motions are checked.
    """
    from platform_unit.validity import validity

    if platform is None or waves is None:
        out = validity(
            heave_m=cols["heave_m"],
            roll_rad=cols["roll_rad"],
            pitch_rad=cols["pitch_rad"],
            freeboard_m=math.inf,
            radius_m=0.0,
        )
    else:
        if db is None:
            from platform_unit.database import load_database

            db = load_database(platform.database)
        if record is None:
            from platform_unit.waves import realise

            # the waves only: the validity needs no excitation force
            record = realise(waves, db, dt=platform.internal_step_s, excitation=False)
        out = platform_validity(db, waves, record, t, cols)
        out["wave_record_length_s"] = record.duration_s
        repeat = wave_repeat_warning(waves, duration_s)
        if repeat is not None:
            out["validity_warnings"].append(repeat)
    return out


def run_platform(scenario: Scenario, out_dir: Path, *, progress: bool = True) -> dict[str, Any]:
    """Run a platform-only scenario; write files to ``out_dir``; return the summary.

    The scenario is expected to have passed :func:`check_platform`.
    """
    from platform_unit.cummins import CumminsModel
    from platform_unit.database import DatabaseError

    started = time.perf_counter()
    sim = scenario.simulation
    pp = scenario.platform
    dt = pp.internal_step_s
    n_total = round(sim.duration_s / dt)
    every = round(scenario.output.interval_s / dt)
    repeat = wave_repeat_warning(scenario.waves, sim.duration_s)
    if repeat is not None:
        log.warning("%s: %s", scenario.name, repeat)
    try:
        model = CumminsModel(pp, scenario.waves)
    except DatabaseError as exc:  # checked before the run; kept for direct callers
        raise UserError(str(exc)) from None
    load = scenario.tether_load
    f0 = np.asarray(load.force_n, dtype=float)
    fa = np.asarray(load.amplitude_n, dtype=float)
    omega_l = 2 * math.pi * load.frequency_hz
    n_rec = n_total // every + 1
    # the records go to the file in blocks; the analysis keeps the time, the motions and
    # the wave elevation of the whole run (its statistics and spectra span the record)
    writer = TimeSeriesWriter(
        out_dir,
        COLUMNS,
        COLUMN_DOCS,
        fmt=scenario.output.timeseries,
        digits=CSV_DIGITS,
        block_rows=scenario.output.block_rows,
    )
    block = np.zeros((min(n_rec, scenario.output.block_rows), len(COLUMNS)))
    kept = np.zeros((n_rec, len(_KEPT)))
    i_dof, i_exit, i_wave, i_force = 1, _I_EXIT, _I_WAVE, _I_FORCE
    filled = [0, 0]  # rows in the block, rows recorded

    def record(o: Any) -> None:
        row = block[filled[0]]
        row[0] = o.time_s
        row[i_dof : i_dof + 6] = o.nu
        row[i_exit : i_exit + 3] = o.exit_point
        row[i_exit + 3 : i_exit + 6] = o.exit_velocity
        row[i_wave] = o.wave_elevation
        row[i_force : i_force + 3] = o.tether_force
        if not np.isfinite(row).all():  # the sample is not kept
            raise RunError(nonfinite_message(row, COLUMNS, "the platform unit"), time_s=o.time_s)
        kept[filled[1]] = row[_KEPT]
        filled[0] += 1
        filled[1] += 1
        if filled[0] == len(block):
            flush()

    def flush() -> None:
        writer.append(block[: filled[0]])
        filled[0] = 0

    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=n_total, unit="step", desc=scenario.name, leave=False)
        except ImportError:  # pragma: no cover
            bar = None
    t0 = time.perf_counter()
    try:
        model.reset()
        record(model.outputs())
        force = f0.copy()
        for k in range(n_total):
            if omega_l > 0:
                force = f0 + fa * math.sin(omega_l * k * dt)
            o = model.step(dt, force)
            if (k + 1) % every == 0:
                record(o)
            if (k + 1) % 256 == 0:
                interrupt.check((k + 1) * dt)
                if bar is not None and (k + 1) % 2048 == 0:
                    bar.update(2048)
        flush()
    except BaseException:  # failed or interrupted: the blocks so far are kept
        flush()
        writer.close(failed=True)
        raise
    finally:
        if bar is not None:
            bar.close()
    writer.close()
    wall = time.perf_counter() - t0
    data = kept[: filled[1]]  # columns _KEPT: t, the motions, the wave elevation, exit z

    t = data[:, 0]
    steady = t >= sim.transient_s
    if steady.sum() < STATISTICS_SAMPLES:  # (refused by check_platform; direct callers)
        log.warning(
            "%s: statistics over the whole run (too short after the transient)", scenario.name
        )
        steady = np.ones_like(t, dtype=bool)
    stats: dict[str, float] = {}
    for j, name in enumerate(DOF_COLUMNS):
        x = data[steady, 1 + j]
        values = {
            "mean": x.mean(),
            "std": x.std(),
            "min": x.min(),
            "max": x.max(),
            "max_abs": np.abs(x).max(),
            "significant_amplitude": 2 * x.std(),
        }
        stats.update({stat_key(name, k): float(v) for k, v in values.items()})
    eta = data[:, _K_WAVE]
    hs_measured = float(4 * eta.std())
    summary: dict[str, Any] = {
        "status": "ok",
        "name": scenario.name,
        "kind": "platform",
        "sim_time_s": float(t[-1]),
        **run_times(started, t0, wall, float(t[-1])),
        "wave_hs_measured_m": hs_measured,
        "wave_hs_target_m": scenario.waves.significant_height_m if scenario.waves.enabled else 0.0,
        "internal_step_s": dt,
        "radiation_states": model.radiation.n_states,
        "window_start_s": float(t[steady][0]),
        "window_end_s": float(t[steady][-1]),
        **stats,
        "database": str(model.db.source),
    }
    cols = {name: data[steady, 1 + j] for j, name in enumerate(DOF_COLUMNS)}
    cols["exit_point_z_m"] = data[steady, _K_EXIT_Z]
    summary.update(
        run_validity(
            t[steady],
            cols,
            platform=pp,
            waves=scenario.waves,
            duration_s=sim.duration_s,
            db=model.db,
            record=model.waves,
        )
    )
    from orchestrator.runs.figures import TIME, WAVE, run_figures

    rec = {TIME: t, WAVE: data[:, _K_WAVE]}
    rec.update({name: data[:, 1 + j] for j, name in enumerate(DOF_COLUMNS)})
    summary["spectra"], _ = run_figures(
        out_dir,
        rec,
        scenario,
        {"statistics_after_s": float(sim.transient_s)},
        plot=scenario.output.plots,
        keep=False,
    )
    summary["wall_time_s"] = time.perf_counter() - started
    summary["scenario"] = scenario.to_dict()
    return summary
