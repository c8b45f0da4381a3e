"""A first-order lag dy/dt = (u - y) / tau, integrated exactly over each internal step
with the input held (y <- u + (y - u) exp(-dt / tau)). No orchestrator, no FMI."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class LagParameters:
    """The ``lag`` section of a scenario."""

    tau_s: float = field(default=2.0, metadata={"unit": "s", "doc": "time constant", "min": 0})
    internal_step_s: float = field(
        default=0.01, metadata={"unit": "s", "doc": "internal step", "min": 0}
    )
    start: float = field(default=0.0, metadata={"unit": "-", "doc": "y at t = 0"})

    def __post_init__(self) -> None:
        if not self.tau_s > 0 or not self.internal_step_s > 0:
            raise ValueError("tau_s and internal_step_s must be > 0")


class Lag:
    """The lag's state and step."""

    def __init__(self, p: LagParameters):
        self.p = p
        self.y = p.start

    def step(self, u: float, h: float) -> float:
        n = max(1, round(h / self.p.internal_step_s))
        decay = math.exp(-(h / n) / self.p.tau_s)
        for _ in range(n):
            self.y = u + (self.y - u) * decay
        return self.y
