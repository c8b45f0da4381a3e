"""One vocabulary for the names of results: time-series columns, summary keys, table
headers (documented once, for users, in docs/results.md).

Rules:

* A quantity has one name wherever it appears (a column of every kind of run, a key of
  ``summary.json``, a header of every table a command writes), and the name ends with
  its unit: ``t_s``, ``exit_point_x_m``, ``tether_force_x_N``, ``surge_rate_m_s``,
  ``tether_force_mean_kN``, ``f_traj_hz`` (hertz is written ``hz``), ``eta_m_per_kN``; a
  dimensionless quantity has no suffix (``n_figure_eights``, ``deck_wetting_fraction``).
* Statistics of a quantity are flat keys ``<quantity>_<statistic>_<unit>``
  (``heave_std_m``, ``sway_peak_m``, ``pitch_max_abs_rad``); a table row uses the same
  keys as the summary it comes from (``tether_length_m``, not ``L_m``).
* ``duration_s`` is the requested run length (the scenario's ``simulation.duration_s``);
  ``sim_time_s`` is the simulated time a run reached.
* A command option means the same in every command (``--workers N``: parallel processes).

The unit and meaning of a summary key (:func:`key_unit`, :func:`key_description`) come
from its suffix and from :data:`KEY_UNITS` and :data:`KEY_DESCRIPTIONS` (the run report
and ``compare`` show them); a key with neither is of unknown unit (``None``), which is
not the same as dimensionless (``"-"``).

Saved results written under earlier names still load: :func:`modern_summary` and
:func:`modern_column` map them (used by
:func:`orchestrator.analysis.results.load_run`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

#: Earlier time-series column names -> their names now.
RENAMED_COLUMNS: dict[str, str] = {
    "time_s": "t_s",
    "exit_x_m": "exit_point_x_m",
    "exit_y_m": "exit_point_y_m",
    "exit_z_m": "exit_point_z_m",
    "exit_vx_m_s": "exit_point_vx_m_s",
    "exit_vy_m_s": "exit_point_vy_m_s",
    "exit_vz_m_s": "exit_point_vz_m_s",
    "tether_fx_N": "tether_force_x_N",
    "tether_fy_N": "tether_force_y_N",
    "tether_fz_N": "tether_force_z_N",
    "frequency_Hz": "frequency_hz",
}

#: Earlier summary keys and table headers -> their names now.
RENAMED_KEYS: dict[str, str] = {
    "measured_hs_m": "wave_hs_measured_m",
    "target_hs_m": "wave_hs_target_m",
    "statistics_after_s": "window_start_s",
    "L_m": "tether_length_m",
    "F_mean_kN": "tether_force_mean_kN",
    "peaks_mean_kN": "tether_force_peaks_mean_kN",
    "delta_F_kN": "tether_force_delta_kN",
    "std_peaks_kN": "tether_force_peaks_std_kN",
    "Fy_peak_kN": "tether_force_y_peak_kN",
    "yP_peak_m": "sway_peak_m",
    "span_rad": "span_final_rad",
}

#: The statistics of a motion written per degree of freedom (``<dof>_<stat>_<unit>``).
MOTION_STATISTICS = ("mean", "std", "min", "max", "max_abs", "significant_amplitude")


def stat_key(column: str, stat: str) -> str:
    """The flat key of a statistic of a column: ``stat_key("heave_m", "std")`` is
    ``heave_std_m``, ``stat_key("roll_rad", "max_abs")`` is ``roll_max_abs_rad``."""
    from orchestrator.analysis.results import column_unit

    unit = column_unit(column)
    if unit == "-":
        return f"{column}_{stat}"
    base, _, suffix = column.rpartition("_")
    if unit in ("m/s", "rad/s"):  # two-part suffixes
        base, _, first = base.rpartition("_")
        suffix = f"{first}_{suffix}"
    return f"{base}_{stat}_{suffix}"


def modern_column(name: str) -> str:
    """The name now of a time-series column (an unknown name is returned as it is)."""
    return RENAMED_COLUMNS.get(name, name)


def modern_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """A table row (or any flat mapping) with its earlier keys renamed."""
    out: dict[str, Any] = {}
    for k, v in row.items():
        new = RENAMED_KEYS.get(k, RENAMED_COLUMNS.get(k, k))
        if new not in row or new == k:
            out[new] = v
    return out


def modern_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """``summary.json`` of a run written under earlier names, in today's names.

    Renames the keys of :data:`RENAMED_KEYS`, flattens the platform runs' nested
    ``motion_statistics`` (``{"heave_m": {"std": ...}}`` -> ``heave_std_m``) and drops
    their ``duration_s`` (the requested length, also in ``scenario``). A summary in
    today's names is returned unchanged (as a copy).
    """
    out = modern_row({k: v for k, v in summary.items() if k != "motion_statistics"})
    nested = summary.get("motion_statistics")
    if isinstance(nested, Mapping):
        for column, stats in nested.items():
            if isinstance(stats, Mapping):
                for stat, value in stats.items():
                    out.setdefault(stat_key(column, stat), value)
    if summary.get("kind") == "platform" and "sim_time_s" in summary:
        out.pop("duration_s", None)
    return out


#: Unit suffixes of summary keys beyond those of the columns
#: (:func:`orchestrator.analysis.results.column_unit`), longest first.
KEY_SUFFIX_UNITS = (
    ("_kN2", "kN^2"),
    ("_deg", "deg"),
    ("_kW", "kW"),
    ("_MJ", "MJ"),
    ("_MB", "MB"),
    ("_W", "W"),
    ("_J", "J"),
)

#: Dimensionless marker of :func:`key_unit` (a known quantity without a unit).
DIMENSIONLESS = "-"

#: The unit of keys whose name carries none: dimensionless counts, fractions, ratios
#: and flags (``-``). Nested keys are named by their last part.
KEY_UNITS: dict[str, str] = {
    "n_figure_eights": DIMENSIONLESS,
    "n_force_peaks": DIMENSIONLESS,
    "n_cycles": DIMENSIONLESS,
    "n_periodic_cycles": DIMENSIONLESS,
    "mooring_tension_peak_line": DIMENSIONLESS,
    "duty_cycle": DIMENSIONLESS,
    "cycle_efficiency": DIMENSIONLESS,
    "up_loop": DIMENSIONLESS,
    "cycle_peak_std_over_delta": DIMENSIONLESS,
    "realtime_factor": DIMENSIONLESS,
    "deck_wetting_fraction": DIMENSIONLESS,
    "exit_under_water_fraction": DIMENSIONLESS,
    "radiation_states": DIMENSIONLESS,
    "events_dropped": DIMENSIONLESS,
    "steps": DIMENSIONLESS,
    "iterations": DIMENSIONLESS,
    "steps_without_convergence": DIMENSIONLESS,
    "max_iterations": DIMENSIONLESS,
    "extrapolation_order": DIMENSIONLESS,
    "relaxation": DIMENSIONLESS,
    "tolerance": DIMENSIONLESS,
    "nperseg": DIMENSIONLESS,
    "noverlap": DIMENSIONLESS,
    "segments": DIMENSIONLESS,
    "overlap": DIMENSIONLESS,
    "figure_eights": DIMENSIONLESS,
}

#: The meaning of the summary keys (docs/results.md, "Summary keys", in full).
KEY_DESCRIPTIONS: dict[str, str] = {
    "sim_time_s": "simulated time reached",
    "setup_time_s": "wall time of the set-up (building and initialising the units)",
    "stepping_time_s": "wall time of the stepping",
    "wall_time_s": "wall time of the whole run",
    "realtime_factor": "simulated time / stepping time",
    "f_traj_hz": "figure-eight frequency (from the cycle count)",
    "f_traj_spectral_hz": "figure-eight frequency (from the spectrum)",
    "n_figure_eights": "figure-eights in the steady window",
    "n_force_peaks": "force peaks in the steady window",
    "window_start_s": "start of the steady window",
    "window_end_s": "end of the steady window",
    "tether_force_mean_kN": "mean tether force",
    "tether_force_max_kN": "largest tether force",
    "tether_force_peaks_mean_kN": "mean of the per-figure-eight force peaks",
    "tether_force_peaks_std_kN": "spread of the per-figure-eight force peaks",
    "tether_force_delta_kN": "peaks mean minus mean",
    "tether_force_y_peak_kN": "mean per-figure-eight peak of the lateral force",
    "cycle_peak_std_over_delta": "periodicity of the flight",
    "up_loop": "loop direction (true: up loops)",
    "theta_min_rad": "lowest elevation",
    "theta_max_rad": "highest elevation",
    "phi_min_rad": "smallest azimuth",
    "phi_max_rad": "largest azimuth",
    "span_final_rad": "final azimuth span between the targets",
    "kite_speed_mean_m_s": "mean kite speed",
    "tether_length_m": "tether length (from the scenario)",
    "eta_m_per_kN": "sway_peak_m / tether_force_y_peak_kN",
    "mooring_force_horizontal_mean_kN": "mean horizontal mooring force",
    "mooring_force_horizontal_std_kN": "standard deviation of the horizontal mooring force",
    "mooring_force_horizontal_max_kN": "largest horizontal mooring force",
    "mooring_force_z_std_kN": "standard deviation of the vertical mooring force",
    "wave_record_length_s": "length of the wave record (a longer run repeats it)",
    "wave_hs_measured_m": "significant wave height of the record (4 std of the elevation)",
    "wave_hs_target_m": "the scenario's significant wave height",
    "pitch_max_abs_deg": "largest absolute pitch (validity check)",
    "roll_max_abs_deg": "largest absolute roll (validity check)",
    "heave_max_abs_m": "largest absolute heave (validity check)",
    "freeboard_m": "freeboard of the platform (validity check)",
    "deck_wetting_fraction": "fraction of the time the deck is wet (validity check)",
    "exit_under_water_fraction": "fraction of the time the tether exit point is under water",
    "internal_step_s": "the platform's time step",
    "radiation_states": "states of the radiation model",
    "n_cycles": "complete pumping cycles",
    "n_periodic_cycles": "complete cycles after the first (the metrics' cycles)",
    "cycle_power_mean_kW": "mean power over the periodic cycles",
    "cycle_duration_s": "mean duration of a periodic cycle",
    "cycle_energy_MJ": "net energy per periodic cycle",
    "duty_cycle": "the reel-out's share of the cycle time",
    "cycle_efficiency": "net energy over reel-out energy",
    "first_cycle_duration_s": "duration of the first cycle (from the ideal initial state)",
    "first_cycle_energy_MJ": "net energy of the first cycle",
    "first_cycle_power_mean_kW": "mean power of the first cycle",
    "first_cycle_force_max_kN": "largest tether force in the first cycle",
    "events_dropped": "events beyond the first 100 (counted, not listed)",
}

_STATISTICS = {
    "mean": "mean",
    "std": "standard deviation",
    "min": "smallest value",
    "max": "largest value",
    "max_abs": "largest absolute value",
    "peak": "mean per-figure-eight peak deviation from the mean",
    "significant_amplitude": "significant amplitude (twice the standard deviation)",
}


def key_unit(key: str) -> str | None:
    """The unit of a summary key, dotted for a nested one: from :data:`KEY_UNITS`, else
    its suffix (``tether_force_mean_kN`` -> ``kN``, ``f_traj_hz`` -> ``Hz``,
    ``eta_m_per_kN`` -> ``m/kN``, ``pitch_max_abs_deg`` -> ``deg``), else the unit of the
    quantity it is nested under (``motion_statistics.heave_m.std`` -> ``m``; squared
    under ``band_variance``); :data:`DIMENSIONLESS` for a known dimensionless key, None
    when the unit is not known."""
    from orchestrator.analysis.results import column_unit

    def unit_of(name: str) -> str | None:
        if name in KEY_UNITS:
            return KEY_UNITS[name]
        if name.endswith("_hz"):
            return "Hz"
        if "_per_" in name:
            num, _, den = name.rpartition("_per_")
            top = unit_of(num)
            return None if top in (None, DIMENSIONLESS) else f"{top}/{den}"
        for suffix, unit in KEY_SUFFIX_UNITS:
            if name.endswith(suffix):
                return unit
        unit = column_unit(name)
        if unit != "-":
            return unit
        if name.endswith("_fraction") or name.startswith("n_"):
            return DIMENSIONLESS
        return None

    parts = key.split(".")
    unit = unit_of(parts[-1])
    for parent in reversed(parts[:-1]):  # motion_statistics.heave_m.std: heave_m's unit
        if unit is not None:
            break
        unit = unit_of(parent)
        if unit == DIMENSIONLESS and parent not in KEY_UNITS:
            unit = None
    if "band_variance" in parts[:-1] and unit not in (None, DIMENSIONLESS):
        return f"{unit}^2"  # a variance: the unit squared
    return unit


def key_description(key: str) -> str:
    """The meaning of a summary key (:data:`KEY_DESCRIPTIONS`; a motion statistic
    ``<dof>_<statistic>_<unit>`` is described from its parts), or ``""``."""
    last = key.rsplit(".", 1)[-1]
    if last in KEY_DESCRIPTIONS:
        return KEY_DESCRIPTIONS[last]
    for dof in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        for stat, meaning in _STATISTICS.items():
            for unit in ("m", "rad"):
                if last == f"{dof}_{stat}_{unit}":
                    return f"{dof}: {meaning} over the steady window"
    return ""


__all__ = [
    "DIMENSIONLESS",
    "KEY_DESCRIPTIONS",
    "KEY_SUFFIX_UNITS",
    "KEY_UNITS",
    "MOTION_STATISTICS",
    "RENAMED_COLUMNS",
    "RENAMED_KEYS",
    "key_description",
    "key_unit",
    "modern_column",
    "modern_row",
    "modern_summary",
    "stat_key",
]
