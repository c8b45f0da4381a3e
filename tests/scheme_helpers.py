"""A coupling scheme defined outside the package, for the tests of the scheme registry.

``BACKWARD`` is Gauss-Seidel over ``coupling.sequence`` backwards (the last unit first):
its runs must equal Gauss-Seidel's over the reversed sequence value for value, which the
tests check through the master and through a system scenario's runner.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator.master.plan import POINT, READ, SET, STEP
from orchestrator.master.schemes import SCHEMES, Scheme


@dataclass(frozen=True)
class BackwardSweep(Scheme):
    """Gauss-Seidel over the sequence backwards."""

    def rows(self, names, targets, sources, points):
        rows = []
        for i in reversed(range(len(names))):
            if names[i] in targets:
                rows.append((SET, i))
            rows.append((STEP, i))
            if names[i] in sources:
                rows.append((READ, i))
        return rows + [(POINT, i) for i, u in enumerate(names) if u in points]


BACKWARD = BackwardSweep(name="backward_sweep", summary="Gauss-Seidel, last unit first")


def register(monkeypatch) -> BackwardSweep:
    """Enter ``BACKWARD`` in the registry for one test (as its registry line would)."""
    monkeypatch.setitem(SCHEMES, BACKWARD.name, BACKWARD)
    return BACKWARD
