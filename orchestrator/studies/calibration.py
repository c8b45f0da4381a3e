"""Onshore calibration of the kite unit and the onshore length table.

Targets (the only published results tuned to; the paper's other tables stay predictions):

* the paper's onshore tether-force table, released for calibration
  (:data:`ONSHORE_FORCE_TABLE`: F_mean, Peaks_mean and Delta_F at L = 600 ... 1300 m,
  baseline planner), within 5 %, 5 % and 20 % (:data:`TOLERANCES`);
* the figure-eight frequency at 600 m (0.0324 Hz) and 900 m (0.023 Hz), within 8 %;
* a constraint in every evaluation: the frequency-targeting planner flies periodic up-loop
  figure-eights at f* = 0.0305 Hz within 2 % at :data:`PLANNER_LENGTHS`.

The tuned parameters (:data:`TUNED`, with their plausible ranges) are ones the paper does
not publish: the kite's lift and drag coefficients, the tether drag coefficient, the gain
of the turn-rate law and the course controller gain. :func:`calibrate` minimises the
tolerance-scaled deviations (:func:`residuals`) with a bounded least-squares search;
``awe-cosim calibrate-kite`` runs it. docs/kite_unit.md records the result.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from orchestrator.runs import interrupt
from orchestrator.runs.onshore import onshore_metrics
from orchestrator.scenario.model import Scenario

log = logging.getLogger(__name__)

#: The onshore calibration targets (docs/model.md): (quantity, L [m], target, unit).
CALIBRATION_TARGETS: tuple[tuple[str, float, float], ...] = (
    ("tether_force_mean_kN", 900.0, 228.0),
    ("f_traj_hz", 600.0, 0.0324),
    ("f_traj_hz", 900.0, 0.023),
)

TABLE_COLUMNS = (
    "tether_length_m",
    "f_traj_hz",
    "tether_force_mean_kN",
    "tether_force_peaks_mean_kN",
    "tether_force_delta_kN",
    "tether_force_peaks_std_kN",
    "tether_force_y_peak_kN",
    "n_figure_eights",
    "up_loop",
    "theta_min_rad",
    "span_final_rad",
)


def with_length(scenario: Scenario, length_m: float, **controller: Any) -> Scenario:
    """A copy of ``scenario`` with another tether length (and controller fields)."""
    kite = dataclasses.replace(scenario.kite, tether_length_m=float(length_m))
    ctrl = dataclasses.replace(scenario.controller, **controller)
    return dataclasses.replace(
        scenario, name=f"{scenario.name}_L{length_m:.0f}", kite=kite, controller=ctrl
    )


def table_row(length_m: float, m: dict[str, Any]) -> dict[str, Any]:
    """One row of the onshore length table from run metrics."""
    return {
        "tether_length_m": length_m,
        "f_traj_hz": m["f_traj_hz"],
        "tether_force_mean_kN": m["tether_force_mean_kN"],
        "tether_force_peaks_mean_kN": m["tether_force_peaks_mean_kN"],
        "tether_force_delta_kN": m["tether_force_delta_kN"],
        "tether_force_peaks_std_kN": m["tether_force_peaks_std_kN"],
        "tether_force_y_peak_kN": m["tether_force_y_peak_kN"],
        "n_figure_eights": m["n_figure_eights"],
        "up_loop": m["up_loop"],
        "theta_min_rad": m["theta_min_rad"],
        "span_final_rad": m["span_final_rad"],
    }


def length_table(
    base: Scenario,
    lengths: Sequence[float],
    progress: Callable[[float], None] | None = None,
    *,
    done: Mapping[float, dict[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """Onshore metrics for each tether length [m] (base scenario otherwise unchanged).

    ``done``: rows already computed (by length), taken as they are (a resumed table).
    SIGINT or SIGTERM ends the table: the length running gets a row with ``status``
    ``interrupted`` and the ``error``, the lengths not started ``interrupted`` with
    "not run"; every row has a ``status`` (``ok`` when computed).
    """
    from orchestrator.errors import RunInterrupted

    rows = []
    with interrupt.interruptible():
        for L in lengths:
            if done and float(L) in done:
                rows.append(dict(done[float(L)]))
            elif interrupt.requested() is not None:
                rows.append({"tether_length_m": L, "status": "interrupted", "error": "not run"})
            else:
                try:
                    rows.append(
                        {**table_row(L, onshore_metrics(with_length(base, L))), "status": "ok"}
                    )
                except RunInterrupted as exc:
                    rows.append({"tether_length_m": L, "status": "interrupted", "error": str(exc)})
            if progress:
                progress(L)
    return rows


#: The paper's onshore tether-force table (baseline planner, 100 figure-eights), released
#: for calibration: L [m] -> (F_mean, Peaks_mean, Delta_F) [kN].
ONSHORE_FORCE_TABLE: dict[float, tuple[float, float, float]] = {
    600.0: (252.0, 294.0, 42.0),
    700.0: (243.0, 286.0, 43.0),
    800.0: (237.0, 280.0, 43.0),
    900.0: (228.0, 271.0, 43.0),
    1000.0: (222.0, 265.0, 43.0),
    1100.0: (216.0, 257.0, 41.0),
    1200.0: (206.0, 249.0, 43.0),
    1300.0: (198.0, 242.0, 44.0),
}
#: Onshore figure-eight frequency targets: (L [m], f_traj [Hz]).
FREQUENCY_TARGETS: tuple[tuple[float, float], ...] = ((600.0, 0.0324), (900.0, 0.023))
#: Relative tolerances of the calibration (table columns; planner: f* at PLANNER_LENGTHS).
TOLERANCES: dict[str, float] = {
    "tether_force_mean_kN": 0.05,
    "tether_force_peaks_mean_kN": 0.05,
    "tether_force_delta_kN": 0.20,
    "f_traj_hz": 0.08,
    "planner_f_traj_hz": 0.02,
}
#: Tether lengths [m] at which the frequency-targeting planner is checked in every evaluation.
PLANNER_LENGTHS: tuple[float, ...] = (700.0, 1300.0)


@dataclasses.dataclass(frozen=True)
class Tuned:
    """A calibrated parameter: scenario key, plausible range, reason for the range."""

    key: str
    low: float
    high: float
    why: str


#: The calibrated parameters and their plausible ranges (the search stays inside them).
TUNED: tuple[Tuned, ...] = (
    Tuned("kite.lift_coefficient", 0.5, 1.2, "soft leading-edge/ram-air kites in power flight"),
    Tuned("kite.drag_coefficient", 0.06, 0.25, "kite's own glide ratio C_L/C_D of about 4 to 10"),
    Tuned(
        "kite.tether_drag_coefficient",
        1.0,
        1.2,
        "cylinder in cross-flow at Reynolds numbers 1e4-1e5",
    ),
    Tuned(
        "kite.turn_rate_gain_rad_m2",
        0.002,
        0.02,
        "tightest turn 1/(g_k delta_max) between about 0.5 and 5 wing spans",
    ),
    Tuned(
        "controller.gain_m_per_rad",
        0.5,
        6.0,
        "course gain: saturates the steering for course errors of 0.4-5 rad",
    ),
)
#: A physically reasoned prior (a soft kite of glide ratio 7, tether drag mid-range, the
#: tightest turn about 70 m): the start of the long search that gave the defaults, and of
#: ``calibrate(start=PRIOR)``.
PRIOR: dict[str, float] = {
    "kite.lift_coefficient": 0.75,
    "kite.drag_coefficient": 0.112,
    "kite.tether_drag_coefficient": 1.0,
    "kite.turn_rate_gain_rad_m2": 0.006,
    "controller.gain_m_per_rad": 2.0,
}


def current_values(scenario: Scenario) -> dict[str, float]:
    """The values of the :data:`TUNED` parameters in ``scenario``."""
    out = {}
    for t in TUNED:
        section, name = t.key.split(".", 1)
        out[t.key] = float(getattr(getattr(scenario, section), name))
    return out


#: Length of each calibration run: transient [s] and figure-eights evaluated. The onshore
#: flight is periodic (cycle-to-cycle spread of the peaks far below 0.1 kN), so a short
#: window gives the 100-figure-eight metrics to well within the tolerances.
CALIBRATION_RUN = {"transient_s": 300.0, "figure_eights": 20}


def with_values(scenario: Scenario, values: Mapping[str, Any]) -> Scenario:
    """A copy of ``scenario`` with dotted ``section.field`` values replaced."""
    sections: dict[str, dict[str, Any]] = {}
    for key, value in values.items():
        section, name = key.split(".", 1)
        sections.setdefault(section, {})[name] = value
    return dataclasses.replace(
        scenario,
        **{
            sec: dataclasses.replace(getattr(scenario, sec), **fields)
            for sec, fields in sections.items()
        },
    )


def _evaluation_cases(base: Scenario, values: Mapping[str, Any]) -> list[Scenario]:
    sc = with_values(base, values)
    sim = dataclasses.replace(sc.simulation, duration_s=None, **CALIBRATION_RUN)
    sc = dataclasses.replace(sc, simulation=sim)
    baseline = dataclasses.replace(sc, planner=dataclasses.replace(sc.planner, name="baseline"))
    ft = dataclasses.replace(
        sc, planner=dataclasses.replace(sc.planner, name="frequency_targeting")
    )
    return [with_length(baseline, L) for L in ONSHORE_FORCE_TABLE] + [
        with_length(ft, L) for L in PLANNER_LENGTHS
    ]


def _metrics_or_error(scenario: Scenario) -> dict[str, Any]:
    from orchestrator.errors import RunError

    try:
        return onshore_metrics(scenario)
    except (RunError, ValueError) as exc:
        return {"error": str(exc)}


def deviations(
    table: Sequence[dict[str, Any]], planner: Sequence[dict[str, Any]]
) -> dict[str, float]:
    """Relative deviations from every calibration target.

    ``table``: onshore rows (:func:`table_row`) at the lengths of
    :data:`ONSHORE_FORCE_TABLE`; ``planner``: frequency-targeting rows at
    :data:`PLANNER_LENGTHS` (either may be a subset). Keys ``<column>@L<length>``; a
    missing up-loop counts as a deviation of 1, a non-periodic planner flight by its
    excess peak spread (planner keys
    ``planner_f_traj_hz@L..``, ``planner_up_loop@L..``, ``planner_periodic@L..``).
    """
    out: dict[str, float] = {}
    for row in table:
        L = float(row["tether_length_m"])
        for col, target in zip(
            ("tether_force_mean_kN", "tether_force_peaks_mean_kN", "tether_force_delta_kN"),
            ONSHORE_FORCE_TABLE[L],
            strict=True,
        ):
            out[f"{col}@L{L:.0f}"] = row[col] / target - 1.0
        out[f"up_loop@L{L:.0f}"] = 0.0 if row["up_loop"] else 1.0
    by_length = {float(r["tether_length_m"]): r for r in table}
    for L, target in FREQUENCY_TARGETS:
        if L in by_length:
            out[f"f_traj_hz@L{L:.0f}"] = by_length[L]["f_traj_hz"] / target - 1.0
    for row in planner:
        L = float(row["tether_length_m"])
        out[f"planner_f_traj_hz@L{L:.0f}"] = row["f_traj_hz"] / 0.0305 - 1.0
        out[f"planner_up_loop@L{L:.0f}"] = 0.0 if row["up_loop"] else 1.0
        # periodic: cycle-to-cycle spread of the peaks below 5 % of the force amplitude
        spread = row["tether_force_peaks_std_kN"] / max(row["tether_force_delta_kN"], 1e-9)
        out[f"planner_periodic@L{L:.0f}"] = max(0.0, spread - 0.05)
    return out


def tolerance(key: str) -> float:
    """The relative tolerance of a deviation key of :func:`deviations` (flags: 0.5)."""
    column = key.split("@", 1)[0]
    return TOLERANCES.get(column, 0.5)


def misses(devs: Mapping[str, float]) -> dict[str, float]:
    """The deviations outside their tolerance."""
    return {k: v for k, v in devs.items() if abs(v) > tolerance(k)}


def evaluate(
    base: Scenario,
    values: Mapping[str, Any],
    *,
    map_fn: Callable[..., Any] = map,
) -> dict[str, Any]:
    """Onshore table, planner check and deviations of ``base`` with ``values`` set.

    ``map_fn`` runs the cases (the built-in ``map``, or a process pool's ``map``).
    Returns ``table`` and ``planner`` rows, ``deviations`` and ``misses`` (relative), or
    ``error`` if a run failed.
    """
    cases = _evaluation_cases(base, values)
    metrics = list(map_fn(_metrics_or_error, cases))
    failed = []
    for c, m in zip(cases, metrics, strict=True):
        if "error" in m:
            failed.append((c.kite.tether_length_m, c.planner.name, m["error"]))
    if failed:
        return {"error": failed}
    n = len(ONSHORE_FORCE_TABLE)
    rows = [table_row(c.kite.tether_length_m, m) for c, m in zip(cases, metrics, strict=True)]
    devs = deviations(rows[:n], rows[n:])
    return {"table": rows[:n], "planner": rows[n:], "deviations": devs, "misses": misses(devs)}


def residuals(devs: Mapping[str, float]) -> np.ndarray:
    """Calibration residuals of tolerance-scaled deviations r = deviation / tolerance:
    ``10 sign(r) max(0, |r| - 0.85)`` (every target inside 85 % of its tolerance first),
    then ``0.2 r`` (weakly centred), in the order of ``devs``."""
    r = np.array([v / tolerance(k) for k, v in devs.items()])
    return np.concatenate([10.0 * np.sign(r) * np.maximum(np.abs(r) - 0.85, 0.0), 0.2 * r])


def objective(devs: Mapping[str, float]) -> float:
    """Calibration cost: the sum of squared :func:`residuals`."""
    return float(np.sum(residuals(devs) ** 2))


class _Budget(Exception):
    """The evaluation budget of the search is spent."""


def calibrate(
    base: Scenario,
    *,
    start: Mapping[str, float] | None = None,
    max_evaluations: int = 60,
    workers: int = 2,
    progress: Callable[[int, float], None] | None = None,
) -> dict[str, Any]:
    """Calibrate :data:`TUNED` on ``base``: bounded least squares of :func:`residuals`.

    A trust-region reflective search (finite-difference Jacobian) on the parameters
    scaled to [0, 1] over their ranges, from ``start`` (default: the values in ``base``,
    i.e. the shipped defaults unless overridden; :data:`PRIOR` for the prior), stopped
    after ``max_evaluations`` evaluations of the ten onshore runs (run in ``workers``
    processes). ``progress(evaluations, best cost)`` is called after each evaluation.
    SIGINT or SIGTERM (to the process or its group) ends the search: the evaluation
    under way is dropped and the best one so far returned, with ``interrupted`` true
    and the ``signal``.

    Returns
    -------
    dict
        ``values`` (best found, by scenario key), ``table``, ``planner``,
        ``deviations``, ``misses`` (outside tolerance), ``cost`` (:func:`objective`),
        ``evaluations``, ``ranges``.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from scipy.optimize import least_squares

    start = current_values(base) if start is None else dict(start)
    lo = np.array([t.low for t in TUNED])
    hi = np.array([t.high for t in TUNED])
    keys = [t.key for t in TUNED]
    n_res = 2 * (4 * len(ONSHORE_FORCE_TABLE) + len(FREQUENCY_TARGETS) + 3 * len(PLANNER_LENGTHS))

    def values_of(z: np.ndarray) -> dict[str, float]:
        return {k: float(v) for k, v in zip(keys, lo + np.clip(z, 0, 1) * (hi - lo), strict=True)}

    best: dict[str, Any] = {"cost": math.inf}
    count = 0

    def fun(z: np.ndarray, map_fn: Callable[..., Any]) -> np.ndarray:
        nonlocal count
        if count >= max_evaluations or interrupt.requested() is not None:
            raise _Budget
        count += 1
        values = values_of(z)
        ev = evaluate(base, values, map_fn=map_fn)
        if interrupt.requested() is not None:  # its runs were stopped: not an evaluation
            count -= 1
            raise _Budget
        res = np.full(n_res, 100.0) if "error" in ev else residuals(ev["deviations"])
        c = float(np.sum(res**2))
        if c < best["cost"]:
            best.update(ev, cost=c, values=values)
        log.debug("evaluation %d: cost %.4g", count, c)
        if progress:
            progress(count, best["cost"])
        return res

    z0 = np.clip([(start[k] - a) / (b - a) for k, a, b in zip(keys, lo, hi, strict=True)], 0, 1)

    def search(map_fn: Callable[..., Any]) -> None:
        try:
            least_squares(
                lambda z: fun(z, map_fn), z0, bounds=(0.0, 1.0), diff_step=0.01, xtol=1e-4
            )
        except _Budget:
            pass

    with interrupt.interruptible():
        if workers > 1:
            with (
                ProcessPoolExecutor(
                    max_workers=workers,
                    mp_context=mp.get_context("spawn"),
                    initializer=interrupt.requesting_process,
                ) as pool,
                interrupt.forwarding(pool),
            ):
                search(pool.map)
        else:
            search(map)
    signum = interrupt.requested()
    if signum is not None:
        best["interrupted"] = True
        best["signal"] = interrupt.signal_name(signum)
    best["evaluations"] = count
    best["ranges"] = {t.key: [t.low, t.high] for t in TUNED}
    return best


def markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    """A GitHub markdown table of ``rows``."""

    def fmt(v: Any) -> str:
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(r[c]) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"
