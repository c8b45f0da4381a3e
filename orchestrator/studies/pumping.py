"""The pumping-cycle studies: the cycle through the FMUs and in process, the quasi-steady
cross-check and the wave-compensating winch with and without compensation.

Each function takes a ``kind: system`` scenario with a builtin winch (as plain data, the
YAML read) and runs it with :func:`orchestrator.runs.system.simulate_system`; the metrics
are those of :mod:`orchestrator.analysis.cycle`. ``benchmarks/pumping_study.py`` runs them
on the project's scenarios and prints the tables of the README.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.analysis.cycle import (
    cycle_metrics,
    cycle_series,
    fixed_length_metrics,
    quasi_steady_cycle,
)


def fmu_of_builtin() -> dict[str, str]:
    """The builtin unit kind -> the model name of its FMU (the units' specs)."""
    from orchestrator.units.registry import unit_registry

    return {n: s.fmu.model_name for n, s in unit_registry().items() if s.fmu is not None}


def with_fmus(data: Mapping[str, Any], fmus: Mapping[str, Path]) -> dict[str, Any]:
    """The system ``data`` with every builtin unit replaced by its FMU, the scenario's
    sections (and the unit's overrides) as the FMU's parameter values."""
    from orchestrator.interop.fmu_build import builtin_parameters
    from orchestrator.scenario.model import scenario_from_data

    resolved = scenario_from_data(dict(data))
    duration = resolved.simulation.duration_s
    out = copy.deepcopy(dict(data))
    units = []
    for unit, record in zip(out["units"], resolved.units, strict=True):
        if record.builtin is None:
            units.append(unit)
            continue
        sections = resolved.sections(record)
        view = _Sections(resolved, sections)
        units.append(
            {
                "name": record.name,
                "fmu": str(fmus[fmu_of_builtin()[record.builtin]]),
                "parameters": builtin_parameters(record.builtin, view, duration),
            }
        )
    out["units"] = units
    return out


class _Sections:
    """A scenario whose sections are those of one unit (its overrides applied)."""

    def __init__(self, scenario: Any, sections: Mapping[str, Any]):
        self._scenario, self._sections = scenario, sections

    def __getattr__(self, name: str) -> Any:
        if name in self._sections:
            return self._sections[name]
        return getattr(self._scenario, name)


def run(data: Mapping[str, Any]) -> tuple[dict[str, Any], np.ndarray, dict[str, np.ndarray]]:
    """Run a system; its cycle (or fixed-length) metrics, time and named series."""
    from orchestrator.runs.system import simulate_system
    from orchestrator.scenario.model import scenario_from_data

    res = simulate_system(scenario_from_data(dict(data)))
    series = cycle_series(res["columns"], res["data"])
    if series is None:
        raise ValueError("the system records no winch (winch.phase and its companions)")
    t, named = series
    metrics = cycle_metrics(t, named)
    if metrics["n_cycles"] == 0:
        metrics.update(fixed_length_metrics(t, named))
    metrics["wall_time_s"] = res["wall_time_s"]
    return metrics, t, named


def fmu_comparison(data: Mapping[str, Any], fmus: Mapping[str, Path]) -> dict[str, dict]:
    """The cycle metrics of ``data`` in process and through the FMUs."""
    return {"inprocess": run(data)[0], "fmu": run(with_fmus(data, fmus))[0]}


def quasi_steady_comparison(data: Mapping[str, Any]) -> dict[str, float]:
    """The simulated cycle against :func:`quasi_steady_cycle` at the run's mean flight
    angles (elevation per phase, the mean cos(azimuth) of the reel-out)."""
    from orchestrator.scenario.model import scenario_from_data

    metrics, _, s = run(data)
    if "theta" not in s or "phi" not in s:
        raise ValueError("the quasi-steady comparison needs kite.kite.theta and kite.kite.phi")
    phase = np.rint(s["phase"]).astype(int)
    out_, in_ = phase == 0, phase == 2
    from orchestrator.units.kite import SPEC as KITE
    from orchestrator.units.winch import SPEC as WINCH

    scenario = scenario_from_data(dict(data))
    kite_unit = next(u for u in scenario.units if u.builtin == KITE.name)
    winch_unit = next(u for u in scenario.units if u.builtin == WINCH.name)
    qs = quasi_steady_cycle(
        scenario.sections(kite_unit)[KITE.section],
        scenario.sections(winch_unit)[WINCH.section],
        elevation_out_rad=float(s["theta"][out_].mean()),
        elevation_in_rad=float(s["theta"][in_].mean()),
        azimuth_out_rad=float(np.arccos(np.cos(s["phi"][out_]).mean())),
    )
    return {
        **qs,
        "elevation_out_rad": float(s["theta"][out_].mean()),
        "elevation_in_rad": float(s["theta"][in_].mean()),
        "cos_azimuth_out": float(np.cos(s["phi"][out_]).mean()),
        "cycle_power_mean_kW": metrics["cycle_power_mean_kW"],
        "reel_out_force_mean_kN": metrics["reel_out_force_mean_kN"],
        "reel_in_force_mean_kN": metrics["reel_in_force_mean_kN"],
        "difference_pct": 100.0
        * (qs["qs_cycle_power_mean_kW"] / metrics["cycle_power_mean_kW"] - 1.0),
    }


def compensation_comparison(
    data: Mapping[str, Any], gains: Sequence[float] = (0.0, 1.0)
) -> dict[float, dict[str, Any]]:
    """The metrics of ``data`` with each ``winch.compensation_gain`` of ``gains``."""
    from orchestrator.units.winch import SPEC as WINCH

    out = {}
    for g in gains:
        d = copy.deepcopy(dict(data))
        d.setdefault(WINCH.section, {})["compensation_gain"] = float(g)
        out[float(g)] = run(d)[0]
    return out


__all__ = [
    "compensation_comparison",
    "fmu_comparison",
    "fmu_of_builtin",
    "quasi_steady_comparison",
    "run",
    "with_fmus",
]
