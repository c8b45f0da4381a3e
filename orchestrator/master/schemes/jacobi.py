"""The Jacobi scheme: every unit steps on extrapolated inputs, in parallel.

Every unit's inputs are set from the sources' samples at t, t - H, t - 2H (no source is
ahead), then every unit steps and its outputs are read; the feedthrough units make the
newest samples consistent at the communication point (``POINT``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from orchestrator.master.schemes.base import Scheme, parallel_rows, point_rows

NAME = "jacobi"


@dataclass(frozen=True)
class Jacobi(Scheme):
    """``SET`` every unit, then ``STEP`` and ``READ`` every unit; ``POINT``."""

    def rows(
        self,
        names: Sequence[str],
        targets: Sequence[str],
        sources: Sequence[str],
        points: Sequence[str],
    ) -> list[tuple[int, int]]:
        return parallel_rows(names, targets, sources) + point_rows(names, points)


SCHEME = Jacobi(
    name=NAME,
    summary="every unit steps in parallel on inputs extrapolated from t, t - H, t - 2H",
    plot_style={"ls": "--", "marker": "o", "mfc": "none", "ms": 8},
)
