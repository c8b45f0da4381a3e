"""Checks shared by the runners: the size of a run, the wave band, finite outputs.

The size of a run is estimated before it starts (:func:`size_problems`, called by every
kind's check, hence by ``validate`` and ``run`` alike), in three measures, each against a
limit the user can raise:

* memory: the recorded rows, the wave record and the arrays built from them, in bytes,
  against ``simulation.max_memory_mb`` (default a quarter of the machine's memory,
  :func:`memory_limit_mb`);
* output disk: rows x columns x bytes per value of the chosen ``output.timeseries``
  format (:data:`FORMAT_VALUE_BYTES`), against ``simulation.max_output_mb`` (default
  :data:`DEFAULT_MAX_OUTPUT_MB`) and, given the output folder (``run``), the free space of
  its file system;
* wall time: the steps of the run at a conservative rate per kind of step
  (:data:`STEPS_PER_S`), against ``simulation.max_wall_time_h`` (default
  :data:`DEFAULT_MAX_WALL_TIME_H`).

A run above a limit is refused with the YAML path of the setting that makes it large, the
limit and how to raise it. The estimates are deliberately generous (copies included, the
slow end of the stepping rates): a refused run would not have fitted, an accepted one fits
with margin.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.errors import Problem, RunError

#: Bytes per recorded value (float64).
VALUE_BYTES = 8
#: Copies of the recorded table a run holds at once (buffer, stacked chunks, metrics).
RECORD_COPIES = 3
#: Values per wave-record sample: the elevation, six excitation forces and the
#: temporaries of their synthesis (one column at a time).
WAVE_SAMPLE_VALUES = 10
#: Fraction of the physical memory a run may use by default.
DEFAULT_MEMORY_FRACTION = 0.25
_FALLBACK_MEMORY_MB = 4096.0


#: Cap of the counts estimated (rows, samples): a ratio of a huge length to a tiny step
#: overflows to infinity, which has no integer.
_MANY = 1e300


def machine_memory_mb() -> float:
    """The physical memory of this machine [MB] (4096 MB if the system does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError, AttributeError):
        return _FALLBACK_MEMORY_MB


def memory_limit_mb(max_memory_mb: float | None) -> float:
    """The memory limit of a run [MB]: ``simulation.max_memory_mb`` or its default."""
    if max_memory_mb is not None:
        return float(max_memory_mb)
    return DEFAULT_MEMORY_FRACTION * machine_memory_mb()


def record_rows(duration_s: float, interval_s: float) -> int:
    """Rows recorded over ``duration_s`` every ``interval_s`` (the start included)."""
    return math.floor(min(duration_s / interval_s, _MANY)) + 1


def wave_record_length(scenario: Any) -> float:
    """Length [s] of the wave record of a builtin platform: ``waves.record_length_s``, else
    the fixed default (:func:`platform_unit.waves.record_length`), the same for every run
    duration (the run only cuts the record, rule (m) of docs/reliability.md)."""
    from platform_unit.waves import record_length

    return record_length(scenario.waves)


def wave_samples(scenario: Any) -> int:
    """Samples of the wave record of a builtin platform."""
    return math.ceil(min(wave_record_length(scenario) / scenario.platform.internal_step_s, _MANY))


def wave_sample_bytes(scenario: Any) -> int:
    """Bytes a builtin platform holds per wave-record sample: the record and, with the
    viscous drag on the wave kinematics, the particle velocities at every strip and the
    keel (``platform.drag_strips`` + 1) and their vertical counterparts while they are
    synthesised."""
    values = WAVE_SAMPLE_VALUES
    pp = scenario.platform
    if pp.viscous_drag and pp.drag_wave_kinematics:
        values += 2 * (pp.drag_strips + 1)
    return values * VALUE_BYTES


def wave_repeat_warning(waves: Any, duration_s: float) -> str | None:
    """The warning of a run of ``duration_s`` [s] longer than the record of ``waves`` (a
    :class:`~platform_unit.parameters.WaveParameters`: the waves repeat), else None."""
    from platform_unit.waves import record_length

    length = record_length(waves)
    if not waves.enabled or duration_s <= length:
        return None
    why = "waves.record_length_s" if waves.record_length_s is not None else "default"
    return (
        f"the run ({duration_s:g} s) is longer than its wave record ({length:g} s, {why}): "
        f"the sea state repeats every {length:g} s (set waves.record_length_s for a longer "
        "record; its memory is counted against simulation.max_memory_mb)"
    )


#: Simulated time per figure-eight assumed for the head a streamed kite run keeps (the
#: samples up to the end of the steady window, :mod:`orchestrator.analysis.stream`) [s];
#: about twice the longest figure-eight of the studies.
HEAD_S_PER_FIGURE_EIGHT = 100.0
#: Time-series formats written block by block (the record is not held in memory).
STREAMED_FORMATS = ("parquet", "csv")


#: Bytes per recorded value in the file of each ``output.timeseries`` format, an upper
#: bound: Parquet float64 before compression; CSV text of 9 significant digits (sign,
#: point, exponent and separator: 17 characters); npz float32 before compression; none.
FORMAT_VALUE_BYTES: dict[str, int] = {"parquet": 8, "csv": 17, "npz": 4, "none": 0}
#: Default of ``simulation.max_output_mb`` [MB]: 10 GB, about thirty times the time
#: series of a 24-hour coupled run recorded every 0.1 s (864,000 rows of about 50 values
#: as Parquet, 350 MB); a larger file is more likely a mistyped length than a plan.
DEFAULT_MAX_OUTPUT_MB = 10000.0
#: Default of ``simulation.max_wall_time_h`` [h]: a day; the longest study runs take
#: minutes, so a run expected to step for more than a day is more likely a mistyped
#: length or step than a plan.
DEFAULT_MAX_WALL_TIME_H = 24.0
#: Conservative stepping rates [steps per wall-clock second] of the master's kinds of
#: step, the slow end of what one core of a shared 2-core machine reaches (the estimate of
#: a run's wall time is an upper bound): one unit's communication step through the master
#: (about 12,000 per second for the builtin FMUs through fmpy, more in process) and a
#: recorded row written. The internal steps of each unit kind are counted at the rate its
#: spec declares (:attr:`orchestrator.units.spec.UnitSpec.steps_per_s`; the kite's RK4
#: step about 140,000 per second measured in compiled batches, the platform's step about
#: 4,000 per second in the platform runner's Python loop).
STEPS_PER_S: dict[str, float] = {
    "exchange": 2_000.0,
    "row": 50_000.0,
}
_STEP_WHAT = {
    "exchange": "unit communication steps (coupling.step_s)",
    "row": "recorded rows (output.interval_s)",
}


def steps_per_s(kind: str) -> float:
    """The conservative rate [1/s] of a kind of step: of :data:`STEPS_PER_S`, else the
    internal steps of the unit kind ``kind`` (its spec's ``steps_per_s``)."""
    if kind in STEPS_PER_S:
        return STEPS_PER_S[kind]
    from orchestrator.units.registry import unit_spec

    rate = unit_spec(kind).steps_per_s
    if rate is None:
        raise ValueError(f"unit {kind!r} declares no rate of its internal steps")
    return rate


def _step_what(kind: str) -> str:
    if kind in _STEP_WHAT:
        return _STEP_WHAT[kind]
    from orchestrator.units.registry import unit_spec

    spec = unit_spec(kind)
    return f"{kind} steps ({spec.internal_step or spec.counted_step})"


def _amount(x: float) -> str:
    """A count or size for a message: digits with thousands separators, or three
    significant digits beyond 10^15 (a mistyped length makes numbers of 300 digits)."""
    return f"{x:,.0f}" if abs(x) < 1e15 else f"{x:.3g}"


def output_limit_mb(max_output_mb: float | None) -> float:
    """The output limit of a run [MB]: ``simulation.max_output_mb`` or its default."""
    return DEFAULT_MAX_OUTPUT_MB if max_output_mb is None else float(max_output_mb)


def wall_time_limit_h(max_wall_time_h: float | None) -> float:
    """The wall-time limit of a run [h]: ``simulation.max_wall_time_h`` or its default."""
    return DEFAULT_MAX_WALL_TIME_H if max_wall_time_h is None else float(max_wall_time_h)


def free_disk_mb(path: str | Path) -> float | None:
    """Free space [MB] of the file system that holds ``path`` (its nearest existing
    parent when it does not exist yet); None if the system does not say."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return shutil.disk_usage(p).free / 2**20
    except OSError:
        return None


def wall_time_s(steps: Iterable[tuple[str, float]]) -> float:
    """Expected wall time [s] of ``steps`` ((kind of step, number) pairs, kinds of
    :data:`STEPS_PER_S`) at the conservative rates."""
    return sum(n / steps_per_s(kind) for kind, n in steps)


def size_problems(
    scenario: Any,
    *,
    duration_s: float | None,
    duration_key: str,
    columns: int,
    waves: bool,
    held_columns: int = 0,
    kite: bool = True,
    interval_s: float | None = None,
    wave_units: Sequence[Any] | None = None,
    steps: Iterable[tuple[str, float]] = (),
    out_dir: str | Path | None = None,
) -> list[Problem]:
    """The run of ``scenario`` over ``duration_s`` must fit the memory, output and
    wall-time limits (``simulation.max_memory_mb``, ``max_output_mb``, ``max_wall_time_h``).

    ``columns``: recorded values per row (every ``interval_s``, default
    ``output.interval_s``); ``waves``: whether a builtin platform synthesises a wave
    record (``wave_units``: the records with ``platform`` and ``waves`` sections of each
    such unit, default the scenario's own); ``duration_key``: the YAML path that sets the
    length; ``steps``: the (kind of step, number) pairs the stepping makes
    (:data:`STEPS_PER_S`; the recorded rows are added); ``out_dir``: the output folder,
    whose file system must have room for the time series.
    A run streamed to its file (``output.timeseries`` parquet or csv) holds a block of
    ``output.block_rows`` rows, the head of a kite run (``kite``: up to the end of the
    steady window, :data:`HEAD_S_PER_FIGURE_EIGHT` per figure-eight after the transient)
    and ``held_columns`` values of every row (what its analysis keeps of the whole run);
    an npz or unwritten one holds the whole record.
    """
    if duration_s is None:
        return []
    sim, out = scenario.simulation, scenario.output
    interval = out.interval_s if interval_s is None else interval_s
    rows = record_rows(duration_s, interval)
    problems = _memory_problems(
        scenario,
        duration_s,
        duration_key,
        rows,
        columns,
        held_columns,
        kite,
        wave_units if wave_units is not None else ([scenario] if waves else []),
    )
    fmt = out.timeseries
    file_mb = rows * columns * FORMAT_VALUE_BYTES.get(fmt, 8) / 2**20
    limit = output_limit_mb(sim.max_output_mb)
    what = f"{_amount(rows)} rows of {columns} values as {fmt}"
    if file_mb > limit:
        problems.append(
            Problem(
                duration_key,
                f"the run would write about {_amount(file_mb)} MB of time series ({what}), "
                f"above simulation.max_output_mb = {_amount(limit)} MB; shorten it, record "
                "less often (output.interval_s), choose output.timeseries: none or raise "
                "simulation.max_output_mb",
            )
        )
    elif out_dir is not None and file_mb > 0:
        free = free_disk_mb(out_dir)
        if free is not None and file_mb > free:
            problems.append(
                Problem(
                    duration_key,
                    f"the run would write about {_amount(file_mb)} MB of time series ({what}), "
                    f"more than the {_amount(free)} MB free on the file system of {out_dir}; "
                    "shorten it, record less often (output.interval_s) or write elsewhere",
                )
            )
    work = [*steps, ("row", rows)]
    hours = wall_time_s(work) / 3600.0
    limit_h = wall_time_limit_h(sim.max_wall_time_h)
    if hours > limit_h:
        kind, n = max(work, key=lambda kn: kn[1] / steps_per_s(kn[0]))
        problems.append(
            Problem(
                duration_key,
                f"the run would step for about {hours:.3g} h ({_amount(n)} "
                f"{_step_what(kind)} at a conservative {steps_per_s(kind):,.0f} per second), "
                f"above simulation.max_wall_time_h = {limit_h:g} h; shorten it or raise "
                "simulation.max_wall_time_h",
            )
        )
    return problems


def _memory_problems(
    scenario: Any,
    duration_s: float,
    duration_key: str,
    rows: int,
    columns: int,
    held_columns: int,
    kite: bool,
    wave_units: Sequence[Any],
) -> list[Problem]:
    """The memory part of :func:`size_problems`."""
    limit = memory_limit_mb(scenario.simulation.max_memory_mb)
    out = scenario.output
    if out.timeseries in STREAMED_FORMATS:
        head_rows = 0
        if kite:
            sim = scenario.simulation
            head_s = sim.transient_s + HEAD_S_PER_FIGURE_EIGHT * (sim.figure_eights + 1)
            head_rows = record_rows(min(duration_s, head_s), out.interval_s)
        values = (min(rows, out.block_rows) * RECORD_COPIES + head_rows) * columns
        values += rows * held_columns
    else:
        values = rows * columns * RECORD_COPIES
    record_mb = values * VALUE_BYTES / 2**20
    n_wave, wave_mb = 0, 0.0
    for unit in wave_units:
        n = wave_samples(unit)
        n_wave += n
        wave_mb += n * wave_sample_bytes(unit) / 2**20
    total = record_mb + wave_mb
    if total <= limit:
        return []
    if wave_mb > record_mb:
        key = "waves.record_length_s"  # the record's length does not follow the run
        what = f"a wave record of {_amount(n_wave)} samples (platform.internal_step_s)"
    else:
        key = duration_key
        what = (
            f"{_amount(rows)} recorded rows of {columns} values "
            "(output.interval_s, output.timeseries)"
        )
    return [
        Problem(
            key,
            f"the run would need about {_amount(total)} MB ({what}), above "
            f"simulation.max_memory_mb = {_amount(limit)} MB; shorten it, record less often "
            "or raise simulation.max_memory_mb",
        )
    ]


def setup_problems(
    records: Mapping[str, Any], start: Callable[..., Any], what: str
) -> list[Problem]:
    """A unit must start with its parameter sections ``records`` (section -> record):
    ``start(*records.values())`` makes the unit. A value too small or too large for its
    set-up (an overflow, a division by zero) is one problem named by its YAML path
    (:func:`orchestrator.scenario.schema.arithmetic_problem`); ``what`` names the set-up."""
    try:
        start(*records.values())
    except ArithmeticError as exc:
        from dataclasses import fields

        from orchestrator.scenario.schema import arithmetic_problem

        def trial(values: dict[str, dict[str, Any]]) -> Any:
            return start(*(type(r)(**values[k]) for k, r in records.items()))

        values = {k: {f.name: getattr(r, f.name) for f in fields(r)} for k, r in records.items()}
        defaults = {k: {f.name: f.default for f in fields(r)} for k, r in records.items()}
        return [arithmetic_problem(trial, values, defaults, exc, what)]
    return []


def wave_band_problems(scenario: Any, duration_s: float | None, omega_max_db: float | None):
    """The peak of the wave spectrum must lie inside the band the record represents.

    The record of length T holds the components k 2 pi / T up to the highest frequency
    (``waves.max_frequency_rad_s``, at most the database's and the Nyquist frequency of
    the internal step); a peak outside [2 pi / T, omega_max] would be renormalised away.
    The lower end is checked for a record length the user sets (``waves.record_length_s``;
    the default record, two hours, resolves every peak period the upper end admits).
    """
    w = scenario.waves
    if not w.enabled:
        return []
    w_max = w.max_frequency_rad_s
    if omega_max_db is not None:
        w_max = min(w_max, omega_max_db)
    w_max = min(w_max, math.pi / scenario.platform.internal_step_s * 0.999)
    w_p = 2.0 * math.pi / w.peak_period_s
    problems = []
    if w_p > w_max:
        problems.append(
            Problem(
                "waves.peak_period_s",
                f"got {w.peak_period_s!r} s (peak {w_p:.3g} rad/s), expected at least "
                f"{2 * math.pi / w_max:.3g} s: the highest represented wave frequency is "
                f"{w_max:.3g} rad/s (waves.max_frequency_rad_s, the database, the "
                "internal step)",
            )
        )
    length = w.record_length_s
    if length is not None and w_p < 2.0 * math.pi / length:
        problems.append(
            Problem(
                "waves.record_length_s",
                f"the wave record of {length:g} s resolves no frequency below "
                f"{2 * math.pi / length:.3g} rad/s, above the spectral peak {w_p:.3g} rad/s "
                f"(peak_period_s = {w.peak_period_s!r} s); make the record longer than Tp",
            )
        )
    return problems


def first_nonfinite(data: np.ndarray) -> tuple[int, int] | None:
    """(row, column) of the first non-finite value of ``data`` (rows, columns), or None."""
    if data.size == 0:
        return None
    if np.isfinite(np.sum(data)):  # a non-finite value makes the sum non-finite
        return None
    bad = ~np.isfinite(data)
    rows = np.flatnonzero(bad.any(axis=1))
    if rows.size == 0:
        return None
    i = int(rows[0])
    return i, int(np.flatnonzero(bad[i])[0])


def nonfinite_message(row: np.ndarray, columns: Sequence[str], who: str) -> str:
    """The failure of a non-finite output: which columns, which value."""
    bad = [f"{c} = {row[j]}" for j, c in enumerate(columns) if not np.isfinite(row[j])]
    shown = ", ".join(bad[:4]) + (f" and {len(bad) - 4} more" if len(bad) > 4 else "")
    return f"{who} returned non-finite outputs ({shown})"


def finite_sink(
    target: Callable[[np.ndarray], None], columns: Sequence[str], who: str
) -> Callable[[np.ndarray], None]:
    """A sink that hands ``target`` the blocks of a streamed run up to its first
    non-finite value and then raises :class:`~orchestrator.errors.RunError` (at that
    sample's time, the columns named); nothing after it is handed on, even if the
    recorder calls again (its last flush as the run unwinds)."""
    stopped = [False]

    def sink(block: np.ndarray) -> None:
        if stopped[0]:
            return
        bad = first_nonfinite(block)
        if bad is None:
            target(block)
            return
        row, _ = bad
        stopped[0] = True
        if row:
            target(block[:row])
        raise RunError(nonfinite_message(block[row], columns, who), time_s=float(block[row, 0]))

    return sink


__all__ = [
    "DEFAULT_MAX_OUTPUT_MB",
    "DEFAULT_MAX_WALL_TIME_H",
    "FORMAT_VALUE_BYTES",
    "STEPS_PER_S",
    "finite_sink",
    "first_nonfinite",
    "free_disk_mb",
    "machine_memory_mb",
    "memory_limit_mb",
    "nonfinite_message",
    "output_limit_mb",
    "record_rows",
    "setup_problems",
    "size_problems",
    "steps_per_s",
    "wall_time_limit_h",
    "wall_time_s",
    "wave_band_problems",
    "wave_record_length",
    "wave_repeat_warning",
    "wave_samples",
]
