"""The pumping cycle: the winch unit, the kite with a varying tether length, three-unit
systems in process and as FMUs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kite_unit.parameters import KiteParameters, WinchParameters
from kite_unit.unit import KiteUnit
from kite_unit.winch import WinchUnit
from orchestrator.runs.system import simulate_system
from orchestrator.scenario.system import system_from_data

E = (0.0, 0.0, 7.8475)


def _winch_inputs(force: float) -> np.ndarray:
    """Force along the tether at 30 deg elevation, exit point at rest."""
    u = np.array([math.cos(0.5), 0.0, math.sin(0.5)])
    return np.array([force, *(force * u), 0.0, 0.0, 0.0])


def test_winch_speed_control_follows_the_first_order_law():
    """Without the torque limit the reel speed follows dv/dt = K_v (v_ref - v)."""
    p = WinchParameters(
        pumping=True, reel_out_control="speed", max_length_m=1e6, reel_out_speed_m_s=4.0
    )
    unit = WinchUnit(p)
    unit.state[0] = 1.0  # start below the reference
    f = _winch_inputs(2.0e5)
    t_end = 0.3
    for _ in range(30):
        out = unit.step(0.01, f)
    expected = 4.0 - 3.0 * math.exp(-p.speed_bandwidth_rad_s * t_end)
    assert out[0] == pytest.approx(expected, rel=2e-2)
    # and the length is the integral of the speed
    length = 600.0 + 4.0 * t_end - 3.0 * (1 - math.exp(-3.0)) / 10.0
    assert out[1] == pytest.approx(length, rel=1e-4)


def test_winch_torque_limit_lets_the_drum_run_away_under_overload():
    """Above tau_max / r the generator cannot hold the force: the drum accelerates with
    (F - F_g,max - b v) / m_w."""
    p = WinchParameters(reel_out_control="speed", max_length_m=1e6, friction_n_s_m=0.0)
    unit = WinchUnit(p)
    excess = 1.0e5
    f = _winch_inputs(p.max_generator_force_n + excess)
    v0 = unit.state[0]
    unit.step(1.0, f)
    assert unit.state[0] - v0 == pytest.approx(excess / p.effective_mass_kg, rel=1e-9)


def _first_run(mask: np.ndarray) -> np.ndarray:
    """Indices of the first contiguous run of True in ``mask``."""
    idx = np.flatnonzero(mask)
    gaps = np.flatnonzero(np.diff(idx) > 1)
    return idx if gaps.size == 0 else idx[: gaps[0] + 1]


def test_winch_cycle_phases_and_limits():
    """Reel-out to L_max, transition (depower first), reel-in to L_min, transition, cycle."""
    p = WinchParameters(
        reel_out_control="speed", min_length_m=600.0, max_length_m=620.0, transition_time_s=4.0
    )
    unit = WinchUnit(p)
    f = _winch_inputs(1.0e5)
    rows = np.array([unit.step(0.05, f) for _ in range(int(40 / 0.05))])
    v, length, depower, phase, cycles = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], rows[:, 4]
    assert set(np.unique(phase)) == {0.0, 1.0, 2.0, 3.0}
    assert cycles[-1] >= 1
    # reel-out ends at L_max, reel-in at L_min (plus what the transition reels)
    assert length.max() < 620.0 + p.reel_out_speed_m_s * p.transition_time_s
    assert length.min() > 600.0 - p.reel_in_speed_m_s * p.transition_time_s
    assert np.all(depower[phase == 0] == 0.0) and np.all(depower[phase == 2] == 1.0)
    # the speed loop settles on -v_in within a second of reel-in (K_v = 10/s)
    assert v[_first_run(phase == 2)[20:]] == pytest.approx(-p.reel_in_speed_m_s, abs=1e-3)
    # out -> in: the kite is depowered before the drum slows down
    out_in = _first_run(phase == 1)
    first_half = out_in[: len(out_in) // 2 - 1]
    assert np.all(v[first_half] == pytest.approx(p.reel_out_speed_m_s, abs=1e-6))


def test_kite_with_zero_reel_speed_and_depower_is_the_fixed_length_kite():
    """The reeling inputs at 0 take the fixed-length kernel: bit-identical outputs."""
    a, b = KiteUnit(), KiteUnit()
    a.reset(E)
    b.reset(E)
    for _ in range(400):
        ra = a.step(0.05, E).copy()
        rb = b.step(0.05, E, (0.0, 0.0, 0.0), 0.0, 0.0).copy()
    assert np.array_equal(ra, rb)


def test_reeling_kite_mass_stiffness_and_length_follow_the_reel_speed():
    """L grows at the reel speed; m(L) and k(L) follow the model's laws."""
    kp = KiteParameters(tether_length_m=600.0, wind_speed_m_s=12.5)
    unit = KiteUnit(kp)
    unit.reset(E)
    for _ in range(200):
        unit.step(0.05, E, (0.0, 0.0, 0.0), 4.0, 0.0)
    assert unit.tether_length_m == pytest.approx(640.0, rel=1e-12)
    at = KiteParameters(tether_length_m=unit.tether_length_m)
    c = dict(zip(unit.constants._fields, unit._packed, strict=True))
    assert c["mass"] == pytest.approx(at.total_mass_kg, rel=1e-12)
    assert c["stiffness"] == pytest.approx(at.tether_stiffness_n_m, rel=1e-12)
    assert c["drag_coefficient_eq"] == pytest.approx(at.equivalent_drag_coefficient, rel=1e-12)
    # the radial speed of the kite follows the reel-out (the apparent wind sees it)
    unit2 = KiteUnit(kp)
    unit2.reset(E)
    r = [unit2.step(0.05, E, (0.0, 0.0, 0.0), 4.0, 0.0)[10] for _ in range(400)]
    assert np.mean(r[200:]) == pytest.approx(4.0, abs=0.3)


def test_depowered_kite_pulls_less():
    """The depowered kite (reel-in aerodynamics) pulls a fraction of the powered force."""
    kp = KiteParameters(tether_length_m=1000.0, wind_speed_m_s=12.5)
    forces = {}
    for dep, v in ((0.0, 4.0), (1.0, -8.0)):
        unit = KiteUnit(kp)
        unit.reset(E)
        f = [unit.step(0.05, E, (0.0, 0.0, 0.0), v, dep)[21] for _ in range(600)]
        forces[dep] = np.mean(f[300:])
    assert forces[1.0] < 0.35 * forces[0.0]


def pumping_system(
    fmus: dict | None, *, scheme: str = "gauss_seidel", duration: float = 60.0
) -> dict:
    """A short onshore pumping cycle (600 -> 640 m) of kite and winch."""
    sections = {
        "kite": {"tether_length_m": 600.0, "wind_speed_m_s": 12.5},
        "winch": {
            "min_length_m": 600.0,
            "max_length_m": 640.0,
            "transition_time_s": 4.0,
        },
    }
    if fmus is None:
        units = [{"name": "winch", "builtin": "winch"}, {"name": "kite", "builtin": "kite"}]
    else:
        from orchestrator.interop.fmu_build import flatten_parameters

        kite_p = {
            **flatten_parameters("kite", KiteParameters(**sections["kite"])),
        }
        winch_p = flatten_parameters("winch", WinchParameters(**sections["winch"]))
        units = [
            {"name": "winch", "fmu": str(fmus["AWEWinch"]), "parameters": winch_p},
            {"name": "kite", "fmu": str(fmus["AWEKite"]), "parameters": kite_p},
        ]
    data = {
        "name": "pumping_short",
        "kind": "system",
        "simulation": {"duration_s": duration},
        **sections,
        "units": units,
        "connections": [
            {"from": "kite.tether_force.magnitude", "to": "winch.tether_force.magnitude"},
            {"from": "kite.tether_force.x", "to": "winch.tether_force.x"},
            {"from": "kite.tether_force.y", "to": "winch.tether_force.y"},
            {"from": "kite.tether_force.z", "to": "winch.tether_force.z"},
            {"from": "winch.winch.reel_speed", "to": "kite.tether.reel_speed"},
            {"from": "winch.winch.depower", "to": "kite.control.depower"},
        ],
        "coupling": {"scheme": scheme, "step_s": 0.05, "sequence": ["winch", "kite"]},
        "output": {
            "record": [
                "winch.winch.tether_length",
                "winch.winch.reel_speed",
                "winch.winch.phase",
                "winch.winch.tether_power",
                "kite.tether_force.magnitude",
                "kite.kite.theta",
            ]
        },
    }
    return simulate_system(system_from_data(data))


@pytest.mark.parametrize("scheme", ["jacobi", "gauss_seidel", "iterative"])
def test_short_cycle_in_process_completes_a_cycle(scheme):
    res = pumping_system(None, scheme=scheme)
    cols = res["columns"]
    d = res["data"]
    phase = d[:, cols.index("winch.winch.phase")]
    assert {0.0, 1.0, 2.0, 3.0} <= set(np.unique(phase))
    force = d[:, cols.index("kite.tether_force.magnitude")]
    assert np.all(np.isfinite(force)) and force.max() < 490e3


@pytest.mark.fmu
def test_short_cycle_fmus_and_in_process_agree(fmu_paths):
    """The same short cycle through the AWEKite and AWEWinch FMUs and in process."""
    a = pumping_system(None)
    b = pumping_system(fmu_paths)
    assert a["columns"] == b["columns"]
    np.testing.assert_allclose(b["data"], a["data"], rtol=1e-9, atol=1e-6)


@pytest.fixture(scope="module")
def fmu_paths(tmp_path_factory):
    from orchestrator.interop.fmu_build import ensure_fmus

    names = ["AWEKite", "AWEWinch", "SparPlatform"]
    return ensure_fmus(tmp_path_factory.mktemp("fmus"), names=names)


def test_cycle_metrics_of_a_synthetic_cycle():
    """Two cycles of known phases: durations, energies and the cycle power add up."""
    from orchestrator.analysis.cycle import cycle_metrics

    dt = 0.1
    one = np.concatenate([np.full(100, 0), np.full(10, 1), np.full(50, 2), np.full(10, 3)])
    phase = np.concatenate([one, one, [0]]).astype(float)
    t = np.arange(phase.size) * dt
    power = np.where(phase == 0, 1e6, np.where(phase == 2, -2e5, 0.0))
    series = {
        "phase": phase,
        "length": np.zeros_like(t),
        "speed": np.where(phase == 0, 4.0, -8.0),
        "power": power,
        "force": np.where(phase == 0, 2.5e5, 2.5e4),
    }
    m = cycle_metrics(t, series)
    assert m["n_cycles"] == 2
    assert m["reel_out_duration_s"] == pytest.approx(10.0)
    assert m["reel_in_duration_s"] == pytest.approx(5.0)
    assert m["reel_out_force_mean_kN"] == pytest.approx(250.0)
    # energy per cycle ~ 1 MW * 10 s - 0.2 MW * 5 s = 9 MJ over 17 s (trapezoid edges aside)
    assert m["cycle_power_mean_kW"] == pytest.approx(9e3 / 17.0, rel=0.02)


def test_cycle_metrics_leave_the_first_cycle_apart():
    """The first cycle (from the ideal initial state: here a pre-stretch peak of 400 kN and
    a longer reel-out) is reported as first_cycle_*; the metrics are those of the periodic
    cycles, equal to a run of those cycles alone; duty cycle and efficiency from the
    phases' durations and energies."""
    from orchestrator.analysis.cycle import cycle_metrics

    dt = 0.1
    periodic = np.concatenate([np.full(100, 0), np.full(10, 1), np.full(50, 2), np.full(10, 3)])
    first = np.concatenate([np.full(140, 0), np.full(10, 1), np.full(50, 2), np.full(10, 3)])

    def series_of(phase):
        force = np.where(phase == 0, 2.5e5, 2.5e4)
        return {
            "phase": phase.astype(float),
            "length": np.zeros(phase.size),
            "speed": np.where(phase == 0, 4.0, -8.0),
            "power": np.where(phase == 0, 1e6, np.where(phase == 2, -2e5, 0.0)),
            "force": force,
        }

    phase = np.concatenate([first, periodic, periodic, [0]])
    series = series_of(phase)
    series["force"][0] = 4e5  # the pre-stretch
    m = cycle_metrics(np.arange(phase.size) * dt, series)
    assert (m["n_cycles"], m["n_periodic_cycles"]) == (3, 2)
    assert m["first_cycle_duration_s"] == pytest.approx(21.0)
    assert m["first_cycle_force_max_kN"] == pytest.approx(400.0)
    assert m["first_cycle_energy_MJ"] == pytest.approx(14.0 - 1.0, abs=0.25)
    assert m["reel_out_force_max_kN"] == pytest.approx(250.0)  # not the pre-stretch
    assert m["reel_out_duration_s"] == pytest.approx(10.0)
    alone_phase = np.concatenate([periodic, periodic, [0]])
    alone = cycle_metrics(np.arange(alone_phase.size) * dt, series_of(alone_phase))
    for key in ("cycle_power_mean_kW", "cycle_energy_MJ", "reel_out_energy_MJ", "duty_cycle"):
        assert m[key] == pytest.approx(alone[key], rel=1e-12), key
    assert m["duty_cycle"] == pytest.approx(10.0 / 17.0)
    assert m["cycle_efficiency"] == pytest.approx(m["cycle_energy_MJ"] / m["reel_out_energy_MJ"])
    assert m["cycle_efficiency"] == pytest.approx(9.0 / 10.0, rel=0.02)
    assert len(m["cycles"]) == 3  # every complete cycle, the first included


def test_cycle_metrics_of_one_cycle_have_every_key():
    """One complete cycle: the metrics are over it (no periodic cycle), with the same keys
    as a longer run; a phase that never occurs is NaN."""
    from orchestrator.analysis.cycle import cycle_metrics

    dt = 0.1
    one = np.concatenate([np.full(100, 0), np.full(10, 1), np.full(50, 2), np.full(10, 3)])
    three = np.concatenate([one, one, one, [0]])

    def series_of(phase):
        return {
            "phase": phase.astype(float),
            "length": np.zeros(phase.size),
            "speed": np.where(phase == 0, 4.0, -8.0),
            "power": np.where(phase == 0, 1e6, -2e5),
            "force": np.full(phase.size, 2e5),
        }

    single = cycle_metrics(np.arange(one.size + 1) * dt, series_of(np.append(one, 0)))
    longer = cycle_metrics(np.arange(three.size) * dt, series_of(three))
    assert single["n_periodic_cycles"] == 0
    assert set(single) == set(longer)
    no_reel_in = np.concatenate([np.full(100, 0), np.full(10, 1), np.full(10, 3), [0]])
    m = cycle_metrics(np.arange(no_reel_in.size) * dt, series_of(no_reel_in))
    assert set(m) == set(longer)
    assert np.isnan(m["reel_in_force_mean_kN"]) and np.isnan(m["reel_in_speed_mean_m_s"])


def test_quasi_steady_power_peaks_at_a_third_of_the_wind_and_force_control_agrees():
    """The quasi-steady law of the cycle cross-check: the reel-out power F(v) v of a
    speed-controlled reel-out peaks at v = W cos(beta) cos(phi) / 3 (Loyd's optimum of
    the (c - v)^2 v law); force control at the force F(v*) + b v* of that speed finds the
    same speed, force and cycle power (an independent path: a root of F(v) = F_set + b v)."""
    from kite_unit.parameters import KiteParameters, WinchParameters
    from orchestrator.analysis.cycle import quasi_steady_cycle

    kite = KiteParameters(wind_speed_m_s=15.0)
    beta, phi = 0.5, 0.3
    angles = {"elevation_out_rad": beta, "elevation_in_rad": 0.6, "azimuth_out_rad": phi}

    def out_power(v: float) -> float:
        w = WinchParameters(reel_out_control="speed", reel_out_speed_m_s=v)
        qs = quasi_steady_cycle(kite, w, **angles)
        return qs["qs_reel_out_force_kN"] * v

    speeds = np.linspace(2.0, 8.0, 601)
    best = speeds[np.argmax([out_power(v) for v in speeds])]
    assert best == pytest.approx(15.0 * math.cos(beta) * math.cos(phi) / 3.0, abs=0.011)

    v_star = 5.5
    speed = quasi_steady_cycle(
        kite, WinchParameters(reel_out_control="speed", reel_out_speed_m_s=v_star), **angles
    )
    set_point = speed["qs_reel_out_force_kN"] * 1e3 - WinchParameters().friction_n_s_m * v_star
    forced = quasi_steady_cycle(
        kite, WinchParameters(reel_out_control="force", reel_out_force_n=set_point), **angles
    )
    assert forced["qs_reel_out_speed_m_s"] == pytest.approx(v_star, rel=1e-9)
    for key in ("qs_reel_out_force_kN", "qs_cycle_power_mean_kW", "qs_reel_out_duration_s"):
        assert forced[key] == pytest.approx(speed[key], rel=1e-8)
    with pytest.raises(ValueError, match="less than the reel-out force"):
        quasi_steady_cycle(
            kite, WinchParameters(reel_out_control="force", reel_out_force_n=1e7), **angles
        )


def test_coupled_run_with_a_holding_winch_is_bit_identical_to_the_coupled_scenario():
    """Wave A at L = 900 m with the winch in the loop holding the length (reel speed and
    depower exactly 0): the kite and the platform move bit for bit as in the coupled
    in-process run of the fixed-length model."""
    from pathlib import Path

    import yaml

    from orchestrator.runs.coupled import simulate_coupled
    from orchestrator.scenario.model import load_scenario, scenario_from_data

    root = Path(__file__).resolve().parents[1]
    duration = 20.0
    coupled = load_scenario(
        root / "scenarios" / "wave_a_L900.yaml",
        [f"simulation.duration_s={duration}", "coupling.backend=inprocess"],
    )
    a = simulate_coupled(coupled)
    data = yaml.safe_load(
        (root / "scenarios" / "examples" / "system_wave_a.yaml").read_text(encoding="utf-8")
    )
    data["simulation"]["duration_s"] = duration
    data["winch"] = {"pumping": False, "initial_length_m": 900.0}
    data["units"].append({"name": "winch", "builtin": "winch"})
    data["connections"] += [
        {"from": "kite.tether_force.magnitude", "to": "winch.tether_force.magnitude"},
        *({"from": f"kite.tether_force.{c}", "to": f"winch.tether_force.{c}"} for c in "xyz"),
        {"from": "winch.winch.reel_speed", "to": "kite.tether.reel_speed"},
        {"from": "winch.winch.depower", "to": "kite.control.depower"},
    ]
    data["coupling"]["sequence"] = ["platform", "winch", "kite"]
    data["output"]["record"] += ["winch.winch.reel_speed"]
    b = simulate_system(scenario_from_data(data))
    ca = {c: a["data"][:, i] for i, c in enumerate(a["columns"])}
    cb = {c: b["data"][:, i] for i, c in enumerate(b["columns"])}
    assert np.all(cb["winch.winch.reel_speed"] == 0.0)
    for ours, theirs in (
        ("kite.tether_force.x", "tether_force_x_N"),
        ("kite.tether_force.y", "tether_force_y_N"),
        ("kite.kite.phi", "phi_rad"),
        ("platform.platform.sway", "sway_m"),
    ):
        assert np.array_equal(cb[ours], ca[theirs]), ours


def test_wave_compensation_pays_out_the_exit_point_motion_along_the_tether():
    """Holding the length with full compensation and no high-pass, the reel speed is minus
    the exit point's velocity along the tether (the stretch stays put); with the high-pass,
    a steady exit-point velocity is not followed."""
    u = np.array([math.cos(0.5), 0.0, math.sin(0.5)])
    f = 2.0e5
    for corner, expected in ((0.0, -0.3), (0.05, 0.0)):
        p = WinchParameters(
            pumping=False,
            initial_length_m=900.0,
            compensation_gain=1.0,
            compensation_corner_hz=corner,
            length_hold_gain_1_s=0.0,
        )
        unit = WinchUnit(p)
        inputs = np.array([f, *(f * u), *(0.3 * u)])  # the exit point moves at 0.3 m/s
        for _ in range(2000):  # 100 s
            out = unit.step(0.05, inputs)
        assert out[0] == pytest.approx(expected, abs=2e-3)


def test_holding_winch_returns_to_its_length():
    """pumping false: the slow loop brings the length back to the start length."""
    p = WinchParameters(pumping=False, initial_length_m=900.0, length_hold_gain_1_s=0.05)
    unit = WinchUnit(p)
    unit.state[1] = 905.0
    for _ in range(int(200 / 0.05)):
        out = unit.step(0.05, _winch_inputs(2.0e5))
    assert out[1] == pytest.approx(900.0, abs=1e-2)


def short_offshore(fmus: dict | None, scheme: str) -> dict:
    """scenarios/pumping_wave_a.yaml shortened (600 -> 630 m, 4 s transitions, 50 s), its
    three units in process or as the FMUs with the scenario's sections as parameters."""
    from pathlib import Path

    import yaml

    from orchestrator.scenario.model import scenario_from_data

    root = Path(__file__).resolve().parents[1]
    data = yaml.safe_load((root / "scenarios" / "pumping_wave_a.yaml").read_text("utf-8"))
    duration = 50.0
    data["simulation"]["duration_s"] = duration
    data["winch"].update({"max_length_m": 630.0, "transition_time_s": 4.0})
    data["coupling"]["scheme"] = scheme
    if fmus is not None:
        from orchestrator.studies.pumping import with_fmus

        data = with_fmus(data, fmus)
    return simulate_system(scenario_from_data(data))


@pytest.mark.fmu
@pytest.mark.parametrize("scheme", ["jacobi", "gauss_seidel", "iterative"])
def test_offshore_short_cycle_fmus_and_in_process_agree(fmu_paths, scheme):
    """Kite, winch and platform through the master: the FMUs and the builtin units give the
    same short cycle (reel-out, both transitions, reel-in) in every scheme."""
    a = short_offshore(None, scheme)
    b = short_offshore(fmu_paths, scheme)
    assert a["columns"] == b["columns"]
    phase = a["data"][:, a["columns"].index("winch.winch.phase")]
    assert {0.0, 1.0, 2.0, 3.0} <= set(np.unique(phase))
    np.testing.assert_allclose(b["data"], a["data"], rtol=1e-7, atol=1e-6)


def test_winch_and_kite_must_start_at_one_length(tmp_path, run_cli):
    """A pumping scenario whose kite and winch start at different lengths is refused
    with the path, the values and exit code 2."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "scenarios" / "pumping_onshore.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("tether_length_m: 600.0", "tether_length_m: 900.0"), "utf-8")
    code, _, err = run_cli("run", str(bad), "--out", str(tmp_path / "out"))
    assert code == 2
    assert "winch" in err and "900" in err and "600" in err
    assert "Traceback" not in err


def test_force_control_reaches_the_set_force_at_its_rate_after_the_transition():
    """Entering the reel-out from the in-out transition (speed control, F_g about the
    tether force), the generator force goes to F_set at the rate r_F, linearly, then
    stays there: no step of F_g."""
    from kite_unit import winch as wn

    p = WinchParameters(
        reel_out_control="force", reel_out_force_n=1.8e5, force_rate_n_s=3.0e4, max_length_m=1e6
    )
    unit = WinchUnit(p)
    unit.state[wn.S_FG] = 0.9e5  # the last generator force of the speed-controlled transition
    torque = []
    for _ in range(100):  # 5 s
        torque.append(unit.step(0.05, _winch_inputs(1.2e5))[7])
    fg = np.array(torque) / p.drum_radius_m
    t = 0.05 * np.arange(1, 101)
    ramp = np.minimum(0.9e5 + 3.0e4 * t, 1.8e5)
    np.testing.assert_allclose(fg, ramp, rtol=1e-12)
    assert fg[-1] == 1.8e5 and np.all(np.diff(fg) >= 0.0)


def test_force_control_holds_the_generator_force_and_lets_the_speed_follow():
    """Reel-out under force control: F_g = F_set, so a tether force F_set + b v keeps the
    speed, and an excess accelerates the drum towards excess / b with the time constant
    m_w / b."""
    p = WinchParameters(reel_out_control="force", reel_out_force_n=2.0e5, max_length_m=1e6)
    unit = WinchUnit(p)
    v0 = unit.state[0]
    out = unit.step(1.0, _winch_inputs(2.0e5 + p.friction_n_s_m * v0))
    assert out[0] == pytest.approx(v0, abs=1e-9)
    assert out[7] == pytest.approx(2.0e5 * p.drum_radius_m)  # torque = F_set r
    excess = 1.0e4
    out = unit.step(0.5, _winch_inputs(2.0e5 + p.friction_n_s_m * v0 + excess))
    tau = p.effective_mass_kg / p.friction_n_s_m
    expected = excess / p.friction_n_s_m * (1.0 - math.exp(-0.5 / tau))
    assert out[0] - v0 == pytest.approx(expected, rel=5e-3)
