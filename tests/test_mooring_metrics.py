"""The mooring-load metrics on synthetic series of known statistics: the horizontal
magnitude sqrt(F_x^2 + F_y^2) (mean, std, max) and the vertical std, in kN; over the
steady window of a coupled run, per phase of a pumping cycle, and absent without the
mooring columns (a third-party platform without the outputs)."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.analysis.metrics import SteadyWindow, mooring_force_metrics

KEYS = (
    "mooring_force_horizontal_mean_kN",
    "mooring_force_horizontal_std_kN",
    "mooring_force_horizontal_max_kN",
    "mooring_force_z_std_kN",
)


def test_mooring_force_metrics_of_known_series():
    # a 3-4-5 direction: the magnitude is 5 kN times s
    s = np.array([1.0, 2.0, 3.0, 4.0])
    m = mooring_force_metrics(-3e3 * s, 4e3 * s, 2e3 * np.array([-1.0, 1.0, -1.0, 1.0]))
    assert set(m) == set(KEYS)
    assert m["mooring_force_horizontal_mean_kN"] == pytest.approx(12.5)
    assert m["mooring_force_horizontal_std_kN"] == pytest.approx(5.0 * np.sqrt(1.25))
    assert m["mooring_force_horizontal_max_kN"] == pytest.approx(20.0)
    assert m["mooring_force_z_std_kN"] == pytest.approx(2.0)
    # a force turning at constant magnitude: no spread of the magnitude
    a = np.linspace(0.0, 6.0, 500)
    m = mooring_force_metrics(7e4 * np.cos(a), 7e4 * np.sin(a))
    assert m["mooring_force_horizontal_mean_kN"] == pytest.approx(70.0)
    assert m["mooring_force_horizontal_std_kN"] == pytest.approx(0.0, abs=1e-9)
    assert "mooring_force_z_std_kN" not in m


def _cycles():
    """Three cycles (reel-out 100 samples, transition 10, reel-in 50, transition 10) and
    the next reel-out's first sample (the metrics are over the two periodic cycles after
    the first); reel-out mooring force alternating 400 / 600 kN in -x
    (500 kN at the last sample), vertical +-50 kN; reel-in 200 kN in +-y, no vertical."""
    dt = 0.1
    one = np.concatenate([np.full(100, 0), np.full(10, 1), np.full(50, 2), np.full(10, 3)])
    phase = np.concatenate([one, one, one, [0]]).astype(float)
    t = np.arange(phase.size) * dt
    alt = np.where(np.arange(phase.size) % 2 == 0, 1.0, -1.0)
    fx = np.where(phase == 0, -(500e3 + 100e3 * alt), 0.0)
    fx[-1] = -500e3
    fy = np.where(phase == 2, 200e3 * alt, np.where(phase % 2 == 1, 30e3, 0.0))
    fz = np.where(phase == 0, 50e3 * alt, 0.0)
    fz[-1] = 0.0
    series = {
        "phase": phase,
        "length": np.zeros_like(t),
        "speed": np.where(phase == 0, 4.0, -8.0),
        "power": np.where(phase == 0, 1e6, -2e5),
        "force": np.full(t.size, 2e5),
        "mooring_x": fx,
        "mooring_y": fy,
        "mooring_z": fz,
    }
    return t, series


def test_cycle_metrics_report_the_mooring_load_per_phase():
    from orchestrator.analysis.cycle import cycle_metrics

    t, series = _cycles()
    m = cycle_metrics(t, series)
    assert (m["n_cycles"], m["n_periodic_cycles"]) == (3, 2)
    # reel-out: 100 samples at 400 kN, 100 at 600 kN and one at 500 kN
    assert m["reel_out_mooring_force_horizontal_mean_kN"] == pytest.approx(500.0)
    assert m["reel_out_mooring_force_horizontal_std_kN"] == pytest.approx(100 * np.sqrt(200 / 201))
    assert m["reel_out_mooring_force_horizontal_max_kN"] == pytest.approx(600.0)
    assert m["reel_out_mooring_force_z_std_kN"] == pytest.approx(50 * np.sqrt(200 / 201))
    assert m["reel_in_mooring_force_horizontal_mean_kN"] == pytest.approx(200.0)
    assert m["reel_in_mooring_force_horizontal_std_kN"] == pytest.approx(0.0, abs=1e-9)
    assert m["reel_in_mooring_force_horizontal_max_kN"] == pytest.approx(200.0)
    assert m["reel_in_mooring_force_z_std_kN"] == pytest.approx(0.0)
    for phase in ("transition_out_in", "transition_in_out"):
        assert m[f"{phase}_mooring_force_horizontal_mean_kN"] == pytest.approx(30.0)
    # without the mooring columns (not recorded, a platform without the outputs): no keys
    for key in ("mooring_x", "mooring_y", "mooring_z"):
        del series[key]
    assert not [k for k in cycle_metrics(t, series) if "mooring" in k]


def test_cycle_columns_find_the_recorded_mooring_force():
    from orchestrator.analysis.cycle import cycle_columns

    columns = [
        "t_s",
        "winch.winch.phase",
        "winch.winch.tether_length",
        "winch.winch.reel_speed",
        "winch.winch.tether_power",
        "kite.tether_force.magnitude",
        "platform.mooring.force.x",
        "platform.mooring.force.y",
        "platform.mooring.force.z",
    ]
    found = cycle_columns(columns)
    assert found is not None
    assert (found["mooring_x"], found["mooring_y"], found["mooring_z"]) == tuple(columns[-3:])


def test_coupled_platform_metrics_over_the_steady_window():
    """The coupled summary's mooring keys are over the steady window only; a platform
    without the mooring columns gets none (and keeps its other metrics)."""
    from orchestrator.runs.coupled import platform_metrics

    t = np.arange(0.0, 100.0, 0.1)
    inside = (t >= 40.0) & (t < 80.0)
    # outside the window a huge force that must not count
    fx = np.where(inside, -3e5, -9e6)
    fy = np.where(inside, 4e5 * np.where(np.arange(t.size) % 2 == 0, 1.0, 0.5), 0.0)
    fz = np.where(inside, 1e4 * np.sin(t), 5e6)
    i0, i1 = int(np.searchsorted(t, 40.0)), int(np.searchsorted(t, 80.0))
    window = SteadyWindow(np.array([40.0, 60.0, 80.0]), i0, i1)
    cols = {
        "t_s": t,
        "sway_m": np.sin(t),
        "mooring_force_x_N": fx,
        "mooring_force_y_N": fy,
        "mooring_force_z_N": fz,
    }
    m = platform_metrics(t, cols, window, fy_peak_kn=10.0)
    mag = np.hypot(3e5, np.array([4e5, 2e5])) / 1e3  # 500 and 360.6 kN, as many of each
    assert m["mooring_force_horizontal_mean_kN"] == pytest.approx(mag.mean())
    assert m["mooring_force_horizontal_std_kN"] == pytest.approx(mag.std())
    assert m["mooring_force_horizontal_max_kN"] == pytest.approx(500.0)
    assert m["mooring_force_z_std_kN"] == pytest.approx(np.std(1e4 * np.sin(t[i0:i1])) / 1e3)
    for c in ("mooring_force_x_N", "mooring_force_y_N", "mooring_force_z_N"):
        del cols[c]
    m = platform_metrics(t, cols, window, fy_peak_kn=10.0)
    assert "sway_std_m" in m and not [k for k in m if "mooring" in k]
