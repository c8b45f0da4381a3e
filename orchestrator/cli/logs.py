"""Logging of the ``awe-cosim`` command: stderr, ``--quiet``, ``--log-file``, each
warning once.

The messages of the libraries (``logging``, and Python's ``warnings`` routed into it) go
to stderr as ``LEVEL: message`` (INFO and up; ``-v`` DEBUG, ``--quiet`` WARNING and up)
and, with ``--log-file PATH``, with their time and logger to that file too (INFO and up,
appended), with the command line, the command's result (:func:`result`) and its exit
code. Each warning or error text is shown once per command (:class:`OnceFilter`): a
warning that a runner logs and that its summary records again (a validity warning) is
not printed a second time.

The handlers live here, in one module, so that the command run as ``python -m
orchestrator.cli.main`` and its sub-command modules share them.
"""

from __future__ import annotations

import logging
import sys

from orchestrator.errors import UserError

#: Format of the messages on stderr, and in the ``--log-file``.
CONSOLE_FORMAT = "%(levelname)s: %(message)s"
FILE_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
#: Warning texts a :class:`OnceFilter` remembers (it forgets the oldest beyond).
MAX_REMEMBERED = 10_000


class OnceFilter(logging.Filter):
    """Lets each warning or error text through once (messages below WARNING always).

    A text is the same as an earlier one when equal to it or when one is the other with
    a ``"prefix: "`` in front (``"wave_a: the sea state repeats"`` and ``"the sea state
    repeats"``): a runner names its run in what it logs, the summary's record of the same
    warning does not.
    """

    def __init__(self) -> None:
        super().__init__()
        self._seen: dict[str, None] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING:
            return True
        text = record.getMessage()
        for seen in self._seen:
            if text == seen or seen.endswith(": " + text) or text.endswith(": " + seen):
                return False
        self._seen[text] = None
        if len(self._seen) > MAX_REMEMBERED:
            del self._seen[next(iter(self._seen))]
        return True


_HANDLERS: list[logging.Handler] = []  # the handlers configure_logging installed
_CAPTURING: list[bool] = []  # whether it routed Python's warnings into logging


def configure_logging(
    *, verbose: int = 0, quiet: bool = False, log_file: str | None = None
) -> list[logging.Handler]:
    """Install the command's log handlers on the root logger (module docstring);
    replaces those of an earlier call (:func:`reset_logging`). Returns them.

    Where the root logger has handlers of its own already (the command called from a
    program that configured logging, or from pytest, which captures the records), those
    show the messages: no stderr handler is added and Python's warnings are left as they
    are (as :func:`logging.basicConfig` would); the ``--log-file`` is written anyway.

    Raises
    ------
    UserError
        If ``log_file`` cannot be opened for appending.
    """
    reset_logging()
    root = logging.getLogger()
    handlers: list[logging.Handler] = []
    embedded = bool(root.handlers)
    if not embedded:
        level = logging.WARNING if quiet else (logging.DEBUG if verbose else logging.INFO)
        console = logging.StreamHandler(sys.stderr)
        console.setLevel(level)
        console.setFormatter(logging.Formatter(CONSOLE_FORMAT))
        console.addFilter(OnceFilter())
        handlers.append(console)
    if log_file is not None:
        if str(log_file).strip() == "":
            raise UserError("--log-file: empty path (expected the name of a file)")
        try:
            to_file = logging.FileHandler(log_file, mode="a", encoding="utf-8")
        except OSError as exc:
            raise UserError(
                f"{log_file}: cannot open the log file ({exc.strerror or exc})"
            ) from None
        to_file.setLevel(logging.DEBUG if verbose else logging.INFO)
        to_file.setFormatter(logging.Formatter(FILE_FORMAT))
        to_file.addFilter(OnceFilter())
        handlers.append(to_file)
    for h in handlers:
        root.addHandler(h)
    level = logging.DEBUG if verbose else logging.INFO
    if not embedded or (log_file is not None and root.getEffectiveLevel() > level):
        root.setLevel(level)
    for noisy in ("numba", "matplotlib", "PIL"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    if not embedded:
        logging.captureWarnings(True)  # Python's warnings: through the same handlers, once
        _CAPTURING.append(True)
    _HANDLERS.extend(handlers)
    return handlers


def reset_logging() -> None:
    """Remove and close the handlers of :func:`configure_logging`."""
    root = logging.getLogger()
    while _HANDLERS:
        h = _HANDLERS.pop()
        root.removeHandler(h)
        h.close()
    if _CAPTURING:
        _CAPTURING.clear()
        logging.captureWarnings(False)


def to_log_file(level: int, text: str) -> None:
    """Record ``text`` in the ``--log-file`` only (what the command prints itself)."""
    for h in _HANDLERS:
        if isinstance(h, logging.FileHandler):
            record = logging.LogRecord("awe-cosim", level, __file__, 0, "%s", (text,), None)
            h.handle(record)


def result(text: str) -> None:
    """Print a command's one-line result on stdout (kept with ``--quiet``) and record it
    in the ``--log-file``."""
    print(text)
    to_log_file(logging.INFO, text)
