"""Waves: JONSWAP normalisation, random-amplitude statistics, synthesis, excitation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from platform_helpers import default_db

from platform_unit.parameters import WaveParameters
from platform_unit.waves import jonswap, jonswap_shape, realise, standard_normals

WAVE_A = dict(significant_height_m=0.5, peak_period_s=3.7, gamma=3.1)
WAVE_B = dict(significant_height_m=2.0, peak_period_s=7.5, gamma=3.1)


@pytest.mark.parametrize("wave", [WAVE_A, WAVE_B])
def test_jonswap_normalised_to_hs(wave):
    # independent quadrature (Simpson on a log grid) over a very wide band
    from scipy.integrate import simpson

    w = np.geomspace(0.01, 100.0, 200001)
    s = jonswap(w, wave["significant_height_m"], wave["peak_period_s"], wave["gamma"])
    m0 = simpson(s, x=w)
    assert 4 * math.sqrt(m0) == pytest.approx(wave["significant_height_m"], rel=2e-3)
    wp = 2 * math.pi / wave["peak_period_s"]
    assert w[np.argmax(s)] == pytest.approx(wp, rel=1e-3)


def test_jonswap_gamma_one_is_pierson_moskowitz_shape():
    w = np.linspace(0.2, 4, 50)
    s = jonswap_shape(w, 1.0, 5.0, 1.0)
    wp = 2 * math.pi / 5.0
    pm = (5 / 16) * wp**4 * w**-5 * np.exp(-1.25 * (wp / w) ** 4)
    assert np.allclose(s, pm)


def _elevations(wave: dict, seeds: range, duration: float, dt: float) -> list[np.ndarray]:
    return [
        realise(WaveParameters(**wave, seed=s, record_length_s=duration), None, dt=dt).elevation
        for s in seeds
    ]


def test_random_amplitudes_hs_statistics_over_50_seeds():
    etas = _elevations(WAVE_A, range(50), 1800.0, 0.1)
    hs = np.array([4 * e.std() for e in etas])
    assert hs.mean() == pytest.approx(0.5, rel=0.03)
    # random amplitudes: each realisation has its own m0 (deterministic amplitudes with
    # random phases would give the same 4 std for every seed up to round-off)
    assert hs.std() > 0.005 * 0.5
    assert len(set(np.round(hs, 6))) == 50


def test_band_integrated_spectrum_matches_jonswap():
    dt, duration = 0.1, 1800.0
    etas = _elevations(WAVE_A, range(50), duration, dt)
    n = etas[0].size
    w = 2 * math.pi * np.fft.rfftfreq(n, dt)
    # periodogram, one-sided, in rad/s, averaged over the seeds
    p = np.mean([np.abs(np.fft.rfft(e)) ** 2 for e in etas], axis=0) * 2 * dt / (n * 2 * math.pi)
    wp = 2 * math.pi / 3.7
    target = jonswap(w, 0.5, 3.7, 3.1)
    for lo, hi in ((0.6, 0.9), (0.9, 1.1), (1.1, 1.5), (1.5, 2.5)):
        band = (w >= lo * wp) & (w < hi * wp)
        sim = np.trapezoid(p[band], w[band])
        ref = np.trapezoid(target[band], w[band])
        assert sim == pytest.approx(ref, rel=0.10), (lo, hi)


def test_irfft_synthesis_equals_direct_sum():
    rec = realise(WaveParameters(**WAVE_B, seed=3, record_length_s=200.0), None, dt=0.5)
    t = rec.dt * np.arange(rec.n_samples)
    direct = np.real(np.exp(-1j * np.outer(t, rec.omega)) @ rec.amplitudes)
    assert np.allclose(rec.elevation, direct, atol=1e-12)


def test_excitation_equals_direct_sum_with_capytaine_convention():
    db = default_db()
    rec = realise(WaveParameters(**WAVE_A, seed=4, record_length_s=100.0), db, dt=0.25)
    t = rec.dt * np.arange(rec.n_samples)
    x = np.array(
        [
            np.interp(rec.omega, db.omega, db.excitation[0, :, j].real)
            + 1j * np.interp(rec.omega, db.omega, db.excitation[0, :, j].imag)
            for j in range(6)
        ]
    ).T
    inside = rec.omega >= db.omega[0]
    f = np.real(
        np.exp(-1j * np.outer(t, rec.omega[inside])) @ (x[inside] * rec.amplitudes[inside, None])
    )
    ref = f  # the few components below the lowest BEM frequency are negligible
    scale = np.abs(rec.excitation).max(axis=0)
    for j in (0, 2, 4):
        assert np.abs(rec.excitation[:, j] - ref[:, j]).max() < 0.02 * scale[j]


def _one_transform(coeffs: np.ndarray, n: int) -> np.ndarray:
    """Re sum_k c_k e^{-i omega_k t_n} of all columns by numpy's inverse real FFT (an
    independent implementation: the reference of the numba transforms)."""
    spec = np.zeros((n // 2 + 1, coeffs.shape[1]), dtype=complex)
    spec[: coeffs.shape[0]] = np.conj(coeffs) * (n / 2.0)
    spec[0] = 0.0
    return np.fft.irfft(spec, n=n, axis=0)


#: The numba synthesis against numpy's irfft, relative to each column's largest value: both
#: transforms err by a few units in the last place times the log of the length (about
#: 1e-15 seen); 1e-12 leaves room for either and catches a wrong twiddle or bin (an error
#: of the order of the values).
RTOL_FFT = 1e-12


def _assert_close_to_irfft(got: np.ndarray, want: np.ndarray) -> None:
    scale = np.maximum(np.abs(want).max(axis=0), 1e-300)
    err = (np.abs(got - want) / scale).max()
    assert err <= RTOL_FFT, err


def test_records_equal_numpy_irfft_and_each_column_is_its_own_transform():
    # the record, its excitation, the elevation around the hull and the particle
    # velocities against numpy's irfft of all columns at once; each column of ours is its
    # own transform, so a column's numbers do not depend on the other columns (bit for bit)
    from platform_unit.drag import hull_geometry, strip_heights, wave_kinematics
    from platform_unit.parameters import PlatformParameters
    from platform_unit.waves import (
        elevation_at,
        excitation_coefficients,
        particle_velocities,
        particle_velocity_columns,
    )

    db = default_db()
    params = WaveParameters(**WAVE_A, seed=5, heading=30.0)
    rec = realise(params, db, dt=0.05)
    n, kmax = rec.n_samples, int(np.rint(rec.omega[-1] / rec.omega[0]))
    k = np.rint(rec.omega / rec.omega[0]).astype(int)

    def padded(values: np.ndarray) -> np.ndarray:
        c = np.zeros((kmax + 1, values.shape[1]), dtype=complex)
        c[k] = values
        return c

    x = excitation_coefficients(db, params.heading_rad, rec.omega)
    _assert_close_to_irfft(rec.excitation, _one_transform(padded(x * rec.amplitudes[:, None]), n))
    _assert_close_to_irfft(
        rec.elevation[:, None], _one_transform(padded(rec.amplitudes[:, None]), n)
    )
    pts = np.array([[4.0, 0.0], [0.0, -4.0], [-3.0, 2.0]])
    along = pts[:, 0] * math.cos(params.heading_rad) + pts[:, 1] * math.sin(params.heading_rad)
    phase = np.exp(1j * np.outer(rec.omega**2 / 9.81, along))
    eta = elevation_at(rec, params.heading_rad, pts)
    _assert_close_to_irfft(eta, _one_transform(padded(rec.amplitudes[:, None] * phase), n))
    assert np.array_equal(elevation_at(rec, params.heading_rad, pts[1:2]), eta[:, 1:2])
    z = np.array([-0.5, -3.0, -12.0])
    decay = np.exp(np.outer(rec.omega**2 / 9.81, z))
    u_ref = _one_transform(padded((rec.omega * rec.amplitudes)[:, None] * decay), n)
    w_ref = _one_transform(padded((-1j * rec.omega * rec.amplitudes)[:, None] * decay), n)
    u, w = particle_velocities(rec, z)
    _assert_close_to_irfft(u, u_ref)
    _assert_close_to_irfft(w, w_ref)
    mixed = particle_velocity_columns(rec, z, np.array([False, True, False]))
    assert np.array_equal(mixed, np.column_stack([u[:, 0], w[:, 1], u[:, 2]]))
    # the drag's kinematics: u at every strip, w at the keel (the last column)
    pp = PlatformParameters(drag_strips=5)
    geo = hull_geometry(db)
    depth = np.r_[strip_heights(db, 5), geo["keel_z_m"]] - geo["swl_z_m"]
    u, w = particle_velocities(rec, depth, g=geo["g_m_s2"])
    kin = wave_kinematics(pp, db, rec)
    assert kin.flags.c_contiguous and kin.dtype == np.float32  # stored in single precision
    want = np.column_stack([u[:, :5], w[:, 5]])
    assert np.array_equal(kin, want.astype(np.float32))  # the double values, rounded once
    assert np.max(np.abs(kin - want)) <= 6e-8 * np.max(np.abs(want))


def test_waves_without_their_excitation_are_the_same_waves():
    """excitation=False (the validity check's record): the same components, amplitudes and
    elevation as the full realisation, the excitation zero."""
    db = default_db()
    params = WaveParameters(**WAVE_A, seed=3)
    full = realise(params, db, dt=0.05)
    waves = realise(params, db, dt=0.05, excitation=False)
    assert np.array_equal(waves.omega, full.omega)
    assert np.array_equal(waves.amplitudes, full.amplitudes)
    assert np.array_equal(waves.elevation, full.elevation)
    assert not waves.excitation.any() and full.excitation.any()


def test_seed_reproducible_and_heading_rotates_force():
    db = default_db()
    a = realise(WaveParameters(**WAVE_A, seed=7), db, dt=0.1)
    b = realise(WaveParameters(**WAVE_A, seed=7), db, dt=0.1)
    c = realise(WaveParameters(**WAVE_A, seed=8), db, dt=0.1)
    assert np.array_equal(a.elevation, b.elevation)
    assert not np.allclose(a.elevation, c.elevation)
    d = realise(
        WaveParameters(**WAVE_A, seed=7, heading=90.0, heading_unit="deg"),
        db,
        dt=0.1,
    )
    e = realise(
        WaveParameters(**WAVE_A, seed=7, heading=math.pi / 2, heading_unit="rad"),
        db,
        dt=0.1,
    )
    assert np.allclose(d.excitation, e.excitation)
    assert np.allclose(d.excitation[:, 1], a.excitation[:, 0])
    assert np.abs(d.excitation[:, 0]).max() < 1e-9 * np.abs(a.excitation[:, 0]).max()
    assert np.array_equal(d.elevation, a.elevation)  # elevation at the origin


def test_disabled_waves_are_still_water():
    rec = realise(WaveParameters(enabled=False, record_length_s=100.0), default_db(), dt=0.1)
    assert not rec.elevation.any() and not rec.excitation.any()


def test_parameter_checks():
    with pytest.raises(ValueError, match="significant_height_m"):
        WaveParameters(significant_height_m=0.0)
    with pytest.raises(ValueError, match="peak_period_s"):
        WaveParameters(peak_period_s=-1.0)
    with pytest.raises(ValueError, match="gamma"):
        WaveParameters(gamma=0.5)


def _splitmix64_normals(seed: int, count: int) -> list[float]:
    """The generator of docs/model.md (waves) in plain Python integers, one number at a
    time (an independent reading of the definition)."""
    mask = 2**64 - 1
    uniforms = []
    for i in range(1, 2 * ((count + 1) // 2) + 1):
        z = (seed + i * 0x9E3779B97F4A7C15) & mask
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        z ^= z >> 31
        uniforms.append(((z >> 11) + 1) * 2.0**-53)
    out = []
    for u1, u2 in zip(uniforms[0::2], uniforms[1::2], strict=True):
        r = math.sqrt(-2.0 * math.log(u1))
        out += [r * math.cos(2.0 * math.pi * u2), r * math.sin(2.0 * math.pi * u2)]
    return out[:count]


@pytest.mark.parametrize("seed", [0, 1, 2**31 - 1])
def test_standard_normals_follow_their_definition(seed):
    """The vectorised generator equals the definition evaluated number by number (odd
    counts drop the last of a pair), and its numbers are standard normal."""
    got = standard_normals(seed, 1001)
    want = np.array(_splitmix64_normals(seed, 1001))
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-15)
    x = standard_normals(seed, 200_000)
    assert abs(x.mean()) < 0.01 and abs(x.std() - 1.0) < 0.01
    # fourth moment of a normal is 3; the tails are there
    assert abs(np.mean(x**4) - 3.0) < 0.1 and np.abs(x).max() > 4.0
