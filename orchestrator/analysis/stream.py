"""What the analysis keeps of a run whose time series is streamed block by block.

A long run is recorded in blocks (:class:`orchestrator.master.execution.Recorder` with a
sink, the onshore runner's chunks) that go to the file
(:class:`orchestrator.analysis.results.TimeSeriesWriter`) and to a :class:`RunDigest`,
which keeps only what the metrics and the plots need, independent of the run's length:

* the *head*: every sample from the start of the run until the steady window of the
  metrics (:func:`orchestrator.analysis.metrics.steady_window`: ``figure_eights``
  figure-eights after the transient) is complete, so that the metrics computed from
  the head are those of the whole record, value for value (up to the end of the block
  in which it completes, blocks of ``head_block_rows``; kept in memory, or read back
  from the time-series file after the run by a ``head_reader``);
* the last sample;
* what :func:`orchestrator.analysis.metrics.is_up_loop` needs of the samples after the
  head (the azimuth sign changes and whether the kite descended at each);
* a min/max envelope of chosen columns over ``bins`` equal time intervals spanning the
  run, for plots of the whole run (:class:`Envelope`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from orchestrator.analysis.metrics import up_crossings

#: Time bins of an envelope: about two per pixel column of a 9-inch figure at 120 dpi.
ENVELOPE_BINS = 2000


class Envelope:
    """Minimum and maximum of signals per time bin, accumulated block by block.

    Parameters
    ----------
    t0_s, t1_s : float
        The time span divided into ``bins`` equal bins [s]; samples before it go to the
        first bin, and when a sample comes after it the span is doubled (pairs of bins
        merged) until it holds the sample.
    n_signals : int
        Signals per sample.
    bins : int
        Number of bins.
    """

    def __init__(self, t0_s: float, t1_s: float, n_signals: int, bins: int = ENVELOPE_BINS):
        self.t0, self.t1 = float(t0_s), float(max(t1_s, t0_s + 1e-9))
        self.bins = 2 * max(1, int(bins) // 2)
        self.lo = np.full((self.bins, n_signals), np.inf)
        self.hi = np.full((self.bins, n_signals), -np.inf)

    def add(self, t: np.ndarray, x: np.ndarray) -> None:
        """Add samples at times ``t`` (n,), increasing, of the signals ``x`` (n, n_signals)."""
        if not len(t):
            return
        while t[-1] > self.t1:
            half = self.bins // 2
            self.lo[:half] = np.minimum(self.lo[0::2], self.lo[1::2])
            self.hi[:half] = np.maximum(self.hi[0::2], self.hi[1::2])
            self.lo[half:], self.hi[half:] = np.inf, -np.inf
            self.t1 = self.t0 + 2.0 * (self.t1 - self.t0)
        scale = self.bins / (self.t1 - self.t0)
        idx = np.clip(((t - self.t0) * scale).astype(np.int64), 0, self.bins - 1)
        starts = np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])
        b = idx[starts]
        self.lo[b] = np.minimum(self.lo[b], np.minimum.reduceat(x, starts, axis=0))
        self.hi[b] = np.maximum(self.hi[b], np.maximum.reduceat(x, starts, axis=0))

    def series(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t, x)``: for every bin with samples, its centre time twice and the signals'
        minimum then maximum (a line through them draws the signals' extent per bin)."""
        filled = np.isfinite(self.lo[:, 0])
        width = (self.t1 - self.t0) / self.bins
        tc = self.t0 + (np.flatnonzero(filled) + 0.5) * width
        x = np.empty((2 * len(tc), self.lo.shape[1]))
        x[0::2], x[1::2] = self.lo[filled], self.hi[filled]
        return np.repeat(tc, 2), x


def envelope(
    t: np.ndarray, x: np.ndarray, bins: int = ENVELOPE_BINS
) -> tuple[np.ndarray, np.ndarray]:
    """The min/max envelope (:meth:`Envelope.series`) of a signal held in memory; the
    signal itself when it has no more than ``2 bins`` samples."""
    if len(t) <= 2 * bins:
        return t, x
    env = Envelope(float(t[0]), float(t[-1]), 1, bins)
    env.add(t, np.asarray(x, dtype=float).reshape(-1, 1))
    te, xe = env.series()
    return te, xe[:, 0]


class RunDigest:
    """The head, the last sample, the tail's azimuth sign changes and envelopes of a run
    streamed in blocks (module docstring).

    Parameters
    ----------
    columns : sequence of str
        The columns of the blocks, time first; ``phi_rad`` is needed for the steady window,
        ``theta_dot_rad_s`` for the up-loop check of the tail.
    transient_s : float
        The transient excluded from the metrics [s].
    figure_eights : int
        Figure-eights of the steady window.
    duration_s : float
        The run's length, the span of the envelopes [s] (from the first sample's time).
    envelope_columns : sequence of str
        Columns with a min/max envelope.
    bins : int
        Bins of the envelopes.
    head_block_rows : int, optional
        The head ends with the block of this many rows (from the first sample) in which
        the steady window completes, whatever the size of the blocks given to
        :meth:`add` (which must divide it); default: with the block given to :meth:`add`.
    head_reader : callable, optional
        ``head_reader(rows)`` returns the first ``rows`` samples of the run (e.g. from
        its time-series file once it is closed): the head is then not kept in memory
        during the run but read when first asked for.
    """

    def __init__(
        self,
        columns: Sequence[str],
        *,
        transient_s: float,
        figure_eights: int,
        duration_s: float,
        envelope_columns: Sequence[str] = (),
        bins: int = ENVELOPE_BINS,
        head_block_rows: int | None = None,
        head_reader: Callable[[int], np.ndarray] | None = None,
    ):
        self.columns = list(columns)
        self.transient_s = float(transient_s)
        self.figure_eights = int(figure_eights)
        self.duration_s = float(duration_s)
        self._i_phi = self.columns.index("phi_rad")
        self._i_thdot = self.columns.index("theta_dot_rad_s")
        self.envelope_columns = [c for c in envelope_columns if c in self.columns]
        self._i_env = [self.columns.index(c) for c in self.envelope_columns]
        self.bins = bins
        self._env: Envelope | None = None
        self._head: list[np.ndarray] = []
        self._head_block = None if head_block_rows is None else max(1, int(head_block_rows))
        self._reader = head_reader
        self._crossings = 0
        #: rows of the head once the steady window is complete (None before)
        self.head_end: int | None = None
        self.last: np.ndarray | None = None
        #: azimuth sign changes after the head, and whether theta_dot < 0 at every one
        self.tail_sign_changes = 0
        self.tail_descending = True
        self.rows = 0

    def add(self, block: np.ndarray) -> None:
        """Take one block of samples (rows in column order)."""
        block = np.asarray(block, dtype=float)
        if not len(block):
            return
        t = block[:, 0]
        if self._env is None:
            t0 = float(t[0])
            self._env = Envelope(t0, t0 + self.duration_s, len(self._i_env), self.bins)
        if self._i_env:
            self._env.add(t, block[:, self._i_env])
        prev = self.last
        start = self.rows  # rows before this block
        if self.head_end is None or start < self.head_end:
            if self._reader is None:
                self._head.append(block.copy())
            if self.head_end is None:
                te, phi = t, block[:, self._i_phi]
                if prev is not None:  # (the time and the azimuth only, not the whole block)
                    te, phi = np.r_[prev[0], te], np.r_[prev[self._i_phi], phi]
                tc = up_crossings(te, phi, self.transient_s)
                self._crossings += len(tc)
                if self._crossings >= self.figure_eights + 1:
                    b = self._head_block
                    self.head_end = start + len(block) if b is None else (start // b + 1) * b
        else:
            # the sign changes of metrics.is_up_loop, pairs continuing from the last sample
            phi = np.r_[prev[self._i_phi], block[:, self._i_phi]]
            thd = np.r_[prev[self._i_thdot], block[:, self._i_thdot]]
            i = np.flatnonzero(np.sign(phi[:-1]) != np.sign(phi[1:]))
            self.tail_sign_changes += len(i)
            self.tail_descending = self.tail_descending and bool(np.all(thd[i] < 0.0))
        self.last = block[-1].copy()
        self.rows += len(block)

    @property
    def head(self) -> np.ndarray:
        """The samples from the start until the steady window is complete (or all)."""
        if self._reader is not None and not self._head:
            rows = self.rows if self.head_end is None else min(self.head_end, self.rows)
            self._head = [np.asarray(self._reader(rows), dtype=float)]
        if len(self._head) != 1:
            self._head = (
                [np.vstack(self._head)] if self._head else [np.empty((0, len(self.columns)))]
            )
        return self._head[0]

    def envelope(self, column: str) -> tuple[np.ndarray, np.ndarray]:
        """The min/max envelope (:meth:`Envelope.series`) of ``column`` over the run."""
        assert self._env is not None
        t, x = self._env.series()
        return t, x[:, self.envelope_columns.index(column)]


class ColumnStatistics:
    """Mean, standard deviation, minimum and maximum of columns, accumulated by blocks.

    The blocks' moments are merged pairwise (Chan, Golub and LeVeque), so that the
    result does not depend on the run's length for its accuracy; a run of one block
    gets numpy's ``mean``, ``std``, ``min`` and ``max`` of it.
    """

    def __init__(self) -> None:
        self.n = 0
        self.mean: np.ndarray | None = None
        self.std: np.ndarray | None = None
        self._m2: np.ndarray | None = None
        self.min: np.ndarray | None = None
        self.max: np.ndarray | None = None

    def add(self, x: np.ndarray) -> None:
        """Add samples ``x`` (n, columns)."""
        nb = len(x)
        if not nb:
            return
        # column by column: numpy's pairwise sums of each column, as for a single array
        cols = [x[:, j] for j in range(x.shape[1])]
        mean_b = np.array([c.mean() for c in cols])
        std_b = np.array([c.std() for c in cols])
        lo, hi = np.array([c.min() for c in cols]), np.array([c.max() for c in cols])
        if self.n == 0:
            self.n, self.mean, self.std, self.min, self.max = nb, mean_b, std_b, lo, hi
            self._m2 = std_b**2 * nb
            return
        n = self.n + nb
        delta = mean_b - self.mean
        self.mean = self.mean + delta * (nb / n)
        self._m2 = self._m2 + std_b**2 * nb + delta**2 * (self.n * nb / n)
        self.std = np.sqrt(self._m2 / n)
        self.min, self.max = np.minimum(self.min, lo), np.maximum(self.max, hi)
        self.n = n
