"""Checks shared by the runners: the size of a run, the wave band, finite outputs.

The size of a run is estimated before it starts (:func:`size_problems`, called by every
kind's check, hence by ``validate`` and ``run`` alike): the recorded rows, the wave record
and the arrays built from them, in bytes, against ``simulation.max_memory_mb`` (default a
quarter of the machine's memory, :func:`memory_limit_mb`). A run above the limit is
refused with the YAML path of the setting that makes it large; the user can raise the
limit. The estimates are deliberately generous (copies included): a refused run would not
have fitted, an accepted one fits with margin.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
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
    return math.floor(duration_s / interval_s) + 1


def wave_record_length(scenario: Any) -> float:
    """Length [s] of the wave record of a builtin platform: ``waves.record_length_s``, else
    the fixed default (:func:`platform_unit.waves.record_length`), the same for every run
    duration (the run only cuts the record, rule (m) of docs/reliability.md)."""
    from platform_unit.waves import record_length

    return record_length(scenario.waves)


def wave_samples(scenario: Any) -> int:
    """Samples of the wave record of a builtin platform."""
    return math.ceil(wave_record_length(scenario) / scenario.platform.internal_step_s)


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


def size_problems(
    scenario: Any,
    *,
    duration_s: float | None,
    duration_key: str,
    columns: int,
    waves: bool,
    held_columns: int = 0,
    kite: bool = True,
) -> list[Problem]:
    """The run of ``scenario`` over ``duration_s`` must fit the memory limit.

    ``columns``: recorded values per row; ``waves``: whether a builtin platform
    synthesises a wave record; ``duration_key``: the YAML path that sets the length.
    A run streamed to its file (``output.timeseries`` parquet or csv) holds a block of
    ``output.block_rows`` rows, the head of a kite run (``kite``: up to the end of the
    steady window, :data:`HEAD_S_PER_FIGURE_EIGHT` per figure-eight after the transient)
    and ``held_columns`` values of every row (what its analysis keeps of the whole run);
    an npz or unwritten one holds the whole record.
    """
    if duration_s is None:
        return []
    limit = memory_limit_mb(scenario.simulation.max_memory_mb)
    out = scenario.output
    rows = record_rows(duration_s, out.interval_s)
    if out.timeseries in STREAMED_FORMATS:
        sim = scenario.simulation
        head_rows = 0
        if kite:
            head_s = sim.transient_s + HEAD_S_PER_FIGURE_EIGHT * (sim.figure_eights + 1)
            head_rows = record_rows(min(duration_s, head_s), out.interval_s)
        values = (min(rows, out.block_rows) * RECORD_COPIES + head_rows) * columns
        values += rows * held_columns
    else:
        values = rows * columns * RECORD_COPIES
    record_mb = values * VALUE_BYTES / 2**20
    n_wave = wave_samples(scenario) if waves else 0
    wave_mb = n_wave * wave_sample_bytes(scenario) / 2**20
    total = record_mb + wave_mb
    if total <= limit:
        return []
    if wave_mb > record_mb:
        key = "waves.record_length_s"  # the record's length does not follow the run
        what = f"a wave record of {n_wave:,} samples (platform.internal_step_s)"
    else:
        key = duration_key
        what = f"{rows:,} recorded rows of {columns} values (output.interval_s, output.timeseries)"
    return [
        Problem(
            key,
            f"the run would need about {total:,.0f} MB ({what}), above "
            f"simulation.max_memory_mb = {limit:,.0f} MB; shorten it, record less often "
            "or raise simulation.max_memory_mb",
        )
    ]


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
    "finite_sink",
    "first_nonfinite",
    "machine_memory_mb",
    "memory_limit_mb",
    "nonfinite_message",
    "record_rows",
    "size_problems",
    "wave_band_problems",
    "wave_record_length",
    "wave_repeat_warning",
    "wave_samples",
]
