"""Structured, user-facing exceptions and the command line's exit codes.

Every error a user can cause (a bad scenario, a missing file, an unparsable override)
is a :class:`UserError`: the CLI prints its message on one line per problem and exits
with code 2 (:data:`EXIT_BAD_INPUT`), without a traceback. A run that started and
failed is a :class:`RunFailed` (exit code 3, :data:`EXIT_RUN_FAILED`), a command ended by
a signal an :class:`Interrupted` (128 + the signal: 130 for SIGINT/Ctrl-C, 143 for
SIGTERM). Errors of the program itself keep their traceback.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

#: Exit codes of ``awe-cosim``: bad input; a run (or a case of a sweep or study) that
#: failed; interrupted by SIGINT (128 + the signal number).
EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_INTERRUPTED = 2, 3, 130


class UserError(Exception):
    """An error caused by user input; the CLI exits with code 2 and no traceback."""

    exit_code = EXIT_BAD_INPUT


class UnitPluginError(UserError):
    """A unit plug-in (an entry point of ``offshore_awe_cosim.units``) that cannot be used:
    the message names the entry point and what is wrong with it."""


class RunFolderError(UserError):
    """A file of a saved run folder that cannot be read as this project writes it:
    missing, truncated, not of its format, or of the wrong shape or types.

    The message is one line: the file, then what is wrong with it (and, for a field of a
    JSON file, its dotted path). ``path`` is the file (or folder).
    """

    def __init__(self, path: object, message: str):
        self.path = path
        text = " ".join(str(message).split())  # one line, whatever the cause's text
        super().__init__(_clip(f"{path}: {text}", 400))


class NoTimeSeries(RunFolderError, FileNotFoundError):
    """A run folder without a time-series file (also a :class:`FileNotFoundError`)."""

    def __init__(self, path: object, message: str):
        RunFolderError.__init__(self, path, message)


class RunFailed(UserError):
    """A run that started and stopped early (a unit failed); the CLI exits with code 3."""

    exit_code = EXIT_RUN_FAILED


@dataclass(frozen=True)
class Problem:
    """One problem found in a scenario: where (dotted YAML path), what, what was expected."""

    path: str
    message: str

    def __str__(self) -> str:
        if not self.path:
            return self.message
        # a key may hold a line-break or control character: shown escaped, one line
        path = "".join(c if c.isprintable() else ascii(c)[1:-1] for c in self.path)
        return f"{path}: {self.message}"


class ScenarioError(UserError):
    """A scenario file or override failed validation; carries every problem found.

    Parameters
    ----------
    source : str
        The scenario file (or ``--set``) the problems come from.
    problems : sequence of Problem
        All problems, each with its YAML path.
    """

    #: Problems listed in the message (the rest are counted), characters per line.
    MAX_LINES, MAX_LINE_CHARS = 25, 400

    def __init__(self, source: str, problems: Sequence[Problem]):
        self.source = source
        self.problems = tuple(problems)
        lines = [_clip(f"{source}: {p}", self.MAX_LINE_CHARS) for p in self.problems]
        if len(lines) > self.MAX_LINES:
            more = len(lines) - self.MAX_LINES
            lines = [*lines[: self.MAX_LINES], f"{source}: ... and {more} more problems"]
        super().__init__("\n".join(lines))


def _clip(text: str, n: int) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


class RunError(Exception):
    """A simulation stopped before its end; carries where (time) and why.

    The runner keeps what was computed so far; ``partial`` is whatever the caller
    can still write out.
    """

    def __init__(self, message: str, *, time_s: float, partial: object = None):
        self.time_s = time_s
        self.partial = partial
        super().__init__(f"run stopped at t = {time_s:.3f} s: {message}")


class RunInterrupted(RunError):
    """A run stopped by SIGINT or SIGTERM; ``signal`` is the signal's name."""

    def __init__(self, signal: str, *, time_s: float, partial: object = None):
        self.signal = signal
        super().__init__(f"interrupted by {signal}", time_s=time_s, partial=partial)


class Interrupted(UserError):
    """A command stopped by a signal: the CLI exits with 128 + the signal number."""

    def __init__(self, message: str, *, signum: int):
        self.exit_code = 128 + signum
        super().__init__(message)
