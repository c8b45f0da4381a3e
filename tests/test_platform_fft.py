"""The numba transforms of the wave synthesis (platform_unit.fft) against numpy's FFT."""

from __future__ import annotations

import numpy as np
import pytest

from platform_unit import fft

#: Relative to the largest value: both implementations err by a few units in the last
#: place times the log of the length (about 1e-15 seen); 1e-12 leaves room for either and
#: catches any wrong twiddle, factor or bin (an error of the order of the values).
RTOL = 1e-12

#: Lengths with every kind of factor: powers of 2 and 4, the written-out radices 3 and 5,
#: other small primes (a direct DFT of the factor: 7, 11, 13, 61), primes beyond
#: fft.MAX_DIRECT (Bluestein: 67, 1009, 100003) and the default record's 720000
#: = 2^7 3^2 5^4 (7200 s at 0.01 s).
LENGTHS = [1, 2, 3, 4, 5, 8, 12, 30, 49, 2 * 7 * 11 * 13, 122, 134, 2018, 4096, 200006]


def _error(got: np.ndarray, want: np.ndarray) -> float:
    return float(np.abs(got - want).max() / max(np.abs(want).max(), 1e-300))


@pytest.mark.parametrize("n", LENGTHS)
def test_forward_transform_equals_numpy_fft(n):
    rng = np.random.default_rng(n)
    x = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    w = np.empty(fft.work_size(n))
    fft.plan(n, w)
    re, im = x.real.copy(), x.imag.copy()
    fft.forward(re, im, w)
    assert _error(re + 1j * im, np.fft.fft(x)) <= RTOL
    assert (w[2] == 1.0) == any(n % p == 0 for p in (67, 1009, 100003))  # Bluestein


def _irfft_reference(c: np.ndarray, n: int) -> np.ndarray:
    spec = np.zeros(n // 2 + 1, dtype=complex)
    spec[1 : c.size + 1] = np.conj(c) * (n / 2.0)
    return np.fft.irfft(spec, n=n)


@pytest.mark.parametrize("n", [4, 6, 10, 2 * 3 * 5 * 7, 2 * 1009, 2 * 2 * 100003, 720000])
def test_synthesis_equals_numpy_irfft(n):
    """Re sum_k c_k e^{-2 pi i k t / n} by one transform of n / 2 against numpy's irfft,
    K up to just below n / 2 (the highest component a record has)."""
    rng = np.random.default_rng(n)
    nk = max(1, int(0.999 * n / 2) - 1)
    c = rng.standard_normal(nk) + 1j * rng.standard_normal(nk)
    w = np.empty(fft.synthesis_size(n))
    fft.synthesis_plan(n, w)
    out = np.full((n, 3), 7.0)
    fft.synthesise(c.real.copy(), c.imag.copy(), out.reshape(-1), 1, 3, False, w)
    assert _error(out[:, 1], _irfft_reference(c, n)) <= RTOL
    assert np.all(out[:, [0, 2]] == 7.0)  # only its column written
    single = np.empty(n)
    fft.synthesise(c.real.copy(), c.imag.copy(), single, 0, 1, True, w)
    assert np.array_equal(single, out[:, 1].astype(np.float32).astype(float))


def test_synthesis_of_one_component_is_the_cosine():
    """A single component c_k = 1 at bin k: cos(2 pi k t / n) (a wrong sign of the exponent
    or a shifted bin changes it)."""
    n, k = 360, 7
    c_re, c_im = np.zeros(k), np.zeros(k)
    c_re[k - 1] = 1.0
    c_im[k - 1] = 0.0
    w = np.empty(fft.synthesis_size(n))
    fft.synthesis_plan(n, w)
    out = np.empty(n)
    fft.synthesise(c_re, c_im, out, 0, 1, False, w)
    t = np.arange(n)
    assert np.abs(out - np.cos(2 * np.pi * k * t / n)).max() < 1e-14
    c_re[k - 1], c_im[k - 1] = 0.0, 1.0  # Re(i e^{-i a}) = sin(a)
    fft.synthesise(c_re, c_im, out, 0, 1, False, w)
    assert np.abs(out - np.sin(2 * np.pi * k * t / n)).max() < 1e-14
