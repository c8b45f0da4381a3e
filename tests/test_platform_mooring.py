"""The mooring load output of the platform unit (``mooring.force.x/y/z``): the force of the
lines on the platform from the still-water equilibrium, -(K_m nu + B_m nu')[0:3].

Statics (the mooring alone balances a horizontal tether force), sign, the scenario's
mooring overrides, and the same values from every implementation of the unit: the
Python model, the in-process compiled unit, the pythonfmu FMU and the native C FMU.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmu_helpers import Fmu
from platform_helpers import default_db, still_model

from platform_unit import ports as pp
from platform_unit.cummins import CumminsModel
from platform_unit.parameters import PlatformParameters, WaveParameters

ROOT = Path(__file__).resolve().parents[1]
STILL = WaveParameters(enabled=False)


def _expected(db, nu: np.ndarray, nu_dot: np.ndarray) -> np.ndarray:
    """-(K_m nu + B_m nu') of surge, sway, heave, from the database's matrices."""
    return -(db.mooring_stiffness @ nu + db.mooring_damping @ nu_dot)[:3]


@pytest.mark.parametrize("follows", [False, True])
@pytest.mark.parametrize("viscous", [False, True])
def test_steady_mooring_force_balances_the_horizontal_tether_force(follows, viscous):
    """Still water, constant tether force: surge and sway have no hydrostatic stiffness,
    so at rest again the mooring carries the tether's horizontal force alone (row 0 and 1
    of the statics, whatever the pitch and roll the force also causes); the vertical part
    is shared with the hydrostatics and is not balanced by the mooring alone."""
    db = default_db()
    assert not db.hydrostatic_stiffness[0:2].any()  # (the premise)
    params = PlatformParameters(exit_point_follows_rotation=follows, viscous_drag=viscous)
    m = CumminsModel(params, STILL, db=db)
    force = np.array([250e3, -90e3, 120e3])
    early = m.step(20.0, force).mooring_force
    # not yet balanced after 20 s (the surge mode's period is about 50 s)
    assert abs(early[0] + force[0]) > 0.05 * force[0]
    for _ in range(300):  # 3000 s: every mode has decayed (surge/sway within ~100 s)
        out = m.step(10.0, force)
    assert np.abs(out.nu_dot).max() < 1e-9
    mooring = out.mooring_force
    np.testing.assert_allclose(mooring[:2], -force[:2], rtol=1e-9)
    # the pitch and roll the force causes enter rows 0 and 1 through K_m's couplings
    assert abs(db.mooring_stiffness[0, 4] * out.nu[4]) > 1e-3 * force[0]
    # heave: the mooring carries only its K_m share of the vertical force
    assert 0.0 < -mooring[2] < force[2]


def test_mooring_force_sign_opposes_displacement_and_velocity():
    """A platform pushed in +x (displaced or moving) is pulled back in -x; +y likewise."""
    m = still_model()
    m.reset(nu0=[1.0, 0, 0, 0, 0, 0])
    f = m.outputs().mooring_force
    assert f[0] < 0.0 and f[0] == pytest.approx(-m.db.mooring_stiffness[0, 0])
    m.reset(nu_dot0=[0.0, 0.5, 0, 0, 0, 0])
    f = m.outputs().mooring_force
    assert f[1] < 0.0 and f[1] == pytest.approx(-0.5 * m.db.mooring_damping[1, 1])
    # pushed by a +x tether force from rest: it moves to +x and the lines pull to -x
    m.reset()
    for _ in range(40):
        out = m.step(0.5, (2e5, 0.0, 0.0))
    assert out.nu[0] > 0.0 and out.mooring_force[0] < 0.0


def test_mooring_force_uses_the_scenarios_mooring_overrides():
    """``platform.mooring_damping`` changes B_m in the output; ``platform.mooring_mass``
    (the equivalent line inertia) changes the motion but is not a term of the output."""
    db = default_db()
    damping = (5e5, 3e5, 1e4, 0.0, 0.0, 1e5)
    mass = (1e5, 1e5, 0.0, 0.0, 0.0, 0.0)
    params = PlatformParameters(mooring_damping=damping, mooring_mass=mass, viscous_drag=False)
    m = CumminsModel(params, STILL, db=db)
    assert np.array_equal(np.diag(m.db.mooring_damping), damping)
    nu, nu_dot = np.array([0.4, -0.2, 0.1, 0.01, -0.02, 0.0]), np.array([0.3, 0.2, -0.1, 0, 0, 0])
    m.reset(nu0=nu, nu_dot0=nu_dot)
    out = m.outputs()
    np.testing.assert_allclose(out.mooring_force, _expected(m.db, nu, nu_dot), rtol=1e-12)
    assert out.mooring_force[0] != pytest.approx(_expected(db, nu, nu_dot)[0])  # not the db's
    # over a run: the output is the stiffness and damping force of the state, without M_m
    for _ in range(50):
        out = m.step(0.2, (1e5, 5e4, 0.0))
    np.testing.assert_allclose(
        out.mooring_force, _expected(m.db, out.nu, out.nu_dot), rtol=1e-12, atol=1e-6
    )
    with_inertia = _expected(m.db, out.nu, out.nu_dot) - (m.db.mooring_mass @ out.nu_ddot)[:3]
    assert not np.allclose(out.mooring_force, with_inertia, rtol=1e-6)


# ---------------------------------------------------------------------- implementations
def _fmu_run(path: Path, parameters: dict, forces: np.ndarray, h: float) -> np.ndarray:
    """Drive a platform FMU with ``forces`` (one row per step); its mooring force, nu
    and nu' after each step."""
    plat = Fmu(path, parameters)
    names = [*pp.MOORING_FORCE_PORTS, *(p.name for p in pp.MOTION_OUTPUTS)]
    vr_force = [plat.vr[p] for p in pp.TETHER_FORCE_PORTS]
    vr_out = [plat.vr[n] for n in names]
    rows = np.empty((len(forces), len(names)))
    try:
        for k, f in enumerate(forces):
            plat.fmu.setReal(vr_force, list(f))
            plat.fmu.doStep(k * h, h)
            rows[k] = plat.fmu.getReal(vr_out)
    finally:
        plat.close()
    return rows


@pytest.mark.fmu
def test_every_implementation_gives_the_same_mooring_force(tmp_path):
    """Wave B with a damping override, a varying tether force: the Python model, the
    in-process compiled unit, the pythonfmu FMU and the native FMU give the same mooring
    force (within 1e-9 of its scale), and it is -(K_m nu + B_m nu')[0:3] of each one's
    own motion with the overridden B_m."""
    from orchestrator.interop.fmu_build import builtin_parameters, ensure_fmus
    from orchestrator.interop.native_build import build_native_fmu
    from orchestrator.scenario.model import load_scenario
    from orchestrator.units.builtin import PlatformSlave

    sc = load_scenario(
        ROOT / "scenarios/wave_b_L900.yaml",
        ["platform.mooring_damping=[200000.0, 150000.0, 0.0, 0.0, 0.0, 300000.0]"],
    )
    duration, h = 60.0, 0.05
    n = round(duration / h)
    t = np.arange(n) * h
    forces = np.column_stack(
        [2e5 + 5e4 * np.sin(0.4 * t), 3e4 * np.sin(0.9 * t), 1e5 + 2e4 * np.cos(0.3 * t)]
    )

    model = CumminsModel(sc.platform, sc.waves)
    assert model.db.mooring_damping[0, 0] == 2.0e5
    ref = np.empty((n, 3 + 12))
    for k in range(n):
        out = model.step(h, forces[k])
        ref[k] = [*out.mooring_force, *out.nu, *out.nu_dot]
    scale = np.abs(ref[:, :3]).max(axis=0)
    assert np.all(scale > 1e3)  # (it moves: waves and the varying force)
    np.testing.assert_allclose(
        ref[:, :3],
        -(ref[:, 3:9] @ model.db.mooring_stiffness.T + ref[:, 9:] @ model.db.mooring_damping.T)[
            :, :3
        ],
        rtol=0,
        atol=1e-9 * scale.max(),
    )

    slave = PlatformSlave("platform", CumminsModel(sc.platform, sc.waves))
    slave.setup(0.0, {})
    slave.initialize()
    h_in = slave.prepare_inputs(list(pp.TETHER_FORCE_PORTS))
    names = [*pp.MOORING_FORCE_PORTS, *(p.name for p in pp.MOTION_OUTPUTS)]
    h_out = slave.prepare_outputs(names)
    builtin = np.empty((n, len(names)))
    for k in range(n):
        slave.set_inputs(h_in, forces[k])
        slave.do_step(k * h, h)
        slave.get_outputs(h_out, builtin[k])

    params = builtin_parameters("platform", sc, duration)
    pythonfmu = ensure_fmus(tmp_path / "fmus", names=["SparPlatform"])["SparPlatform"]
    native = build_native_fmu("SparPlatform", tmp_path / "native", scenario=sc)
    runs = {
        "builtin": builtin,
        "pythonfmu": _fmu_run(pythonfmu, params, forces, h),
        "native": _fmu_run(native, params, forces, h),
    }
    # scale: a column's largest magnitude, at least 1e-3 of the largest with its unit (the
    # yaw of an axisymmetric hull is rounding noise)
    scales = np.abs(ref).max(axis=0)
    units = [pp.port(name).unit for name in names]
    for u in set(units):
        cols = [i for i, v in enumerate(units) if v == u]
        scales[cols] = np.maximum(scales[cols], 1e-3 * scales[cols].max())
    for name, got in runs.items():
        err = np.abs(got - ref) / scales
        worst = names[int(np.argmax(err.max(axis=0)))]
        assert err.max() <= 1e-9, f"{name}: {worst} differs by {err.max():.3g} of its scale"


def test_coupled_run_mean_mooring_force_carries_the_mean_tether_force():
    """A coupled run (wave A, the kite flying figure-eights): the recorded mooring force is
    -(K_m nu + B_m nu')[0:3] of the recorded motions, and over whole figure-eights after
    the transient its mean balances the mean horizontal tether force (the mean of every
    velocity and of the wave excitation vanishes; the mean viscous drag is small)."""
    from orchestrator.analysis.metrics import steady_window
    from orchestrator.runs.coupled import simulate_coupled
    from orchestrator.scenario.model import load_scenario

    short = ["simulation.duration_s=700", "simulation.transient_s=300"]
    sc = load_scenario(ROOT / "scenarios/wave_a_L900.yaml", ["coupling.backend=inprocess", *short])
    res = simulate_coupled(sc)
    cols = {c: res["data"][:, i] for i, c in enumerate(res["columns"])}
    moor = np.column_stack([cols[p.column] for p in pp.MOORING_OUTPUTS])
    nu = np.column_stack([cols[p.column] for p in pp.MOTION_OUTPUTS[:6]])
    nu_dot = np.column_stack([cols[p.column] for p in pp.MOTION_OUTPUTS[6:]])
    db = CumminsModel(sc.platform, sc.waves).db
    want = -(nu @ db.mooring_stiffness.T + nu_dot @ db.mooring_damping.T)[:, :3]
    np.testing.assert_allclose(moor, want, rtol=0, atol=1e-9 * np.abs(want).max())
    w = steady_window(cols["t_s"], cols["phi_rad"], sc.simulation.transient_s)
    sel = slice(w.i0, w.i1)
    fx = cols["tether_force_x_N"][sel].mean()
    assert fx > 1e5
    assert -moor[sel, 0].mean() == pytest.approx(fx, rel=0.005)
    # sideways the kite's force averages out over figure-eights, and so does the mooring's
    assert abs(moor[sel, 1].mean()) < 1e-3 * fx
