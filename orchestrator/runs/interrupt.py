"""SIGINT and SIGTERM end a run with its partial results (status ``interrupted``).

Inside :func:`interruptible` the two signals only *request* a stop: the handler records
the signal and returns, so it never raises inside a unit's code (an FMU's Python slave
would turn that exception into ``fmi2Fatal`` and the run would be blamed on the unit).
The runners call :func:`check` between chunks of work (the onshore runner between its
compiled batches, the platform runner every few hundred steps, the master through its
progress callback); it raises :class:`~orchestrator.errors.RunInterrupted` with the
time reached, and the runner writes what it computed, as for any failure. A second
signal while a stop is pending raises :class:`KeyboardInterrupt` at once (an impatient
user is not kept waiting).
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
from collections.abc import Iterator
from typing import Any

from orchestrator.errors import RunInterrupted

log = logging.getLogger(__name__)

#: The signals that request a stop.
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_state: dict[str, Any] = {"signum": None, "depth": 0}


def requested() -> int | None:
    """The number of the signal that requested a stop, or None."""
    return _state["signum"]


def signal_name(signum: int) -> str:
    """``SIGINT`` for 2, and so on."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def request(signum: int = signal.SIGTERM) -> None:
    """Request a stop as the signal ``signum`` would (e.g. from a watchdog thread)."""
    _state["signum"] = signum


def _handler(signum: int, frame: Any) -> None:
    if _state["signum"] is not None:
        raise KeyboardInterrupt
    _state["signum"] = signum
    log.warning(
        "%s received: stopping at the next check and writing the partial results "
        "(send it again to stop at once)",
        signal_name(signum),
    )


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM request a stop instead of raising.

    Nested blocks share the outermost one's handlers; the outermost one clears a stop
    requested before it and restores the previous handlers at its end. Outside the main
    thread (where Python cannot install handlers) the block does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _state["depth"]:
        _state["depth"] += 1
        try:
            yield
        finally:
            _state["depth"] -= 1
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    _state["signum"] = None
    _state["depth"] = 1
    for s in SIGNALS:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        _state["depth"] = 0
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


def requesting_process() -> None:
    """For the rest of this process's life, SIGINT and SIGTERM only request a stop.

    For a worker process of a study: a signal to the whole process group (Ctrl-C in a
    terminal) and the stop its parent forwards are one request, not the "second signal"
    that would raise :class:`KeyboardInterrupt` in the middle of a case. Later
    :func:`interruptible` blocks nest inside this one: they keep its handlers and do not
    clear a stop requested before them (the worker was told to stop before its case
    began). Call it from the main thread.
    """

    def _request(signum: int, frame: Any) -> None:
        if _state["signum"] is None:  # the first one names the stop
            log.debug("%s received: stopping at the next check", signal_name(signum))
            request(signum)

    for s in SIGNALS:
        signal.signal(s, _request)
    _state["depth"] = max(_state["depth"], 1)  # an outermost block that never ends


@contextlib.contextmanager
def forwarding(pool: Any, poll_s: float = 0.2) -> Iterator[None]:
    """While the block runs, a stop requested in this process is sent on as SIGTERM to
    the live worker processes of ``pool`` (a ``concurrent.futures.ProcessPoolExecutor``
    whose workers called :func:`requesting_process`), once: their running cases end
    with their partial results and the work items still queued stop at their first
    check."""
    import os

    done = threading.Event()

    def watch() -> None:
        while not done.wait(poll_s):
            if _state["signum"] is not None:
                for proc in list((getattr(pool, "_processes", None) or {}).values()):
                    with contextlib.suppress(OSError, ValueError):
                        if proc.is_alive():
                            os.kill(proc.pid, signal.SIGTERM)
                return

    thread = threading.Thread(target=watch, name="stop-forwarder", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def check(time_s: float, partial: object = None) -> None:
    """Raise :class:`~orchestrator.errors.RunInterrupted` if a stop was requested."""
    signum = _state["signum"]
    if signum is not None:
        raise RunInterrupted(signal_name(signum), time_s=time_s, partial=partial)


__all__ = [
    "check",
    "forwarding",
    "interruptible",
    "request",
    "requested",
    "requesting_process",
    "signal_name",
]
