"""The monolithic reference: the units exchanged at every internal step.

Not a master algorithm of its own: the Gauss-Seidel plan with the feedthrough units
first (the kite before the platform), order 1 (the platform fed the step mean of the
force between the two ends of the step, the kite its exit point at the step start and
velocity), at a communication step equal to the units' internal step, with the builtin
units in process. The coupled kite-platform scenario's reference for coupling errors; an
exported SSP package carries the Jacobi scheme instead (other tools' fixed-step master).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from orchestrator.master.connections import CouplingSettings
from orchestrator.master.schemes import gauss_seidel, jacobi

NAME = "monolithic"
#: Input approximation order of the reference.
ORDER = 1


@dataclass(frozen=True)
class Monolithic(gauss_seidel.GaussSeidel):
    """Gauss-Seidel, feedthrough units first, order 1, H = the internal step."""

    def settings(self, coupling: Any, feedthrough: Sequence[str] = ()) -> CouplingSettings:
        first = tuple(feedthrough)
        rest = tuple(u for u in coupling.sequence if u not in first)
        return CouplingSettings(scheme=gauss_seidel.NAME, order=ORDER, sequence=first + rest)


SCHEME = Monolithic(
    name=NAME,
    summary="both units in process, exchanged at every internal step (the reference)",
    study_orders=(),
    reference=True,
    internal_step=True,
    exported_as=jacobi.NAME,
)
