"""Cummins stepping model: interface, integer time, exactness, statics, exit point, state."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from platform_helpers import default_db, still_model

from platform_unit.cummins import CumminsModel
from platform_unit.frf import exit_point_map
from platform_unit.parameters import PlatformParameters, WaveParameters


def test_integer_time_bookkeeping():
    m = still_model()
    m.reset()
    for _ in range(3000):
        out = m.step(0.05, (0.0, 0.0, 0.0))
    assert m.step_count == 3000
    assert out.time_s == 3000 * 0.05  # exactly k * dt, no accumulated round-off
    out = m.step(0.5, (0.0, 0.0, 0.0))
    assert m.step_count == 3010


def test_non_multiple_step_warns_and_rounds(caplog):
    m = CumminsModel(PlatformParameters(), WaveParameters(enabled=False), db=default_db())
    with caplog.at_level(logging.WARNING):
        m.step(0.07, (0.0, 0.0, 0.0))
    assert "not a multiple" in caplog.text
    assert m.step_count == 1


def test_static_offset_under_constant_tether_force():
    m = still_model()
    m.reset()
    force = np.array([200e3, 50e3, 100e3])
    for _ in range(200):
        out = m.step(10.0, force)  # 2000 s: many surge decay times
    # static equilibrium (K_h + K_m) nu = T F with T = [I; skew(P_OK)], linearised about rest
    expected = np.linalg.solve(m.db.total_stiffness, exit_point_map(m.p_ok) @ force)
    # with the exit point following the rotation the lever changes by r x P_OK: a small
    # second-order effect; compare the translations loosely and the sign of the pitch
    assert np.allclose(out.nu[:3], expected[:3], rtol=0.05, atol=1e-4)
    assert out.nu[4] * expected[4] > 0
    assert np.abs(out.nu_dot).max() < 1e-6


def test_fixed_exit_point_gives_exact_linear_statics():
    m = still_model(follows=False)
    m.reset()
    force = np.array([200e3, 50e3, 100e3])
    for _ in range(200):
        out = m.step(10.0, force)
    expected = np.linalg.solve(m.db.total_stiffness, exit_point_map(m.p_ok) @ force)
    assert np.allclose(out.nu, expected, rtol=1e-6, atol=1e-9)
    assert np.allclose(out.exit_point, expected[:3] + m.p_ok)


def test_tether_moment_is_lever_cross_force():
    m = still_model()
    m.reset()
    u = m.generalised_tether_force(np.array([1.0, 0.0, 0.0]))
    # r_K = [0, 0, 7.8475] above the c.o.g.: a force along +x pitches the spar about +y
    assert np.allclose(u, [1, 0, 0, 0, 7.8475, 0])
    u = m.generalised_tether_force(np.array([0.0, 1.0, 0.0]))
    assert np.allclose(u, [0, 1, 0, -7.8475, 0, 0])


def test_exit_point_follows_rotation():
    m = still_model()
    m.reset(nu0=[0.1, 0.0, 0.0, 0.0, 0.01, 0.0], nu_dot0=[0.0, 0.0, 0.0, 0.0, 0.02, 0.0])
    out = m.outputs()
    # linearised: P_WK = x + P_OK + r x P_OK; with ry = 0.01: x shifts by +0.01 * 7.8475
    assert out.exit_point == pytest.approx([0.1 + 0.01 * 7.8475, 0.0, 7.8475])
    assert out.exit_velocity == pytest.approx([0.02 * 7.8475, 0.0, 0.0])
    fixed = still_model(follows=False)
    fixed.reset(nu0=[0.1, 0.0, 0.0, 0.0, 0.01, 0.0])
    assert fixed.outputs().exit_point == pytest.approx([0.1, 0.0, 7.8475])


def test_discretisation_is_exact_for_held_input():
    # same model at two internal steps: for a force held over 1 s both are exact samples
    # of the same continuous solution
    a = still_model(dt=0.05)
    b = still_model(dt=0.01)
    a.reset()
    b.reset()
    for k in range(300):
        f = (1e4 * math.sin(0.3 * k), 0.0, 5e3 * math.cos(0.2 * k))
        oa = a.step(1.0, f)
        ob = b.step(1.0, f)
    assert np.allclose(oa.nu, ob.nu, rtol=1e-7, atol=1e-12)


def test_state_rollback_reproduces_the_future():
    m = CumminsModel(PlatformParameters(), WaveParameters(seed=5), db=default_db())
    for _ in range(500):
        m.step(0.05, (1e5, 0.0, 5e4))
    saved = m.get_state()
    first = [m.step(0.05, (2e5, 1e4, 5e4)).nu for _ in range(5000)]
    m.set_state(saved)
    again = [m.step(0.05, (2e5, 1e4, 5e4)).nu for _ in range(5000)]
    assert np.array_equal(np.array(first), np.array(again))
    saved["x"][:] = 99.0  # the saved state is a copy, not a view
    assert m.get_state()["x"][0] != 99.0


def test_wave_outputs_and_acceleration():
    m = CumminsModel(PlatformParameters(), WaveParameters(seed=2), db=default_db())
    outs = [m.step(0.05, (0.0, 0.0, 0.0)) for _ in range(4000)]
    eta = np.array([o.wave_elevation for o in outs])
    assert np.array_equal(eta, m.waves.elevation[1:4001])
    # nu_ddot is the derivative of nu_dot (central differences)
    v = np.array([o.nu_dot for o in outs])
    acc = np.array([o.nu_ddot for o in outs])
    fd = (v[2:] - v[:-2]) / 0.1
    assert np.allclose(fd[:, 2], acc[1:-1, 2], atol=0.02 * np.abs(acc[:, 2]).max())
    assert np.allclose(outs[-1].excitation, m.waves.excitation[4000])


def test_mooring_overrides_change_the_model():
    base = still_model()
    m = CumminsModel(
        PlatformParameters(mooring_damping=(0.0,) * 6, mooring_mass=(0.0,) * 6),
        WaveParameters(enabled=False),
        db=default_db(),
    )
    assert not m.db.mooring_damping.any()
    assert base.db.mooring_damping[0, 0] > 0
    with pytest.raises(ValueError, match="6"):
        PlatformParameters(mooring_damping=(1.0, 2.0))


def test_caller_step_of_several_internal_steps_equals_single_steps():
    """The multi-step fast path (Phi^n, excitation weights) is the same discretisation.

    (With a fixed lever the generalised tether force is the same whatever the caller
    step; with ``exit_point_follows_rotation`` it is evaluated once per caller step.)
    """
    params = PlatformParameters(internal_step_s=0.01, exit_point_follows_rotation=False)
    waves = WaveParameters(
        significant_height_m=2.0, peak_period_s=7.5, seed=3, record_length_s=60.0
    )
    a = CumminsModel(params, waves, db=default_db())
    b = CumminsModel(params, waves, db=default_db())
    rng = np.random.default_rng(0)
    for _ in range(2000):  # 100 s: across excitation blocks and the 60 s record's wrap
        force = rng.normal(0.0, 1e5, 3) + np.array([2e5, 0.0, 1e5])
        out_a = a.step(0.05, force)
        for _ in range(5):
            out_b = b.step(0.01, force)
    scale = np.abs(b.outputs().nu).max()
    assert np.allclose(out_a.nu, out_b.nu, rtol=0, atol=1e-9 * scale)
    assert np.allclose(out_a.exit_velocity, out_b.exit_velocity, atol=1e-9)
    assert a.time_s == b.time_s == pytest.approx(100.0)
    saved = a.get_state()
    first = a.step(0.05, (1e5, 0, 0)).nu
    a.set_state(saved)
    assert np.array_equal(a.step(0.05, (1e5, 0, 0)).nu, first)
