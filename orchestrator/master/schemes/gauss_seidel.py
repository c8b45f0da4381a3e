"""The Gauss-Seidel scheme: the units step one after the other.

For each unit in ``coupling.sequence``: its inputs are set, it steps, its outputs are
read, so that later units see the new outputs of earlier ones (interpolated through
t + H, t, t - H); the feedthrough units make the newest samples consistent at the
communication point (``POINT``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from orchestrator.master.schemes.base import Scheme, point_rows, sequential_rows

NAME = "gauss_seidel"


@dataclass(frozen=True)
class GaussSeidel(Scheme):
    """For each unit in the sequence: ``SET``, ``STEP``, ``READ``; ``POINT``."""

    def rows(
        self,
        names: Sequence[str],
        targets: Sequence[str],
        sources: Sequence[str],
        points: Sequence[str],
    ) -> list[tuple[int, int]]:
        return sequential_rows(names, targets, sources) + point_rows(names, points)


SCHEME = GaussSeidel(
    name=NAME,
    summary="the units step one after the other in coupling.sequence; later units see "
    "the new outputs of earlier ones",
    plot_style={"ls": "-", "marker": "x", "ms": 6},
)
