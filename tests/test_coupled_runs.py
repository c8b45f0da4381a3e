"""Coupled kite-platform runs with the in-process units (no FMUs): physics and schemes."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from orchestrator.analysis.metrics import spectrum
from orchestrator.runs.coupled import simulate_coupled
from orchestrator.runs.onshore import onshore_metrics
from orchestrator.scenario.model import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SHORT = ["simulation.duration_s=700", "simulation.transient_s=300", "simulation.figure_eights=8"]


@lru_cache(maxsize=16)
def coupled(*overrides: str):
    s = load_scenario(
        SCENARIOS / "wave_a_L900.yaml", ["coupling.backend=inprocess", *SHORT, *overrides]
    )
    res = simulate_coupled(s)
    cols = {c: res["data"][:, i] for i, c in enumerate(res["columns"])}
    return s, res, cols


def test_mean_force_offshore_close_to_onshore_and_wave_band_in_spectrum():
    s, res, cols = coupled()
    from orchestrator.runs.coupled import _kite_array
    from orchestrator.runs.onshore import kite_metrics

    off = kite_metrics(_kite_array(res["data"]), s)
    import dataclasses

    on_s = dataclasses.replace(s, kind="onshore")
    on = onshore_metrics(on_s)
    # The paper: "practically unaffected". The offshore mean is a few per cent lower (the
    # platform yields to the force swings, which the kite sees in its apparent wind; the
    # full study measures 2.0-3.4 %): within 4 %.
    assert off["tether_force_mean_kN"] == pytest.approx(on["tether_force_mean_kN"], rel=0.04)
    assert off["tether_force_mean_kN"] < on["tether_force_mean_kN"]
    # wave-induced band of wave A (Tp = 3.7 s: 0.22-0.3 Hz) in the tether force
    t, f = cols["t_s"], cols["tether_force_N"]
    sel = t > 300
    fr, p = spectrum(t[sel], f[sel], segment_s=200.0)
    band = (fr > 0.22) & (fr < 0.32)
    quiet = (fr > 0.6) & (fr < 0.8)
    assert p[band].mean() > 100 * p[quiet].mean()
    # the platform moves: sway oscillates at the figure-eight frequency
    fs, ps = spectrum(t[sel], cols["sway_m"][sel], segment_s=300.0)
    assert fs[np.argmax(ps[fs > 0.005]) + np.count_nonzero(fs <= 0.005)] == pytest.approx(
        off["f_traj_hz"], rel=0.25
    )


def _difference(a, b, key):
    ca, cb = a[2], b[2]
    n = min(len(ca[key]), len(cb[key]))
    assert np.allclose(ca["t_s"][:n], cb["t_s"][:n])
    return np.max(np.abs(ca[key][:n] - cb[key][:n]))


def test_co_simulation_converges_to_the_monolithic_reference():
    mono = coupled("coupling.scheme=monolithic", "simulation.duration_s=300")
    sway = np.abs(mono[2]["sway_m"]).max()
    d = [
        _difference(
            coupled(
                "coupling.scheme=gauss_seidel", f"coupling.step_s={h}", "simulation.duration_s=300"
            ),
            mono,
            "sway_m",
        )
        for h in (0.01, 0.05, 0.1)
    ]
    # documented tolerance at H = internal step (default scheme, platform first, ZOH):
    # 0.1 % of the sway amplitude over 300 s; then the difference grows with H
    assert d[0] < 1e-3 * sway
    assert d[0] < d[1] < d[2]
    # the monolithic exchange itself run through the master at H = dt: identical
    same = coupled(
        "coupling.scheme=gauss_seidel",
        "coupling.step_s=0.01",
        "coupling.sequence=[kite, platform]",
        "coupling.extrapolation_order=1",
        "simulation.duration_s=300",
    )
    assert _difference(same, mono, "sway_m") < 1e-9 * sway


def test_iterative_is_closer_to_monolithic_than_gauss_seidel_at_a_large_step():
    common = ("simulation.duration_s=300", "output.interval_s=0.2")
    mono = coupled("coupling.scheme=monolithic", *common)
    gs = coupled("coupling.scheme=gauss_seidel", "coupling.step_s=0.2", *common)
    it = coupled(
        "coupling.scheme=iterative",
        "coupling.step_s=0.2",
        "coupling.extrapolation_order=1",
        *common,
    )
    for key in ("tether_force_N", "sway_m"):
        assert _difference(it, mono, key) < _difference(gs, mono, key)
    assert it[1]["stats"].max_iterations_hit == 0


def _inprocess_execution(overrides, duration=30.0, **kw):
    from orchestrator.runs.coupled import build_execution

    s = load_scenario(
        SCENARIOS / "wave_a_L900.yaml", [f"simulation.duration_s={duration}", *overrides]
    )
    ex, rec, bond, _ = build_execution(s, duration, record_every=2, **kw)
    return ex, rec, bond, round(duration / ex.step_s)


@pytest.mark.parametrize(
    "overrides",
    [
        ["coupling.scheme=monolithic"],
        ["coupling.backend=inprocess", "coupling.step_s=0.05"],
        ["coupling.backend=inprocess", "coupling.step_s=0.1", "coupling.sequence=[kite, platform]"],
        [
            "coupling.backend=inprocess",
            "coupling.scheme=jacobi",
            "coupling.extrapolation_order=2",
            "coupling.step_s=0.05",
        ],
    ],
)
def test_compiled_in_process_loop_gives_the_values_of_the_python_loop(overrides):
    """The builtin units in process, stepped by the compiled loop (their own kernels, the
    recorder and the power bond inside it) against the Python fast path, step by step;
    the units' Python-side state after the run is the same too."""
    runs = {}
    for compiled in (True, False):
        ex, rec, bond, n = _inprocess_execution(overrides, compiled=compiled)
        ex.run(n)
        assert (ex.backend == "compiled") == compiled
        kite, platform = ex.slaves["kite"], ex.slaves["platform"]
        runs[compiled] = (
            rec.data(),
            bond.summary(),
            kite.unit.get_state(),
            platform.native.get_state()[0],
            kite.native.values.copy(),
            platform.native.values.copy(),
        )
    a, b = runs[True], runs[False]
    assert a[0].shape == b[0].shape and len(a[0]) > 100
    scale = np.maximum(np.max(np.abs(b[0]), axis=0), 1e-3)
    assert np.max(np.abs(a[0] - b[0]) / scale) < 1e-12
    for key, value in b[1].items():
        assert a[1][key] == pytest.approx(value, rel=1e-10, abs=1e-8), key
    np.testing.assert_allclose(a[2].x, b[2].x, rtol=1e-12)
    np.testing.assert_array_equal(a[2].clock, b[2].clock)
    np.testing.assert_allclose(a[3], b[3], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a[4], b[4], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a[5], b[5], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(
    "case, overrides, duration, message",
    [
        # too little steering authority for a long tether: the kite comes down
        ("crash", ["kite.tether_length_m=1300", "controller.steering_limit_m=0.2"], 600.0, "crash"),
        # overload_action 'stop' with a breaking load the tether reaches
        (
            "overload",
            ["kite.tether_breaking_load_n=240000", "kite.overload_action=stop"],
            300.0,
            "breaking load",
        ),
    ],
)
def test_kite_failure_in_the_compiled_in_process_loop_is_reported_as_in_python(
    case, overrides, duration, message
):
    """A kite that fails inside the compiled in-process loop: the run stops at the same
    step with the same unit, time, message and records as with the Python loop."""
    from orchestrator.master.slaves import SlaveError

    overrides = ["coupling.backend=inprocess", "coupling.step_s=0.05", *overrides]
    outcomes = {}
    for compiled in (True, False):
        ex, rec, _, n = _inprocess_execution(overrides, duration=duration, compiled=compiled)
        with pytest.raises(SlaveError) as info:
            ex.run(n)
        assert (ex.backend == "compiled") == compiled
        e = info.value
        outcomes[compiled] = (e.unit, e.call, e.time_s, str(e), ex.stats.steps, rec.data())
    a, b = outcomes[True], outcomes[False]
    assert a[:5] == b[:5]
    assert a[0] == "kite" and message in a[3] and 10 < a[4] < n, case
    np.testing.assert_allclose(a[5], b[5], rtol=1e-12, atol=1e-12)


def test_coupled_validity_uses_the_runs_own_wave_record():
    """The validity of a coupled run: the incident wave it re-realises is the one the
    platform unit ran with (the recorded elevation), and wave A is within validity."""
    from orchestrator.analysis.metrics import steady_window
    from orchestrator.runs.coupled import coupled_validity
    from platform_unit.database import load_database
    from platform_unit.validity import incident_elevations
    from platform_unit.waves import realise

    s, res, cols = coupled()
    t = cols["t_s"]
    window = steady_window(t, cols["phi_rad"], s.simulation.transient_s, s.simulation.figure_eights)
    out = coupled_validity(s, t, cols, window, res["duration_s"])
    for key in ("pitch_max_abs_deg", "roll_max_abs_deg", "heave_max_abs_m"):
        assert out[key] >= 0.0
    assert out["deck_wetting_fraction"] == 0.0 and out["validity_warnings"] == []
    record = realise(
        s.waves,
        load_database(s.platform.database),
        dt=s.platform.internal_step_s,
    )
    _, eta0 = incident_elevations(record, s.waves.heading_rad, 5.0, t)
    assert np.allclose(eta0, cols["wave_elevation_m"], rtol=0, atol=1e-9)


@pytest.mark.parametrize(("short_s", "long_s"), [(60.0, 150.0), (90.0, 240.0)])
def test_the_sea_of_a_coupled_run_does_not_depend_on_its_duration(short_s, long_s):
    """One scenario and seed at two durations: the same wave elevation, platform motions
    and tether force at every recorded sample of the shorter run, bit for bit. The seed
    and the sea state fix the wave record (its length is not the run's), and the coupled
    run is causal and deterministic (the same operations in the same order up to t,
    whatever comes after), so the shorter run is the start of the longer one exactly;
    any tolerance would hide a sea that changed with the duration."""

    def run(duration: float) -> dict[str, np.ndarray]:
        s = load_scenario(
            SCENARIOS / "wave_a_L900.yaml",
            ["coupling.backend=inprocess", f"simulation.duration_s={duration}"],
        )
        res = simulate_coupled(s)
        return {c: res["data"][:, i] for i, c in enumerate(res["columns"])}

    a, b = run(short_s), run(long_s)
    n = a["t_s"].size
    assert a["t_s"][-1] == pytest.approx(short_s) and b["t_s"][-1] == pytest.approx(long_s)
    assert np.std(a["wave_elevation_m"]) > 0.05  # waves are on
    for key in ("t_s", "wave_elevation_m", "heave_m", "pitch_rad", "surge_m", "tether_force_N"):
        assert np.array_equal(a[key], b[key][:n]), key
