"""The iterative scheme: each step repeated with rollback until the outputs converge.

One iteration is the Jacobi table with every source ahead: the guessed step-end outputs
stand in the history as the samples at t + H, the inputs are interpolated through them,
every unit steps and its outputs are read (every ``READ`` kept: the residual needs them).
The units are then rolled back to t and the step repeated on the relaxed new outputs
until their relative change is at most ``tolerance`` or ``max_iterations`` is reached
(strong coupling). The units must save and restore their state; the compiled loop does
not run it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from orchestrator.master.schemes.base import Option, Scheme, parallel_rows, point_rows

NAME = "iterative"


@dataclass(frozen=True)
class Iterative(Scheme):
    """The Jacobi table with every source ahead, repeated with rollback (see the module)."""

    def rows(
        self,
        names: Sequence[str],
        targets: Sequence[str],
        sources: Sequence[str],
        points: Sequence[str],
    ) -> list[tuple[int, int]]:
        return parallel_rows(names, targets, sources) + point_rows(names, points)

    def step(self, execution: Any, k: int) -> None:
        """Fixed-point iteration of the step from step index ``k`` with rollback: the
        plan's actions repeated on the guessed step-end outputs until they converge."""
        ex = execution
        s = ex.settings
        saved = {u: ex.slaves[u].get_state() for u in ex.sequence}
        base = {u: hist.copy() for u, hist in ex.history.items()}
        # initial guess of the step-end outputs: the current ones
        guess = {u: hist[0].copy() for u, hist in ex.history.items()}
        new = {u: np.zeros_like(g) for u, g in guess.items()}
        converged = False
        for it in range(s.max_iterations):
            if it:
                for u in ex.sequence:
                    ex.slaves[u].set_state(saved[u])
            # history as if the sources were at t + H with the guessed outputs
            for u, hist in ex.history.items():
                hist[1:] = base[u][:-1]
                hist[0] = guess[u]
            ex.execute_plan(k, shift=False)
            residual = 0.0
            for u, hist in ex.history.items():
                new[u][:] = hist[0]
                d = np.abs(new[u] - guess[u]) / np.maximum(np.abs(guess[u]), 1.0)
                residual = max(residual, float(d.max(initial=0.0)))
                guess[u] = s.relaxation * new[u] + (1.0 - s.relaxation) * guess[u]
            ex.stats.iterations += 1
            if residual <= s.tolerance:
                converged = True
                break
        if not converged:
            ex.stats.max_iterations_hit += 1
        for u, hist in ex.history.items():
            hist[0] = new[u]
        for u in ex.sequence:
            free = getattr(ex.slaves[u], "free_state", None)
            if free is not None:
                free(saved[u])


SCHEME = Iterative(
    name=NAME,
    summary="each step repeated with rollback on the guessed step-end outputs until they "
    "converge (strong coupling; the units must save and restore their state)",
    all_ahead=True,
    keeps_reads=True,
    needs_rollback=True,
    iterates=True,
    compiled=False,
    options=(
        Option("max_iterations", 10, "-", "iterations per step", {"min": 1}),
        Option(
            "tolerance",
            1e-6,
            "-",
            "relative change of the exchanged values that ends the iteration",
            {"min": 0, "exclusive_min": True},
        ),
        Option(
            "relaxation",
            1.0,
            "-",
            "under-relaxation factor",
            {"min": 0, "exclusive_min": True, "max": 1.0},
        ),
    ),
    study_orders=(1,),
    plot_style={"ls": ":", "marker": "x", "ms": 6, "color": "C3"},
)
