"""Structured, user-facing exceptions.

Every error a user can cause (a bad scenario, a missing file, an unparsable override)
is a :class:`UserError`: the CLI prints its message on one line per problem and exits
with code 2, without a traceback. Errors of the program itself keep their traceback.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


class UserError(Exception):
    """An error caused by user input; the CLI exits with code 2 and no traceback."""

    exit_code = 2


@dataclass(frozen=True)
class Problem:
    """One problem found in a scenario: where (dotted YAML path), what, what was expected."""

    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}" if self.path else self.message


class ScenarioError(UserError):
    """A scenario file or override failed validation; carries every problem found.

    Parameters
    ----------
    source : str
        The scenario file (or ``--set``) the problems come from.
    problems : sequence of Problem
        All problems, each with its YAML path.
    """

    def __init__(self, source: str, problems: Sequence[Problem]):
        self.source = source
        self.problems = tuple(problems)
        super().__init__("\n".join(f"{source}: {p}" for p in self.problems))


class RunError(Exception):
    """A simulation stopped before its end; carries where (time) and why.

    The runner keeps what was computed so far; ``partial`` is whatever the caller
    can still write out.
    """

    def __init__(self, message: str, *, time_s: float, partial: object = None):
        self.time_s = time_s
        self.partial = partial
        super().__init__(f"run stopped at t = {time_s:.3f} s: {message}")
