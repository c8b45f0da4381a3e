"""Quadratic viscous drag of the platform: the force against closed forms, dissipation,
convergence in the internal step, the compiled unit against the model, and the linear
model unchanged when the drag is off."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from platform_helpers import default_db

from platform_unit.cummins import CumminsModel
from platform_unit.database import load_database
from platform_unit.drag import hull_geometry
from platform_unit.parameters import PlatformParameters, WaveParameters

DATA = Path(__file__).parent / "data"
WAVE_B = WaveParameters(significant_height_m=2.0, peak_period_s=7.5, seed=3)
STILL = WaveParameters(enabled=False)


def _state(model: CumminsModel, nu_dot) -> np.ndarray:
    x = np.zeros(model.n_states)
    x[6:12] = nu_dot
    return x


def test_drag_force_matches_closed_forms_in_still_water():
    db = default_db()
    geo = hull_geometry(db)
    rho, r, d = geo["rho_kg_m3"], geo["radius_m"], geo["draft_m"]
    cd, ck = 0.9, 1.3
    m = CumminsModel(
        PlatformParameters(hull_drag_coefficient=cd, keel_drag_coefficient=ck),
        STILL,
        db=db,
    )
    # uniform surge velocity: the whole wetted hull, -0.5 rho C_D (2R) d |v| v
    f = m.drag_force(_state(m, [-1.5, 0, 0, 0, 0, 0]))
    assert f[0] == pytest.approx(0.5 * rho * cd * 2 * r * d * 1.5**2, rel=1e-12)
    # its moment about the c.o.g.: the force times the height of the wetted centroid
    z_c = 0.5 * (geo["keel_z_m"] + geo["swl_z_m"])
    assert f[4] == pytest.approx(z_c * f[0], rel=1e-12)
    assert f[1] == f[2] == f[3] == 0.0
    # heave: the keel disc, -0.5 rho C_k pi R^2 |w| w (the quadrature's areas are exact)
    f = m.drag_force(_state(m, [0, 0, 0.8, 0, 0, 0]))
    assert f[2] == pytest.approx(-0.5 * rho * ck * math.pi * r**2 * 0.8**2, rel=1e-12)
    assert abs(f[3]) < 1e-9 * abs(f[2]) and abs(f[4]) < 1e-9 * abs(f[2])


def test_pitch_drag_moment_converges_to_the_strip_integral():
    db = default_db()
    geo = hull_geometry(db)
    rho, r = geo["rho_kg_m3"], geo["radius_m"]
    a, b = geo["keel_z_m"], geo["swl_z_m"]
    w = 0.1  # pitch rate [rad/s]
    # M_y = -0.5 rho C_D 2R w|w| int_a^b z^2 |z| dz (hull only)
    exact = -0.5 * rho * 2 * r * w * abs(w) * (b**4 + a**4) / 4
    errors = []
    for n in (10, 40, 160):
        m = CumminsModel(
            PlatformParameters(keel_drag_coefficient=0.0, drag_strips=n),
            STILL,
            db=db,
        )
        errors.append(abs(m.drag_force(_state(m, [0, 0, 0, 0, w, 0]))[4] / exact - 1))
    assert errors[-1] < 1e-3
    assert errors[0] > errors[1] > errors[2]


def test_drag_on_the_platform_velocity_only_dissipates():
    m = CumminsModel(PlatformParameters(drag_wave_kinematics=False), WAVE_B, db=default_db())
    rng = np.random.default_rng(0)
    for _ in range(200):
        v = rng.normal(size=6) * [1, 1, 1, 0.1, 0.1, 0.1]
        power = m.drag_force(_state(m, v)) @ v
        assert power <= 0.0


def test_wave_kinematics_enter_the_relative_velocity():
    # a platform at rest in waves feels a drag from the wave particle velocity alone
    m = CumminsModel(PlatformParameters(), WAVE_B, db=default_db())
    forces = np.array([m.drag_force(np.zeros(m.n_states), k) for k in range(0, 1200, 7)])
    assert np.abs(forces[:, 0]).max() > 0.0 and np.abs(forces[:, 2]).max() > 0.0
    off = CumminsModel(PlatformParameters(drag_wave_kinematics=False), WAVE_B, db=default_db())
    assert not off.drag_force(np.zeros(off.n_states), 100).any()


def _heave_pitch(params: PlatformParameters, duration: float, h: float = 0.2) -> np.ndarray:
    m = CumminsModel(params, WAVE_B, db=default_db())
    out = []
    for _ in range(round(duration / h)):
        o = m.step(h, (0.0, 0.0, 0.0))
        out.append(o.nu[[2, 4]])
    return np.array(out)


def test_drag_damps_the_wave_b_resonances():
    linear = _heave_pitch(PlatformParameters(viscous_drag=False), 900.0)[500:]
    viscous = _heave_pitch(PlatformParameters(), 900.0)[500:]
    assert viscous[:, 0].std() < 0.9 * linear[:, 0].std()
    assert viscous[:, 1].std() < 0.9 * linear[:, 1].std()


def test_explicit_drag_converges_in_the_internal_step():
    """First order: halving the internal step about halves the difference from a fine
    reference; at the default 0.05 s the motions are within 1 % of their range."""
    runs = {
        dt: _heave_pitch(PlatformParameters(internal_step_s=dt), 300.0)
        for dt in (0.1, 0.05, 0.025, 0.0125)
    }
    ref = runs[0.0125]
    err = {dt: np.abs(runs[dt] - ref).max(axis=0) for dt in (0.1, 0.05, 0.025)}
    scale = np.abs(ref).max(axis=0)
    assert np.all(err[0.05] < 0.01 * scale)
    for coarse, fine in ((0.1, 0.05), (0.05, 0.025)):
        ratio = err[coarse] / err[fine]
        assert np.all((ratio > 1.5) & (ratio < 4.5)), ratio


def test_multi_step_caller_steps_equal_single_internal_steps():
    """The drag is evaluated at every internal step, whatever the caller step (the fixed
    lever keeps the tether moment of a held force the same in both)."""
    params = PlatformParameters(exit_point_follows_rotation=False)
    a = CumminsModel(params, WAVE_B, db=default_db())
    b = CumminsModel(params, WAVE_B, db=default_db())
    for _ in range(1100):  # crosses the excitation block (4096 internal steps)
        oa = a.step(0.2, (1e5, 0.0, 5e4))
        for _ in range(4):
            ob = b.step(0.05, (1e5, 0.0, 5e4))
    assert np.array_equal(oa._x, ob._x)


def test_native_unit_carries_the_drag_exactly():
    """The compiled entry points (the coupled runs' in-process platform) with caller steps
    of four internal steps, across block boundaries, equal CumminsModel.step."""
    from orchestrator.units.builtin import PlatformSlave
    from platform_unit import ports as pp

    h, n, force = 0.2, 2100, np.array([1e5, -2e4, 5e4])
    slave = PlatformSlave("platform", CumminsModel(PlatformParameters(), WAVE_B, db=default_db()))
    slave.setup(0.0, {})
    slave.initialize()
    slave.set_inputs(slave.prepare_inputs(list(pp.TETHER_FORCE_PORTS)), force)
    ref = CumminsModel(PlatformParameters(), WAVE_B, db=default_db())
    for k in range(n):
        slave.do_step(k * h, h)
        out = ref.step(h, force)
    names = [p.name for p in (*pp.EXIT_OUTPUTS, *pp.MOTION_OUTPUTS, pp.WAVE_OUTPUT)]
    got = np.empty(len(names))
    slave.get_outputs(slave.prepare_outputs(names), got)
    want = np.concatenate([ref.exit_state, out.nu, out.nu_dot, [out.wave_elevation]])
    assert np.array_equal(got, want)
    assert abs(out.nu[2]) > 0.0


def _legacy_normals(seed: int, count: int) -> np.ndarray:
    """The standard normals of the release that wrote linear_reference.npz: numpy's
    default_rng(seed), the real parts then the imaginary parts."""
    return np.random.default_rng(seed).standard_normal(count)


def test_drag_off_is_the_previous_linear_model_to_round_off(monkeypatch):
    """With viscous_drag false the unit is the linear model of the previous release: the
    same states as that code produced on the same database (tests/data/linear_reference.npz,
    written by it for this test; that release drew the wave amplitudes with numpy's
    generator, which the test puts back, and realised a record as long as its 300 s run,
    which the test sets as waves.record_length_s), to round-off.

    Not bit for bit: the matrix products go to the BLAS the install brings, which picks its
    kernels by CPU (fused multiply-adds, summation order), so each step may differ from the
    reference machine's in the last bit. The model is linear and stable, so such
    differences add up over the 6000 steps instead of growing: about 1e-14 of each state's
    range was seen between two CPUs. The bound, 1e-10 of each state's range over the
    record, is four orders above that and far below any change of the model itself (a
    changed coefficient or term moves the states by 1e-4 of their range or more)."""
    import dataclasses

    from platform_unit import waves

    monkeypatch.setattr(waves, "standard_normals", _legacy_normals)
    db = load_database(DATA / "spar_lid5_unsymmetrised.nc")
    ref = np.load(DATA / "linear_reference.npz")
    for h, key in ((0.05, "h50"), (0.2, "h200")):
        sea = dataclasses.replace(WAVE_B, record_length_s=300.0)
        m = CumminsModel(PlatformParameters(viscous_drag=False), sea, db=db)
        rows = []
        for k in range(round(300 / h)):
            o = m.step(h, (2e5 * np.sin(0.3 * k * h), 1e4, 1e5))
            rows.append(np.concatenate([o._x[:12], o.exit_point, o.exit_velocity]))
        got = np.array(rows)[:: max(1, round(1 / h))]
        want = ref[key]
        scale = np.abs(want).max(axis=0)
        assert np.all(scale > 0), key  # every state moves: the bound is relative to it
        worst = float((np.abs(got - want).max(axis=0) / scale).max())
        assert worst < 1e-10, (key, worst)
