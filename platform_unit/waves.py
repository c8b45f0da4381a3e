"""Irregular waves: JONSWAP spectrum and the random-amplitude scheme (docs/model.md, waves).

S(omega) = C (5/16) Hs^2 omega_p^4 omega^-5 exp(-1.25 (omega_p/omega)^4)
gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2)), sigma = 0.07 below omega_p and 0.09
above; C is computed numerically so that 4 sqrt(m0) = Hs over the represented band.

Random amplitudes (Merigaud and Ringwood): omega_k = k Delta_omega, Delta_omega = 2 pi / T,
Z_k = a_k + i b_k with a_k, b_k ~ N(0, S(omega_k) Delta_omega) (the standard normals of
:func:`standard_normals`: first all a_k, then all b_k). Then
eta(t) = Re sum_k Z_k e^{-i omega_k t} and F_exc,j(t) = Re sum_k X_j(omega_k) Z_k
e^{-i omega_k t} (Capytaine's convention), each evaluated on the whole record by one
discrete Fourier transform (:mod:`platform_unit.fft`). Every realisation has its own m0
(Rayleigh amplitudes); only the expectation equals (Hs/4)^2.

The realisation is written as numba kernels (``*_into``, :func:`record_samples`,
:func:`components`, :func:`synthesise_record`) under the kernel coding rules of
``docs/architecture.md``: the same compiled code realises the record in the process and
in the native platform FMU.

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

from platform_unit import fft as _fft
from platform_unit._jit import njit
from platform_unit.database import HydroDatabase
from platform_unit.parameters import WaveParameters

#: Length of the wave record [s] when ``waves.record_length_s`` is null, the same for every
#: run duration: two hours, longer than every run of the paper's study (the longest,
#: L = 1300 m, lasts about 7000 s), within the up to about three hours a sea state is taken
#: as stationary. A shorter run sees the start of this record, a longer one sees it repeat.
DEFAULT_RECORD_S = 7200.0


def record_length(params: WaveParameters) -> float:
    """Length T [s] of the wave record: ``params.record_length_s`` when set, else
    :data:`DEFAULT_RECORD_S`. It does not depend on the run's duration: a sea state and a
    seed fix the realisation, a run only cuts it."""
    if params.record_length_s is not None:
        return params.record_length_s
    return DEFAULT_RECORD_S


#: Points of the trapezoidal rule that normalises the spectrum over its band.
N_QUAD = 20001


@njit(cache=True)
def jonswap_shape_at(w, hs_m, tp_s, gamma):
    """Un-normalised JONSWAP S(omega) with C = 1 at one frequency [m^2 s/rad]; zero at
    omega <= 0 (a kernel: the realisation's and the native FMU's)."""
    if not w > 0.0:
        return 0.0
    wp = 2.0 * np.pi / tp_s
    sigma = 0.07 if w <= wp else 0.09
    peak = gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    return (5.0 / 16.0) * hs_m**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (wp / w) ** 4) * peak


@njit(cache=True)
def jonswap_scale(hs_m, tp_s, gamma, lo, hi, n_quad):
    """C of :func:`jonswap`: (Hs / 4)^2 / m0, m0 of the shape over [lo, hi] by the
    trapezoidal rule on ``n_quad`` equidistant points (summed in order)."""
    step = (hi - lo) / (n_quad - 1)
    m0 = 0.0
    x0 = lo
    y0 = jonswap_shape_at(lo, hs_m, tp_s, gamma)
    for i in range(1, n_quad):
        x1 = hi if i == n_quad - 1 else i * step + lo
        y1 = jonswap_shape_at(x1, hs_m, tp_s, gamma)
        m0 += (x1 - x0) * (y1 + y0) / 2.0
        x0 = x1
        y0 = y1
    return (hs_m / 4.0) ** 2 / m0


@njit(cache=True)
def _shape_into(omega, hs_m, tp_s, gamma, scale, out):
    for i in range(omega.shape[0]):
        out[i] = scale * jonswap_shape_at(omega[i], hs_m, tp_s, gamma)


def jonswap_shape(omega: np.ndarray, hs_m: float, tp_s: float, gamma: float) -> np.ndarray:
    """Un-normalised JONSWAP S(omega) with C = 1 [m^2 s/rad]; zero at omega <= 0."""
    w = np.ascontiguousarray(omega, dtype=float)
    out = np.empty(w.shape)
    _shape_into(w.ravel(), float(hs_m), float(tp_s), float(gamma), 1.0, out.reshape(-1))
    return out


def jonswap(
    omega: np.ndarray,
    hs_m: float,
    tp_s: float,
    gamma: float,
    *,
    band: tuple[float, float] | None = None,
    n_quad: int = N_QUAD,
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
    c = jonswap_scale(float(hs_m), float(tp_s), float(gamma), float(lo), float(hi), n_quad)
    w = np.ascontiguousarray(omega, dtype=float)
    out = np.empty(w.shape)
    _shape_into(w.ravel(), float(hs_m), float(tp_s), float(gamma), c, out.reshape(-1))
    return out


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


@njit(cache=True)
def _uniform(s0, i, gamma, m1, m2, scale):
    """The i-th splitmix64 output from the seed s0 as a uniform in (0, 1]."""
    z = s0 + i * gamma
    z = (z ^ (z >> np.uint64(30))) * m1
    z = (z ^ (z >> np.uint64(27))) * m2
    z = z ^ (z >> np.uint64(31))
    return np.float64((z >> np.uint64(11)) + np.uint64(1)) * scale


@njit(cache=True)
def normals_into(seed, out):
    """``out.size`` standard normal numbers from ``seed`` (>= 0) into ``out`` (the kernel
    of :func:`standard_normals`)."""
    count = out.shape[0]
    s0 = np.uint64(seed)
    gamma = np.uint64(_SPLITMIX_GAMMA)
    m1 = np.uint64(_SPLITMIX_MUL1)
    m2 = np.uint64(_SPLITMIX_MUL2)
    scale = 2.0**-53
    for j in range((count + 1) // 2):
        u1 = _uniform(s0, np.uint64(2 * j + 1), gamma, m1, m2, scale)
        u2 = _uniform(s0, np.uint64(2 * j + 2), gamma, m1, m2, scale)
        r = np.sqrt(-2.0 * np.log(u1))
        angle = (2.0 * np.pi) * u2
        out[2 * j] = r * np.cos(angle)
        if 2 * j + 1 < count:
            out[2 * j + 1] = r * np.sin(angle)


def standard_normals(seed: int, count: int) -> np.ndarray:
    """``count`` standard normal numbers from ``seed``, portable (docs/model.md, waves).

    splitmix64 (the i-th raw output, i = 1, 2, ..., mixes the state seed + i * gamma
    mod 2^64) gives uniforms u = (floor(x / 2^11) + 1) 2^-53 in (0, 1]; Box-Muller turns
    each pair (u_1, u_2) into r cos(2 pi u_2), r sin(2 pi u_2) with r = sqrt(-2 ln u_1).
    Simple enough to be written in any language (:func:`normals_into`, the kernel the
    native FMU compiles too).
    """
    out = np.empty(int(count))
    with np.errstate(over="ignore"):  # (interpreted: the products wrap modulo 2^64)
        normals_into(int(seed), out)
    return out


@njit(cache=True)
def record_samples(t_rec, dt):
    """Samples N of the record of T = ``t_rec`` [s] at ``dt`` [s]: T / dt rounded (half to
    even), made even (the Nyquist bin is never a component); -1 if fewer than 4."""
    n = np.int64(np.rint(t_rec / dt))
    if n < 4:
        return -1
    return n + n % 2


@njit(cache=True)
def components(n, dt, max_frequency, omega_db_max):
    """(K, d omega, w_max): the components k = 1..K of a record of n samples at ``dt`` [s], up
    to the lowest of ``max_frequency``, the database's highest frequency and 0.999 of the
    Nyquist frequency [rad/s]."""
    dw = 2.0 * np.pi / (n * dt)
    w_max = min(max_frequency, omega_db_max)
    w_max = min(w_max, np.pi / dt * 0.999)
    return np.int64(w_max / dw), dw, w_max


@njit(cache=True)
def amplitudes_into(normals, hs_m, tp_s, gamma, enabled, dw, w_max, omega, spectrum, z_re, z_im):
    """The components: omega_k = k d omega, the target S(omega_k) normalised over the band
    (d omega / 2, w_max + d omega / 2), Z_k = a_k + i b_k with a_k, b_k the normals (all
    a_k first) times sqrt(S d omega); zero if not ``enabled``."""
    nk = omega.shape[0]
    c = 0.0
    if nk > 0:
        c = jonswap_scale(hs_m, tp_s, gamma, dw * 0.5, w_max + dw * 0.5, N_QUAD)
    for k in range(nk):
        w = (k + 1) * dw
        omega[k] = w
        spectrum[k] = c * jonswap_shape_at(w, hs_m, tp_s, gamma)
        std = np.sqrt(spectrum[k] * dw)
        z_re[k] = normals[k] * std if enabled else 0.0
        z_im[k] = normals[nk + k] * std if enabled else 0.0


@njit(cache=True)
def interp_into(x, xp, fp, stride, col, out):
    """np.interp(x, [0, xp], [0, f], right=0) for increasing ``x``, f_j = fp[j stride +
    col] (a column of a flat array): the coefficients go linearly to zero at omega = 0
    and are zero above the highest frequency."""
    nw = xp.shape[0]
    j = 0  # x[i] lies in [xp[j - 1], xp[j]) (xp[-1] = 0)
    for i in range(x.shape[0]):
        v = x[i]
        if v > xp[nw - 1]:
            out[i] = 0.0
            continue
        if v == xp[nw - 1]:
            out[i] = fp[(nw - 1) * stride + col]
            continue
        while j < nw and xp[j] <= v:
            j += 1
        x0 = 0.0 if j == 0 else xp[j - 1]
        f0 = 0.0 if j == 0 else fp[(j - 1) * stride + col]
        slope = (fp[j * stride + col] - f0) / (xp[j] - x0)
        out[i] = slope * (v - x0) + f0


@njit(cache=True)
def synthesise_record(
    z_re, z_im, omega, omega_db, x_re, x_im, with_force, elevation, excitation, c_re, c_im, x_k, w
):
    """eta and F_exc on the record's grid: ``elevation`` (n), ``excitation`` (n, 6, flat)
    (zero unless ``with_force``), from the amplitudes Z_k and X(omega) (``x_re``,
    ``x_im``: (nw, 6), flat, at ``omega_db``) interpolated at the components. Work: ``c_re``,
    ``c_im``, ``x_k`` (K each) and ``w`` (:func:`platform_unit.fft.synthesis_plan`)."""
    _fft.synthesise(z_re, z_im, elevation, 0, 1, False, w)
    nk = omega.shape[0]
    if not with_force:
        for t in range(excitation.shape[0]):
            excitation[t] = 0.0
        return
    for j in range(6):
        interp_into(omega, omega_db, x_re, 6, j, c_re)
        interp_into(omega, omega_db, x_im, 6, j, x_k)
        for k in range(nk):  # X_j Z_k
            xr, xi = c_re[k], x_k[k]
            c_re[k] = xr * z_re[k] - xi * z_im[k]
            c_im[k] = xr * z_im[k] + xi * z_re[k]
        _fft.synthesise(c_re, c_im, excitation, j, 6, False, w)


@njit(cache=True)
def velocity_columns_into(z_re, z_im, omega, g, depths, vertical, single, out, c_re, c_im, w):
    """The particle velocities of :func:`particle_velocity_columns` into ``out`` (n, m,
    flat):
    column j the horizontal velocity Re(omega Z e^{kz} ..) or (``vertical[j]`` nonzero)
    the vertical one Re(-i omega Z e^{kz} ..) at the height ``depths[j]`` (<= 0), deep
    water k = omega^2 / g. ``single``: rounded to single precision."""
    nk = omega.shape[0]
    m = depths.shape[0]
    for j in range(m):
        z = min(depths[j], 0.0)
        for k in range(nk):
            wk = omega[k]
            d = np.exp(wk**2 / g * z)
            if vertical[j] != 0:  # -i omega Z
                c_re[k] = wk * z_im[k] * d
                c_im[k] = -(wk * z_re[k]) * d
            else:
                c_re[k] = wk * z_re[k] * d
                c_im[k] = wk * z_im[k] * d
        _fft.synthesise(c_re, c_im, out, j, m, single, w)


def _synthesis_work(n: int) -> np.ndarray:
    """The planned work array of :func:`platform_unit.fft.synthesise` for n samples."""
    w = np.empty(_fft.synthesis_size(n))
    _fft.synthesis_plan(n, w)
    return w


def _flat(out: np.ndarray) -> np.ndarray:
    """``out`` as a flat array: a view if it is C-contiguous, else a new array (the
    caller copies it back)."""
    if out.flags.c_contiguous:
        return out.reshape(-1)
    return np.empty(out.size, dtype=out.dtype)


def _synthesise_columns(coeffs: np.ndarray, n: int, out: np.ndarray | None = None) -> np.ndarray:
    """Re sum_k c_k e^{-i omega_k t_j} of each column of ``coeffs`` (K + 1, m), row k the
    coefficient of omega_k = k 2 pi / (n dt) (row 0 unused), into ``out`` (n, m) (default:
    a new array): each column its own transform (:func:`platform_unit.fft.synthesise`)."""
    if out is None:
        out = np.empty((n, coeffs.shape[1]))
    flat = _flat(out)
    w = _synthesis_work(n)
    for j in range(coeffs.shape[1]):
        c = coeffs[1:, j]
        re, im = np.ascontiguousarray(c.real), np.ascontiguousarray(c.imag)
        _fft.synthesise(re, im, flat, j, coeffs.shape[1], out.dtype == np.float32, w)
    if not np.shares_memory(flat, out):
        out[...] = flat.reshape(out.shape)
    return out


def realise(
    params: WaveParameters,
    db: HydroDatabase | None,
    *,
    dt: float,
    excitation: bool = True,
) -> WaveRecord:
    """Draw one random-amplitude realisation and synthesise eta and F_exc.

    The numbers are those of the kernels the native platform FMU compiles too
    (:func:`record_samples`, :func:`components`, :func:`normals_into`,
    :func:`amplitudes_into`, :func:`synthesise_record`, the transforms of
    :mod:`platform_unit.fft`): one transform of N / 2 per series.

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
    n = int(record_samples(float(t_rec), float(dt)))
    if n < 0:
        raise ValueError(f"wave record of {t_rec} s is too short for dt = {dt} s")
    w_db = float(db.omega[-1]) if db is not None else math.inf
    nk, dw, w_max = components(n, float(dt), float(params.max_frequency_rad_s), w_db)
    nk = int(nk)
    omega, spectrum = np.empty(nk), np.empty(nk)
    z_re, z_im = np.empty(nk), np.empty(nk)
    normals = np.ascontiguousarray(standard_normals(params.seed, 2 * nk), dtype=float)
    amplitudes_into(
        normals,
        float(params.significant_height_m),
        float(params.peak_period_s),
        float(params.gamma),
        bool(params.enabled),
        dw,
        w_max,
        omega,
        spectrum,
        z_re,
        z_im,
    )
    with_force = db is not None and excitation
    if with_force:
        x = db.excitation_at(params.heading_rad)
        omega_db = np.ascontiguousarray(db.omega, dtype=float)
        x_re, x_im = np.ascontiguousarray(x.real).ravel(), np.ascontiguousarray(x.imag).ravel()
    else:
        omega_db, x_re, x_im = np.ones(1), np.zeros(6), np.zeros(6)
    eta = np.empty(n)
    force = np.empty((n, 6))
    work = (np.empty(nk), np.empty(nk), np.empty(nk), _synthesis_work(n))
    synthesise_record(
        z_re, z_im, omega, omega_db, x_re, x_im, with_force, eta, force.reshape(-1), *work
    )
    z = z_re + 1j * z_im
    return WaveRecord(
        dt=dt, elevation=eta, excitation=force, omega=omega, amplitudes=z, spectrum=spectrum
    )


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
    z = np.ascontiguousarray(depths_m, dtype=float).reshape(-1)
    vertical = np.asarray(vertical, dtype=bool)
    if vertical.shape != np.shape(depths_m):
        raise ValueError(f"vertical has shape {vertical.shape}, the depths {np.shape(depths_m)}")
    n = record.n_samples
    if out is None:
        out = np.empty((n, z.size))
    if record.omega.size == 0:
        out[:] = 0.0
        return out
    nk = record.omega.size
    flat = _flat(out)
    velocity_columns_into(
        np.ascontiguousarray(record.amplitudes.real),
        np.ascontiguousarray(record.amplitudes.imag),
        np.ascontiguousarray(record.omega, dtype=float),
        float(g),
        z,
        vertical.reshape(-1).astype(np.float64),
        out.dtype == np.float32,
        flat,
        np.empty(nk),
        np.empty(nk),
        _synthesis_work(n),
    )
    if not np.shares_memory(flat, out):
        out[...] = flat.reshape(out.shape)
    return out


def excitation_coefficients(db: HydroDatabase, heading_rad: float, omega: np.ndarray) -> np.ndarray:
    """X(omega) (K, 6) interpolated in amplitude-phase-free form (real and imaginary parts).

    Below the lowest database frequency the excitation goes linearly to zero at omega = 0;
    above the highest it is zero.
    """
    x = db.excitation_at(heading_rad)
    w = np.ascontiguousarray(omega, dtype=float)
    xp = np.ascontiguousarray(db.omega, dtype=float)
    out = np.empty((w.size, 6), dtype=complex)
    re, im = np.empty(w.size), np.empty(w.size)
    x_re, x_im = np.ascontiguousarray(x.real).ravel(), np.ascontiguousarray(x.imag).ravel()
    for j in range(6):
        interp_into(w, xp, x_re, 6, j, re)
        interp_into(w, xp, x_im, 6, j, im)
        out[:, j] = re + 1j * im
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
