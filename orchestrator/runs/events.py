"""Events of a run: what happened that a user must know, recorded in ``summary.json``.

An event is ``{"time_s", "kind", "value", "unit", ...}``: when it began (the first
recorded sample of it), what it is, the value then and its unit, plus what the kind
adds. Kinds:

``tether_overload``
    The tether force went above the tether's breaking load (``kite.tether_breaking_load_n``;
    with ``kite.overload_action: stop`` the run then fails at that sample). One event
    per episode above the load: ``time_s`` its first sample, ``value`` the force then
    [N], ``limit`` the breaking load [N], ``peak`` the largest force of the episode [N]
    and ``end_time_s`` its last sample above the load.

Status rule: a run that completes with at least one event has ``"status":
"ok_with_events"`` instead of ``"ok"`` (its metrics are computed as usual, but a real
tether would have broken); a failed or interrupted run keeps its status and lists the
events before the end. At most :data:`MAX_EVENTS` events are listed; ``events_dropped``
counts the rest.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

#: Most events listed in a summary (a run that oscillates about a limit would list
#: thousands).
MAX_EVENTS = 100


class EventRecorder:
    """Detects events in the recorded blocks of a run (``add`` each block, in order).

    ``columns``: the columns of the blocks; ``breaking_load_n``: the tether's breaking
    load [N] (None: no overload events).
    """

    def __init__(self, columns: Sequence[str], breaking_load_n: float | None) -> None:
        cols = list(columns)
        self._i_t = 0
        self._i_force = cols.index("tether_force_N") if "tether_force_N" in cols else None
        self._limit = breaking_load_n
        self._above = False
        self.events: list[dict[str, Any]] = []
        self.dropped = 0

    def add(self, block: np.ndarray) -> None:
        """Look for events in the next block of records (rows of ``columns``)."""
        if self._i_force is None or self._limit is None or not len(block):
            return
        if block.ndim != 2 or block.shape[1] <= self._i_force:
            return
        t, f = block[:, self._i_t], block[:, self._i_force]
        above = f > self._limit
        if not above.any() and not self._above:
            return
        prev = np.concatenate(([self._above], above[:-1]))
        starts = np.flatnonzero(above & ~prev)
        # the episode open at the block's start continues until its first sample below
        if self._above and self.events and not self.dropped:
            self._extend(self.events[-1], t, f, above, 0)
        for i in starts:
            if len(self.events) >= MAX_EVENTS:
                self.dropped += 1
                continue
            event = {
                "time_s": float(t[i]),
                "kind": "tether_overload",
                "value": float(f[i]),
                "unit": "N",
                "limit": float(self._limit),
                "peak": float(f[i]),
                "end_time_s": float(t[i]),
            }
            self.events.append(event)
            self._extend(event, t, f, above, int(i))
        self._above = bool(above[-1])

    @staticmethod
    def _extend(
        event: dict[str, Any], t: np.ndarray, f: np.ndarray, above: np.ndarray, i: int
    ) -> None:
        below = np.flatnonzero(~above[i:])
        j = i + (int(below[0]) if below.size else len(above[i:]))  # end of the episode
        if j > i:
            event["peak"] = max(event["peak"], float(f[i:j].max()))
            event["end_time_s"] = float(t[j - 1])


_RECORDERS: list[list[EventRecorder]] = []  # the lists of the open collecting blocks


@contextlib.contextmanager
def collecting() -> Iterator[list[EventRecorder]]:
    """Within the block, :func:`recorder` registers its recorders in the list yielded
    (:func:`orchestrator.runs.registry.run_scenario` writes their events to the summary,
    also for a run that fails)."""
    held: list[EventRecorder] = []
    _RECORDERS.append(held)
    try:
        yield held
    finally:
        _RECORDERS.pop()


def recorder(columns: Sequence[str], scenario: Any) -> EventRecorder:
    """An :class:`EventRecorder` of a run of ``scenario`` recording ``columns`` (the
    tether's breaking load from ``scenario.kite``), registered with :func:`collecting`."""
    from orchestrator.units.kite import SPEC as KITE

    kite = None if KITE.section is None else getattr(scenario, KITE.section, None)
    rec = EventRecorder(columns, None if kite is None else float(kite.tether_breaking_load_n))
    if _RECORDERS:
        _RECORDERS[-1].append(rec)
    return rec


def summary_events(recorders: Sequence[EventRecorder]) -> dict[str, Any]:
    """The ``events`` (time order) and ``events_dropped`` of a run's recorders."""
    events = sorted((e for r in recorders for e in r.events), key=lambda e: e["time_s"])
    out: dict[str, Any] = {"events": events}
    dropped = sum(r.dropped for r in recorders)
    if dropped:
        out["events_dropped"] = dropped
    return out


__all__ = ["MAX_EVENTS", "EventRecorder", "collecting", "recorder", "summary_events"]
