"""Discrete Fourier transform of any length, written as numba kernels.

The wave record (:mod:`platform_unit.waves`) is synthesised by these transforms, in the
process and in the native platform FMU alike (one implementation, compiled by numba for
both), so they follow the kernel coding rules of ``docs/architecture.md``: no exception,
no allocation (the caller passes a work array of :func:`work_size` slots, laid out by
:func:`plan`), no fastmath, math from libm.

:func:`forward` computes X_t = sum_k x_k e^{-2 pi i k t / n} in place on separate real and
imaginary arrays:

* when every prime factor of n is at most :data:`MAX_DIRECT`: a Stockham autosort
  transform (decimation in frequency, no bit reversal), one pass per factor, with
  butterflies written out for the radices 2, 3, 4 and 5 and a direct DFT of the factor
  for any other prime;
* else (a large prime factor): Bluestein's chirp-z transform, X_t = c_t sum_k (x_k c_k)
  conj(c_{t-k}) with c_j = e^{-i pi j^2 / n}, the convolution by transforms of a power of
  two M >= 2n - 1.

The twiddle factors are evaluated each from its own angle (no recurrence), so the error
stays at a few units in the last place of the largest value.

:func:`synthesise` evaluates a real series Re sum_k c_k e^{-2 pi i k t / n} on n (even)
samples by one transform of n / 2.

Without numba (the kernels then run as plain Python, :mod:`platform_unit._jit`) a
transform written in Python would take minutes for a record of hours; there
:func:`synthesise` and :func:`synthesis_plan` are numpy's inverse real FFT instead: the
same series to round-off (``tests/test_platform_fft.py`` bounds the difference at 1e-12
of the series' scale), not the same bits.
"""

from __future__ import annotations

import numpy as np

from platform_unit._jit import HAVE_NUMBA, njit

#: Prime factors up to this are one pass of the mixed-radix transform; a larger one
#: sends the length to Bluestein's transform.
MAX_DIRECT = 61
#: Slots of the plan header: the length n, the length N of the mixed-radix transform (n,
#: or Bluestein's M), Bluestein (0/1), the number of factors, then the factors.
_H_N, _H_LEN, _H_BLUE, _H_NF, _H_F = 0, 1, 2, 3, 4
_MAX_FACTORS = 64
HEADER = _H_F + _MAX_FACTORS

_TWO_PI = 2.0 * np.pi


@njit(cache=True)
def _smooth(n):
    """Whether every prime factor of n is at most MAX_DIRECT."""
    r = n
    f = 2
    while r > 1 and f <= MAX_DIRECT:
        while r % f == 0:
            r //= f
        f += 1
    return r == 1


@njit(cache=True)
def _bluestein_length(n):
    m = 1
    while m < 2 * n - 1:
        m *= 2
    return m


@njit(cache=True)
def work_size(n):
    """Slots (float64) of the work array of a transform of length ``n`` >= 1."""
    if _smooth(n):
        return HEADER + 4 * n
    m = _bluestein_length(n)
    return HEADER + 8 * m + 2 * n


@njit(cache=True)
def _factorise(length, w):
    """The factors of ``length`` into the plan header: 4s first, then 2, 3, 5, ..."""
    r = length
    nf = 0
    while r % 4 == 0:
        w[_H_F + nf] = 4.0
        nf += 1
        r //= 4
    f = 2
    while r > 1:
        while r % f == 0:
            w[_H_F + nf] = f
            nf += 1
            r //= f
        f += 1
    w[_H_NF] = nf


@njit(cache=True)
def _twiddles(length, w, offset):
    """w_j = e^{-2 pi i j / length}, j < length, at ``offset`` (real parts, then imaginary)."""
    for j in range(length):
        a = -_TWO_PI * j / length
        w[offset + j] = np.cos(a)
        w[offset + length + j] = np.sin(a)


@njit(cache=True)
def plan(n, w):
    """Prepare the work array ``w`` (:func:`work_size` slots) for transforms of length n.

    Layout: the header, the twiddles (2 N), the scratch (2 N), and for Bluestein the
    chirp c (2 n), the transform of the chirp filter (2 M) and the padded sequence (2 M).
    """
    blue = not _smooth(n)
    length = _bluestein_length(n) if blue else n
    w[_H_N] = n
    w[_H_LEN] = length
    w[_H_BLUE] = 1.0 if blue else 0.0
    _factorise(length, w)
    _twiddles(length, w, HEADER)
    if blue:
        c0 = HEADER + 4 * length
        for j in range(n):
            q = (np.int64(j) * np.int64(j)) % (2 * n)  # j^2 mod 2n: the angle stays small
            a = np.pi * q / n
            w[c0 + j] = np.cos(a)
            w[c0 + n + j] = -np.sin(a)
        h0 = c0 + 2 * n
        hr = w[h0 : h0 + length]
        hi = w[h0 + length : h0 + 2 * length]
        for j in range(length):
            hr[j] = 0.0
            hi[j] = 0.0
        hr[0] = w[c0]
        hi[0] = -w[c0 + n]
        for j in range(1, n):
            hr[j] = w[c0 + j]
            hi[j] = -w[c0 + n + j]
            hr[length - j] = hr[j]
            hi[length - j] = hi[j]
        _stockham(hr, hi, w, length)


@njit(cache=True)
def _pass(p, m, s, xr, xi, yr, yi, twr, twi):
    """One Stockham pass of radix p: m butterflies of stride s (n = p m s)."""
    if p == 2:
        for j in range(m):
            wr, wi = twr[s * j], twi[s * j]
            for q in range(s):
                i0 = q + s * j
                i1 = i0 + s * m
                ar, ai, br, bi = xr[i0], xi[i0], xr[i1], xi[i1]
                o = q + s * 2 * j
                yr[o] = ar + br
                yi[o] = ai + bi
                dr, di = ar - br, ai - bi
                yr[o + s] = dr * wr - di * wi
                yi[o + s] = dr * wi + di * wr
    elif p == 4:
        for j in range(m):
            w1r, w1i = twr[s * j], twi[s * j]
            w2r, w2i = twr[2 * s * j], twi[2 * s * j]
            w3r, w3i = twr[3 * s * j], twi[3 * s * j]
            for q in range(s):
                i0 = q + s * j
                sm = s * m
                a0r, a0i = xr[i0], xi[i0]
                a1r, a1i = xr[i0 + sm], xi[i0 + sm]
                a2r, a2i = xr[i0 + 2 * sm], xi[i0 + 2 * sm]
                a3r, a3i = xr[i0 + 3 * sm], xi[i0 + 3 * sm]
                s02r, s02i = a0r + a2r, a0i + a2i
                d02r, d02i = a0r - a2r, a0i - a2i
                s13r, s13i = a1r + a3r, a1i + a3i
                d13r, d13i = a1r - a3r, a1i - a3i
                o = q + s * 4 * j
                yr[o] = s02r + s13r
                yi[o] = s02i + s13i
                # t = 1: d02 - i d13; t = 2: s02 - s13; t = 3: d02 + i d13
                tr, ti = d02r + d13i, d02i - d13r
                yr[o + s] = tr * w1r - ti * w1i
                yi[o + s] = tr * w1i + ti * w1r
                tr, ti = s02r - s13r, s02i - s13i
                yr[o + 2 * s] = tr * w2r - ti * w2i
                yi[o + 2 * s] = tr * w2i + ti * w2r
                tr, ti = d02r - d13i, d02i + d13r
                yr[o + 3 * s] = tr * w3r - ti * w3i
                yi[o + 3 * s] = tr * w3i + ti * w3r
    elif p == 3:
        s3 = np.sqrt(3.0) / 2.0
        for j in range(m):
            w1r, w1i = twr[s * j], twi[s * j]
            w2r, w2i = twr[2 * s * j], twi[2 * s * j]
            for q in range(s):
                i0 = q + s * j
                sm = s * m
                a0r, a0i = xr[i0], xi[i0]
                a1r, a1i = xr[i0 + sm], xi[i0 + sm]
                a2r, a2i = xr[i0 + 2 * sm], xi[i0 + 2 * sm]
                t1r, t1i = a1r + a2r, a1i + a2i
                t2r, t2i = a0r - 0.5 * t1r, a0i - 0.5 * t1i
                dr, di = s3 * (a1r - a2r), s3 * (a1i - a2i)
                o = q + s * 3 * j
                yr[o] = a0r + t1r
                yi[o] = a0i + t1i
                tr, ti = t2r + di, t2i - dr  # t2 - i d
                yr[o + s] = tr * w1r - ti * w1i
                yi[o + s] = tr * w1i + ti * w1r
                tr, ti = t2r - di, t2i + dr  # t2 + i d
                yr[o + 2 * s] = tr * w2r - ti * w2i
                yi[o + 2 * s] = tr * w2i + ti * w2r
    elif p == 5:
        c1, c2 = np.cos(_TWO_PI / 5.0), np.cos(2.0 * _TWO_PI / 5.0)
        s1, s2 = np.sin(_TWO_PI / 5.0), np.sin(2.0 * _TWO_PI / 5.0)
        for j in range(m):
            w1r, w1i = twr[s * j], twi[s * j]
            w2r, w2i = twr[2 * s * j], twi[2 * s * j]
            w3r, w3i = twr[3 * s * j], twi[3 * s * j]
            w4r, w4i = twr[4 * s * j], twi[4 * s * j]
            for q in range(s):
                i0 = q + s * j
                sm = s * m
                a0r, a0i = xr[i0], xi[i0]
                a1r, a1i = xr[i0 + sm], xi[i0 + sm]
                a2r, a2i = xr[i0 + 2 * sm], xi[i0 + 2 * sm]
                a3r, a3i = xr[i0 + 3 * sm], xi[i0 + 3 * sm]
                a4r, a4i = xr[i0 + 4 * sm], xi[i0 + 4 * sm]
                b1r, b1i = a1r + a4r, a1i + a4i
                b2r, b2i = a2r + a3r, a2i + a3i
                d1r, d1i = a1r - a4r, a1i - a4i
                d2r, d2i = a2r - a3r, a2i - a3i
                o = q + s * 5 * j
                yr[o] = a0r + b1r + b2r
                yi[o] = a0i + b1i + b2i
                # Y1, Y4 = e1 -/+ i f1; Y2, Y3 = e2 -/+ i f2
                e1r, e1i = a0r + c1 * b1r + c2 * b2r, a0i + c1 * b1i + c2 * b2i
                f1r, f1i = s1 * d1r + s2 * d2r, s1 * d1i + s2 * d2i
                e2r, e2i = a0r + c2 * b1r + c1 * b2r, a0i + c2 * b1i + c1 * b2i
                f2r, f2i = s2 * d1r - s1 * d2r, s2 * d1i - s1 * d2i
                tr, ti = e1r + f1i, e1i - f1r
                yr[o + s] = tr * w1r - ti * w1i
                yi[o + s] = tr * w1i + ti * w1r
                tr, ti = e2r + f2i, e2i - f2r
                yr[o + 2 * s] = tr * w2r - ti * w2i
                yi[o + 2 * s] = tr * w2i + ti * w2r
                tr, ti = e2r - f2i, e2i + f2r
                yr[o + 3 * s] = tr * w3r - ti * w3i
                yi[o + 3 * s] = tr * w3i + ti * w3r
                tr, ti = e1r - f1i, e1i + f1r
                yr[o + 4 * s] = tr * w4r - ti * w4i
                yi[o + 4 * s] = tr * w4i + ti * w4r
    else:  # any other prime: a direct DFT of the factor
        n = p * m * s
        step = n // p  # w_p^{r t} = w_n^{step r t}
        for j in range(m):
            for q in range(s):
                i0 = q + s * j
                o = q + s * p * j
                for t in range(p):
                    accr = 0.0
                    acci = 0.0
                    e = 0
                    for r in range(p):
                        ar, ai = xr[i0 + r * s * m], xi[i0 + r * s * m]
                        cr, ci = twr[e], twi[e]
                        accr += ar * cr - ai * ci
                        acci += ar * ci + ai * cr
                        e += step * t
                        if e >= n:
                            e -= n
                    wr, wi = twr[s * j * t], twi[s * j * t]
                    yr[o + s * t] = accr * wr - acci * wi
                    yi[o + s * t] = accr * wi + acci * wr


@njit(cache=True)
def _stockham(xr, xi, w, length):
    """The mixed-radix transform of length ``length`` (the plan's N) in place."""
    tw = HEADER
    sc = HEADER + 2 * length
    twr = w[tw : tw + length]
    twi = w[tw + length : tw + 2 * length]
    yr = w[sc : sc + length]
    yi = w[sc + length : sc + 2 * length]
    nf = np.int64(w[_H_NF])
    s = 1
    m = length
    swapped = False
    for f in range(nf):
        p = np.int64(w[_H_F + f])
        m //= p
        if swapped:
            _pass(p, m, s, yr, yi, xr, xi, twr, twi)
        else:
            _pass(p, m, s, xr, xi, yr, yi, twr, twi)
        swapped = not swapped
        s *= p
    if swapped:
        for i in range(length):
            xr[i] = yr[i]
            xi[i] = yi[i]


@njit(cache=True)
def forward(xr, xi, w):
    """X_t = sum_k x_k e^{-2 pi i k t / n} in place (``xr``, ``xi``: n each; ``w`` planned
    by :func:`plan` for n)."""
    n = np.int64(w[_H_N])
    length = np.int64(w[_H_LEN])
    if w[_H_BLUE] == 0.0:
        _stockham(xr, xi, w, length)
        return
    c0 = HEADER + 4 * length
    h0 = c0 + 2 * n
    a0 = h0 + 2 * length
    cr = w[c0 : c0 + n]
    ci = w[c0 + n : c0 + 2 * n]
    hr = w[h0 : h0 + length]
    hi = w[h0 + length : h0 + 2 * length]
    ar = w[a0 : a0 + length]
    ai = w[a0 + length : a0 + 2 * length]
    for k in range(n):
        ar[k] = xr[k] * cr[k] - xi[k] * ci[k]
        ai[k] = xr[k] * ci[k] + xi[k] * cr[k]
    for k in range(n, length):
        ar[k] = 0.0
        ai[k] = 0.0
    _stockham(ar, ai, w, length)
    # the product, conjugated: its forward transform is the inverse one conjugated
    for k in range(length):
        pr = ar[k] * hr[k] - ai[k] * hi[k]
        pi = ar[k] * hi[k] + ai[k] * hr[k]
        ar[k] = pr
        ai[k] = -pi
    _stockham(ar, ai, w, length)
    for t in range(n):
        vr = ar[t] / length
        vi = -ai[t] / length
        xr[t] = vr * cr[t] - vi * ci[t]
        xi[t] = vr * ci[t] + vi * cr[t]


@njit(cache=True)
def synthesis_size(n):
    """Slots (float64) of the work array of :func:`synthesise` on n (even) samples."""
    h = n // 2
    return work_size(h) + 4 * h


@njit(cache=True)
def synthesis_plan(n, w):
    """Prepare ``w`` (:func:`synthesis_size` slots) for series of n (even, >= 2) samples:
    the plan of the transforms of n / 2, then e^{-2 pi i k / n} for k < n / 2."""
    h = n // 2
    plan(h, w)
    _twiddles_n(n, w, work_size(h))


@njit(cache=True)
def _twiddles_n(n, w, offset):
    h = n // 2
    for k in range(h):
        a = -_TWO_PI * k / n
        w[offset + k] = np.cos(a)
        w[offset + h + k] = np.sin(a)


@njit(cache=True)
def synthesise(c_re, c_im, out, col, stride, single, w):
    """One real series into column ``col`` of ``out``, a flat (n, ``stride``) array (n
    even, the plan's):
    out_t = Re sum_{k=1}^{K} c_k e^{-2 pi i k t / n}, c_k = c_re[k - 1] + i c_im[k - 1]
    (K = c_re.size < n / 2); ``w`` prepared by :func:`synthesis_plan`. ``single``: each
    value rounded to single precision (stored as a double).

    The sum is the transform of the Hermitian sequence D (D_k = c_k / 2, D_{n-k} =
    conj(c_k) / 2), real; its even and odd samples are the real and imaginary parts of
    one transform of length n / 2 of Y_k = E_k + i O_k, E_k = D_k + D_{k + n/2},
    O_k = (D_k - D_{k + n/2}) e^{-2 pi i k / n}. Each series is its own transform: its
    numbers do not depend on what else is synthesised.
    """
    h = np.int64(w[_H_N])
    t0 = work_size(h)
    twr = w[t0 : t0 + h]
    twi = w[t0 + h : t0 + 2 * h]
    yr = w[t0 + 2 * h : t0 + 3 * h]
    yi = w[t0 + 3 * h : t0 + 4 * h]
    for k in range(h):
        yr[k] = 0.0
        yi[k] = 0.0
    nk = c_re.shape[0]
    # D_k = c_k / 2 (k = 1..K) and D_{n-k} = conj(c_k) / 2 (n - k > n / 2): E and O
    for k in range(1, nk + 1):
        dr, di = 0.5 * c_re[k - 1], 0.5 * c_im[k - 1]
        # D_k: E_k += D_k, O_k += D_k w^k
        wr, wi = twr[k], twi[k]
        yr[k] += dr
        yi[k] += di
        orr, oi = dr * wr - di * wi, dr * wi + di * wr
        yr[k] -= oi  # + i O
        yi[k] += orr
        # D_{n-k} at j = n / 2 - k (< n / 2): E_j += D, O_j -= D w^j
        j = h - k
        er, ei = dr, -di
        wr, wi = twr[j], twi[j]
        yr[j] += er
        yi[j] += ei
        orr, oi = er * wr - ei * wi, er * wi + ei * wr
        yr[j] += oi  # - i O
        yi[j] -= orr
    forward(yr, yi, w)
    for u in range(h):
        a, b = yr[u], yi[u]
        if single:
            a = np.float64(np.float32(a))
            b = np.float64(np.float32(b))
        out[2 * u * stride + col] = a
        out[(2 * u + 1) * stride + col] = b


def _numpy_synthesis_plan(n, w):
    """:func:`synthesis_plan` without numba: the length only."""
    w[_H_N] = n // 2


def _numpy_synthesise(c_re, c_im, out, col, stride, single, w):
    """:func:`synthesise` without numba: numpy's inverse real FFT (module docstring)."""
    h = int(w[_H_N])
    n = 2 * h
    nk = len(c_re)
    spec = np.zeros(h + 1, dtype=complex)
    spec[1 : nk + 1] = (np.asarray(c_re) - 1j * np.asarray(c_im)) * (n / 2.0)
    x = np.fft.irfft(spec, n=n)
    if single:
        x = x.astype(np.float32).astype(np.float64)
    out[col::stride] = x


# interpreted kernels: the synthesis by numpy (module docstring)
synthesis_plan = synthesis_plan if HAVE_NUMBA else _numpy_synthesis_plan
synthesise = synthesise if HAVE_NUMBA else _numpy_synthesise


__all__ = [
    "MAX_DIRECT",
    "forward",
    "plan",
    "synthesis_plan",
    "synthesis_size",
    "synthesise",
    "work_size",
]
