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


__all__ = [
    "MOTION_STATISTICS",
    "RENAMED_COLUMNS",
    "RENAMED_KEYS",
    "modern_column",
    "modern_row",
    "modern_summary",
    "stat_key",
]
