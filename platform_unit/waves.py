"""Irregular waves: JONSWAP spectrum and the random-amplitude scheme (docs/model.md, waves).

S(omega) = C (5/16) Hs^2 omega_p^4 omega^-5 exp(-1.25 (omega_p/omega)^4)
gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2)), sigma = 0.07 below omega_p and 0.09
above; C is computed numerically so that 4 sqrt(m0) = Hs over the represented band.

Random amplitudes (Merigaud and Ringwood): omega_k = k Delta_omega, Delta_omega = 2 pi / T,
Z_k = a_k + i b_k with a_k, b_k ~ N(0, S(omega_k) Delta_omega) (the standard normals of
:func:`standard_normals`: first all a_k, then all b_k). Then
eta(t) = Re sum_k Z_k e^{-i omega_k t} and F_exc,j(t) = Re sum_k X_j(omega_k) Z_k
e^{-i omega_k t} (Capytaine's convention), each evaluated on the whole record by one
inverse real FFT. Every realisation has its own m0 (Rayleigh amplitudes); only the
expectation equals (Hs/4)^2.

The record length T is ``waves.record_length_s`` or, when that is null, the fixed
:data:`DEFAULT_RECORD_S` (:func:`record_length`), whatever the run's duration: a sea state
and a seed fix the realisation, the duration only cuts it (a run of 300 s sees the first
300 s of the sea a run of 900 s sees). A run longer than the record sees it repeat (the
record is periodic in T). The record and the arrays built on it grow with T, not with the
run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from platform_unit.database import HydroDatabase
from platform_unit.parameters import WaveParameters

#: Length of the wave record [s] when ``waves.record_length_s`` is null, the same for every
#: run duration: two hours, longer than every run of the paper's study (the longest,
#: L = 1300 m, lasts about 7000 s), within the up to about three hours a sea state is taken
#: as stationary. A shorter run sees the start of this record, a longer one sees it repeat.
#: (The native platform FMU, fmus/native/platform.c, holds the same value.)
DEFAULT_RECORD_S = 7200.0


def record_length(params: WaveParameters) -> float:
    """Length T [s] of the wave record: ``params.record_length_s`` when set, else
    :data:`DEFAULT_RECORD_S`. It does not depend on the run's duration: a sea state and a
    seed fix the realisation, a run only cuts it."""
    if params.record_length_s is not None:
        return params.record_length_s
    return DEFAULT_RECORD_S


def jonswap_shape(omega: np.ndarray, hs_m: float, tp_s: float, gamma: float) -> np.ndarray:
    """Un-normalised JONSWAP S(omega) with C = 1 [m^2 s/rad]; zero at omega <= 0."""
    w = np.asarray(omega, dtype=float)
    wp = 2 * math.pi / tp_s
    out = np.zeros_like(w)
    pos = w > 0
    wpos = w[pos]
    sigma = np.where(wpos <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((wpos - wp) ** 2) / (2 * sigma**2 * wp**2))
    out[pos] = (5.0 / 16.0) * hs_m**2 * wp**4 * wpos**-5 * np.exp(-1.25 * (wp / wpos) ** 4) * peak
    return out


def jonswap(
    omega: np.ndarray,
    hs_m: float,
    tp_s: float,
    gamma: float,
    *,
    band: tuple[float, float] | None = None,
    n_quad: int = 20001,
) -> np.ndarray:
    """JONSWAP S(omega) [m^2 s/rad], normalised numerically: 4 sqrt(m0) = Hs.

    Parameters
    ----------
    omega : array
        Frequencies [rad/s].
    hs_m, tp_s, gamma : float
        Significant height [m], peak period [s], peak-shape parameter [-].
    band : (float, float), optional
        The band [rad/s] over which m0 is integrated (default: 0.05 omega_p to 20 omega_p,
        which holds all but a negligible tail).
    """
    wp = 2 * math.pi / tp_s
    lo, hi = band if band is not None else (0.05 * wp, 20 * wp)
    grid = np.linspace(lo, hi, n_quad)
    m0 = np.trapezoid(jonswap_shape(grid, hs_m, tp_s, gamma), grid)
    c = (hs_m / 4.0) ** 2 / m0
    return c * jonswap_shape(omega, hs_m, tp_s, gamma)


@dataclass(frozen=True, eq=False)
class WaveRecord:
    """A realised wave record on the grid t_n = n dt, n = 0 .. N-1 (periodic, T = N dt).

    Attributes
    ----------
    dt : float
        Sample interval [s].
    elevation : ndarray (N,)
        Free-surface elevation at the origin [m].
    excitation : ndarray (N, 6)
        Wave excitation force and moment about the c.o.g. [N, N m].
    omega : ndarray (K,)
        Component frequencies [rad/s]; ``amplitudes`` (K,) complex Z_k [m];
        ``spectrum`` (K,) the target S(omega_k) [m^2 s/rad].
    """

    dt: float
    elevation: np.ndarray
    excitation: np.ndarray
    omega: np.ndarray
    amplitudes: np.ndarray
    spectrum: np.ndarray

    @property
    def n_samples(self) -> int:
        return self.elevation.size

    @property
    def duration_s(self) -> float:
        return self.n_samples * self.dt


#: Increment and output-mixing constants of the splitmix64 generator (docs/model.md, waves).
_SPLITMIX_GAMMA = 0x9E3779B97F4A7C15
_SPLITMIX_MUL1 = 0xBF58476D1CE4E5B9
_SPLITMIX_MUL2 = 0x94D049BB133111EB


def standard_normals(seed: int, count: int) -> np.ndarray:
    """``count`` standard normal numbers from ``seed``, portable (docs/model.md, waves).

    splitmix64 (the i-th raw output, i = 1, 2, ..., mixes the state seed + i * gamma
    mod 2^64) gives uniforms u = (floor(x / 2^11) + 1) 2^-53 in (0, 1]; Box-Muller turns
    each pair (u_1, u_2) into r cos(2 pi u_2), r sin(2 pi u_2) with r = sqrt(-2 ln u_1).
    Simple enough to be written in any language (the native FMUs draw the same numbers).
    """
    n_pairs = (count + 1) // 2
    with np.errstate(over="ignore"):
        i = np.arange(1, 2 * n_pairs + 1, dtype=np.uint64)
        z = np.uint64(seed) + i * np.uint64(_SPLITMIX_GAMMA)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(_SPLITMIX_MUL1)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(_SPLITMIX_MUL2)
        z = z ^ (z >> np.uint64(31))
    u = ((z >> np.uint64(11)) + np.uint64(1)).astype(np.float64) * 2.0**-53
    r = np.sqrt(-2.0 * np.log(u[0::2]))
    angle = (2.0 * math.pi) * u[1::2]
    out = np.empty(2 * n_pairs)
    out[0::2] = r * np.cos(angle)
    out[1::2] = r * np.sin(angle)
    return out[:count]


def _synthesise(coeffs: np.ndarray, n: int) -> np.ndarray:
    """Re sum_k c_k e^{-i omega_k t_n} for omega_k = k 2pi/(n dt), k = 0..n/2, by irfft."""
    spec = np.zeros((n // 2 + 1, *coeffs.shape[1:]), dtype=complex)
    m = min(coeffs.shape[0], n // 2 + 1)
    spec[:m] = np.conj(coeffs[:m]) * (n / 2.0)
    spec[0] = 0.0
    return np.fft.irfft(spec, n=n, axis=0)


def _synthesise_columns(coeffs: np.ndarray, n: int, out: np.ndarray | None = None) -> np.ndarray:
    """:func:`_synthesise` of the columns of ``coeffs`` (K, m) one at a time, into ``out``
    (n, m) (default: a new array).

    The same numbers as one transform of all columns (every column is its own inverse
    FFT either way), but the temporaries (the zero-padded spectrum and the transform) are
    those of one column, not of the m columns: with the record's n samples and a few dozen
    columns they would be several times the result.
    """
    if out is None:
        out = np.empty((n, coeffs.shape[1]))
    for j in range(coeffs.shape[1]):
        out[:, j] = _synthesise(np.ascontiguousarray(coeffs[:, j]), n)
    return out


def realise(
    params: WaveParameters,
    db: HydroDatabase | None,
    *,
    dt: float,
    excitation: bool = True,
) -> WaveRecord:
    """Draw one random-amplitude realisation and synthesise eta and F_exc (one irfft each).

    Parameters
    ----------
    params : WaveParameters
        Sea state, heading, seed, record length (:func:`record_length`, not the run's
        duration) and highest component.
    db : HydroDatabase or None
        Source of X(omega, heading); None gives the elevation only (zero excitation).
    dt : float
        Sample interval [s] (the platform's internal step).
    excitation : bool
        False: the same components and elevation, the excitation left at zero (for a
        caller that needs only the waves, not their force).
    """
    t_rec = record_length(params)
    n = round(t_rec / dt)
    if n < 4:
        raise ValueError(f"wave record of {t_rec} s is too short for dt = {dt} s")
    n += n % 2  # even length: the Nyquist bin is never used for a component
    dw = 2 * math.pi / (n * dt)
    w_max = params.max_frequency_rad_s
    if db is not None:
        w_max = min(w_max, float(db.omega[-1]))
    w_max = min(w_max, math.pi / dt * 0.999)
    k = np.arange(1, int(w_max / dw) + 1)
    omega = k * dw
    s = jonswap(
        omega,
        params.significant_height_m,
        params.peak_period_s,
        params.gamma,
        band=(dw * 0.5, w_max + dw * 0.5),
    )
    std = np.sqrt(s * dw)
    normals = standard_normals(params.seed, 2 * omega.size)
    z = normals[: omega.size] * std + 1j * normals[omega.size :] * std
    if not params.enabled:
        z = np.zeros_like(z)
    coeffs = np.zeros(k[-1] + 1 if k.size else 1, dtype=complex)
    coeffs[k] = z
    eta = _synthesise(coeffs, n)
    if db is not None and excitation:
        x = excitation_coefficients(db, params.heading_rad, omega)
        fcoef = np.zeros((coeffs.size, 6), dtype=complex)
        fcoef[k] = x * z[:, None]
        force = _synthesise_columns(fcoef, n)  # one DOF at a time (its docstring)
    else:
        force = np.zeros((n, 6))
    return WaveRecord(dt=dt, elevation=eta, excitation=force, omega=omega, amplitudes=z, spectrum=s)


def elevation_at(
    record: WaveRecord, heading_rad: float, points_xy: np.ndarray, *, g: float = 9.81
) -> np.ndarray:
    """Undisturbed elevation [m] at horizontal points (N, m): for a wave along the heading
    beta, eta(x, y, t) = Re sum Z_k e^{i k_k (x cos beta + y sin beta)} e^{-i omega_k t}
    (deep water, k = omega^2 / g; at the origin the record's own elevation)."""
    pts = np.atleast_2d(np.asarray(points_xy, dtype=float))
    n = record.n_samples
    if record.omega.size == 0:
        return np.zeros((n, pts.shape[0]))
    dw = 2 * math.pi / (n * record.dt)
    k = np.rint(record.omega / dw).astype(int)
    along = pts[:, 0] * math.cos(heading_rad) + pts[:, 1] * math.sin(heading_rad)
    coeffs = np.zeros((k[-1] + 1, pts.shape[0]), dtype=complex)
    coeffs[k] = record.amplitudes[:, None] * np.exp(1j * np.outer(record.omega**2 / g, along))
    return _synthesise_columns(coeffs, n)


def particle_velocities(
    record: WaveRecord, depths_m: np.ndarray, *, g: float = 9.81
) -> tuple[np.ndarray, np.ndarray]:
    """Undisturbed deep-water (Airy) particle velocities on the vertical axis x = y = 0.

    For each component, with k = omega^2 / g and z <= 0 below the still water level:
    u = Re(omega Z e^{kz} e^{-i omega t}) along the heading and
    w = Re(-i omega Z e^{kz} e^{-i omega t}) (e^{-i omega t} convention of the record).

    Parameters
    ----------
    record : WaveRecord
        The realised record (its components and grid).
    depths_m : array (m,)
        Heights z of the points below the still water level [m] (<= 0).

    Returns
    -------
    u, w : ndarray (N, m)
        Horizontal (along the heading) and vertical velocity [m/s] at t_n = n dt.
    """
    m = np.size(depths_m)
    u = particle_velocity_columns(record, depths_m, np.zeros(m, dtype=bool), g=g)
    w = particle_velocity_columns(record, depths_m, np.ones(m, dtype=bool), g=g)
    return u, w


def particle_velocity_columns(
    record: WaveRecord,
    depths_m: np.ndarray,
    vertical: np.ndarray,
    *,
    g: float = 9.81,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """One particle velocity per point of the axis: (N, m), column j the horizontal
    velocity u (``vertical[j]`` false) or the vertical one w (true) of
    :func:`particle_velocities` at the height ``depths_m[j]`` [m/s], the same numbers.

    Synthesised a column at a time (:func:`_synthesise_columns`) into ``out`` (default: a
    new array), so that the memory is that of the result, not of u and w at every point.
    """
    z = np.minimum(np.asarray(depths_m, dtype=float), 0.0)
    vertical = np.asarray(vertical, dtype=bool)
    if vertical.shape != z.shape:
        raise ValueError(f"vertical has shape {vertical.shape}, the depths {z.shape}")
    n = record.n_samples
    if out is None:
        out = np.empty((n, z.size))
    if record.omega.size == 0:
        out[:] = 0.0
        return out
    dw = 2 * math.pi / (n * record.dt)
    k = np.rint(record.omega / dw).astype(int)
    decay = np.exp(np.outer(record.omega**2 / g, z))  # (K, m)
    coeffs = np.zeros((k[-1] + 1, z.size), dtype=complex)
    for sel, factor in ((~vertical, record.omega), (vertical, -1j * record.omega)):
        if sel.any():
            values = (factor * record.amplitudes)[:, None] * decay[:, sel]
            coeffs[np.ix_(k, np.flatnonzero(sel))] = values
    return _synthesise_columns(coeffs, n, out)


def excitation_coefficients(db: HydroDatabase, heading_rad: float, omega: np.ndarray) -> np.ndarray:
    """X(omega) (K, 6) interpolated in amplitude-phase-free form (real and imaginary parts).

    Below the lowest database frequency the excitation goes linearly to zero at omega = 0;
    above the highest it is zero.
    """
    x = db.excitation_at(heading_rad)
    wg = np.concatenate([[0.0], db.omega])
    xg = np.concatenate([np.zeros((1, 6), dtype=complex), x], axis=0)
    out = np.empty((omega.size, 6), dtype=complex)
    for j in range(6):
        out[:, j] = np.interp(omega, wg, xg[:, j].real, right=0.0) + 1j * np.interp(
            omega, wg, xg[:, j].imag, right=0.0
        )
    return out


__all__ = [
    "DEFAULT_RECORD_S",
    "WaveRecord",
    "elevation_at",
    "excitation_coefficients",
    "jonswap",
    "jonswap_shape",
    "particle_velocities",
    "particle_velocity_columns",
    "realise",
    "record_length",
    "standard_normals",
]
