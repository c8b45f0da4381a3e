"""Closed-loop onshore flights: calibration targets, periodicity, planners, state save."""

from __future__ import annotations

import numpy as np
import pytest

from kite_unit.parameters import ControllerParameters, KiteParameters, PlannerParameters
from kite_unit.unit import KiteUnit
from orchestrator.runs.onshore import onshore_metrics
from orchestrator.scenario.model import scenario_from_data
from orchestrator.studies.calibration import (
    CALIBRATION_TARGETS,
    ONSHORE_FORCE_TABLE,
    deviations,
    length_table,
    misses,
    table_row,
)

LENGTHS = [600, 700, 800, 900, 1000, 1100, 1200, 1300]


def onshore(L, planner_name="baseline", cycles=100, **extra):
    data = {
        "kind": "onshore",
        "kite": {"tether_length_m": float(L)},
        "planner": {"name": planner_name},
        "simulation": {"figure_eights": cycles},
    }
    for k, v in extra.items():
        data.setdefault(k, {}).update(v)
    return onshore_metrics(scenario_from_data(data))


@pytest.fixture(scope="module")
def baseline_runs():
    return {L: onshore(L) for L in LENGTHS}


def test_calibration_targets_of_model_section_6(baseline_runs):
    for key, L, target in CALIBRATION_TARGETS:
        assert baseline_runs[int(L)][key] == pytest.approx(target, rel=0.08), (key, L)


def test_shortened_onshore_table_meets_the_paper_table_within_tolerance():
    """The paper's onshore table (released for calibration): F_mean and Peaks_mean within
    5 %, Delta_F within 20 % at 600, 900 and 1300 m; f_traj(600 m), f_traj(900 m) within
    8 %. A shortened table (20 figure-eights after 300 s) of the periodic flight."""
    base = scenario_from_data(
        {"kind": "onshore", "simulation": {"figure_eights": 20, "transient_s": 300.0}}
    )
    rows = length_table(base, [600.0, 900.0, 1300.0])
    devs = deviations(rows, [])
    assert len(devs) == 3 * 4 + 2
    assert misses(devs) == {}, devs


def test_frequency_targeting_constraint_of_the_calibration():
    """At 700 and 1300 m the planner flies periodic up-loop figure-eights at 0.0305 Hz
    within 2 % (a constraint of every calibration evaluation)."""
    planner = []
    for L in (700.0, 1300.0):
        planner.append(table_row(L, onshore(L, "frequency_targeting", cycles=40)))
    devs = deviations([], planner)
    assert misses(devs) == {}, devs
    assert all(abs(d) < 0.02 for k, d in devs.items() if k.startswith("planner_f_traj"))


def test_full_table_lengths_are_the_papers():
    assert sorted(ONSHORE_FORCE_TABLE) == [float(L) for L in LENGTHS]


@pytest.mark.parametrize("L", LENGTHS)
def test_baseline_flies_100_periodic_up_loop_figure_eights(baseline_runs, L):
    m = baseline_runs[L]
    assert m["n_figure_eights"] >= 100
    assert m["up_loop"]
    assert m["tether_force_peaks_std_kN"] < 0.01 * m["tether_force_delta_kN"]
    assert m["n_force_peaks"] == pytest.approx(2 * m["n_figure_eights"], abs=2)
    # f_traj from the azimuth crossings agrees with the F_y spectrum peak
    assert m["f_traj_spectral_hz"] == pytest.approx(m["f_traj_hz"], rel=0.02)
    assert abs(m["theta_min_rad"] - 0.6) < 0.2  # theta_min close to theta-


def test_baseline_frequency_falls_with_tether_length(baseline_runs):
    f = [baseline_runs[L]["f_traj_hz"] for L in LENGTHS]
    assert np.all(np.diff(f) < 0)


@pytest.mark.parametrize("L", LENGTHS[1:])
def test_frequency_targeting_holds_f_star(L):
    m = onshore(L, "frequency_targeting", cycles=60)
    assert m["f_traj_hz"] == pytest.approx(0.0305, rel=0.02)
    assert m["up_loop"]


def test_frequency_targeting_feed_forward_alone_narrows_the_span_with_length():
    """The paper's law without the feedback correction: span shrinks as L grows."""
    spans = [
        onshore(L, "frequency_targeting", cycles=10, planner={"frequency_feedback_gain": 0.0})[
            "span_final_rad"
        ]
        for L in (800, 1100)
    ]
    assert spans[1] < spans[0]


def test_state_save_restore_reproduces_outputs():
    unit = KiteUnit(
        KiteParameters(tether_length_m=1000.0),
        ControllerParameters(),
        PlannerParameters(name="frequency_targeting"),
    )
    e = (0.0, 0.0, 7.8475)
    unit.reset(e)
    unit.run_recorded(3000, 0.1, e)
    saved = unit.get_state()
    first = unit.run_recorded(500, 0.1, e)
    unit.set_state(saved)
    again = unit.run_recorded(500, 0.1, e)
    assert np.array_equal(first, again)


def _target_rows(scale_delta: float = 1.0) -> list[dict]:
    rows = []
    for L, (f, _p, d) in ONSHORE_FORCE_TABLE.items():
        rows.append(
            {
                "tether_length_m": L,
                "tether_force_mean_kN": f,
                "tether_force_peaks_mean_kN": f + scale_delta * d,
                "tether_force_delta_kN": scale_delta * d,
                "f_traj_hz": {600.0: 0.0324, 900.0: 0.023}.get(L, 0.02),
                "up_loop": True,
            }
        )
    return rows


def test_calibration_cost_is_zero_at_the_targets_and_flags_misses():
    from orchestrator.studies.calibration import objective

    planner = [
        {
            "tether_length_m": L,
            "f_traj_hz": 0.0305,
            "up_loop": True,
            "tether_force_peaks_std_kN": 0.0,
            "tether_force_delta_kN": 30.0,
        }
        for L in (700.0, 1300.0)
    ]
    devs = deviations(_target_rows(), planner)
    assert objective(devs) == pytest.approx(0.0, abs=1e-24)
    assert misses(devs) == {}
    # Delta_F 25 % high everywhere: the Delta_F entries miss (tolerance 20 %); Peaks_mean,
    # then 3.6-4.6 % high, stays inside its 5 %
    devs = deviations(_target_rows(1.25), planner)
    assert {k.split("@")[0] for k in misses(devs)} == {"tether_force_delta_kN"}
    planner[1]["up_loop"] = False
    assert "planner_up_loop@L1300" in misses(deviations(_target_rows(), planner))


def test_calibrate_kite_refuses_a_bad_budget(run_cli, tmp_path):
    code, _, err = run_cli("calibrate-kite", "--out", tmp_path / "c", "--max-evaluations", "0")
    assert code == 2 and "--max-evaluations" in err
