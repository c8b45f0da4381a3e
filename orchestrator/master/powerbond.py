"""Power-bond diagnostics of the kite-platform interface (an execution observer).

The tether connects the two units through a power bond: effort = tether force on the
platform F, flow = exit-point velocity v. In a monolithic model both sides see the same
F(t) and v(t), so the power the kite side delivers equals the power the platform absorbs.
A co-simulation exchanges sampled, held or extrapolated values, and the two sides see
different powers; the time integral of the difference is energy created or destroyed by
the coupling (the energy residual of Sadjina et al., "Energy conservation and power
bonds in co-simulations", IEEE Trans. Ind. Electron., 2017), which vanishes as the
communication step H goes to zero.

Per communication step [t, t + H]:

* kite side: ``P_kite = F_kite . v_given`` -- the tether force the kite computes (its
  output, the force on the platform) times the exit-point velocity it was given and held
  over the step; the force is known at the step ends only, so its step mean is taken by
  the trapezoidal rule;
* platform side: ``P_platform = F_given . (x(t + H) - x(t)) / H`` -- the force the
  platform was given and held over the step times the step mean of its own exit-point
  velocity (exact: the displacement of its exit point over the step).

``E_kite`` and ``E_platform`` are the integrals [J]; ``residual = E_kite - E_platform``;
``residual_abs`` integrates the magnitude of the per-step difference (no cancellation).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

log = logging.getLogger(__name__)


class PowerBond:
    """Observer accumulating the interface energy as seen by each unit.

    Parameters
    ----------
    kite, platform : str
        Unit names: the flow side (it computes the force and is given the point's
        velocity) and the effort side (it is given the force and computes the point).
        The connections of the execution it is attached to give the variable names and
        unit scales: ``kite -> platform`` the three force components, ``platform ->
        kite`` the point's position and velocity.
    position, velocity : sequence of str
        The flow side's inputs of the point's three position [m] and velocity [m/s]
        components (the units declare them: the power-bond ports of a unit's spec,
        :class:`orchestrator.units.spec.PowerBondPorts`).
    force : sequence of str, optional
        The flow side's outputs of the three force components [N] (default: every
        connection ``kite -> platform``).
    """

    def __init__(
        self,
        kite: str,
        platform: str,
        *,
        position: Sequence[str],
        velocity: Sequence[str],
        force: Sequence[str] | None = None,
    ):
        if len(position) != 3 or len(velocity) != 3:
            raise ValueError(
                f"power bond: expected 3 position and 3 velocity inputs, got "
                f"{list(position)} and {list(velocity)}"
            )
        self.kite = kite
        self.platform = platform
        self._position_inputs = tuple(position)
        self._velocity_inputs = tuple(velocity)
        self._force_outputs = None if force is None else tuple(force)
        self._ex: Any = None
        self.steps = 0

    def attach(self, execution: Any) -> None:
        """Called by :class:`~orchestrator.master.execution.Execution` when it is built."""
        conns = execution.connections
        force = [
            c
            for c in conns
            if c.source == self.kite
            and c.target == self.platform
            and (self._force_outputs is None or c.output in self._force_outputs)
        ]
        to_kite = {c.input: c for c in conns if c.source == self.platform and c.target == self.kite}
        missing = [n for n in self._velocity_inputs + self._position_inputs if n not in to_kite]
        if len(force) != 3 or missing:
            raise ValueError(
                f"power bond needs 3 force connections {self.kite} -> {self.platform} and the "
                f"exit-point position and velocity {self.platform} -> {self.kite}"
            )
        self._ex = execution
        self._force_out = [c.output for c in force]
        # inputs are in the target's unit; divide by the scale for SI (the kite's units)
        self._force_in_idx = np.array(
            [execution.target_inputs[self.platform].index(c.input) for c in force]
        )
        self._force_in_scale = np.array([c.scale for c in force])
        self._vel_in_idx = np.array(
            [execution.target_inputs[self.kite].index(n) for n in self._velocity_inputs]
        )
        pos = [to_kite[n] for n in self._position_inputs]
        self._pos_out = [c.output for c in pos]
        self._pos_scale = np.array([c.scale for c in pos])

    def start(self, slaves: Mapping[str, Any], n_steps: int) -> None:
        if self._ex is None:
            raise RuntimeError("PowerBond.start before attach (pass it to an Execution)")
        # The values are the master's exchanged samples (no extra FMU calls), handed
        # over in blocks of steps by the execution (trace), summed a block at once.
        ex = self._ex
        ck0, _ = ex.columns[self.kite]
        cp0, _ = ex.columns[self.platform]
        ik0, _ = ex.input_columns[self.kite]
        ip0, _ = ex.input_columns[self.platform]
        self._f_col = ck0 + np.array(
            [ex.source_outputs[self.kite].index(n) for n in self._force_out]
        )
        self._x_col = cp0 + np.array(
            [ex.source_outputs[self.platform].index(n) for n in self._pos_out]
        )
        self._v_col = ik0 + self._vel_in_idx
        self._fg_col = ip0 + self._force_in_idx
        self._prev = ex.hist_all[0].copy()  # the samples before the first step
        self.e_kite = 0.0
        self.e_platform = 0.0
        self.residual_abs = 0.0
        self.work_abs = 0.0
        self.steps = 0

    def observe(self, k: int, t: float, slaves: Mapping[str, Any]) -> None:
        """(Nothing: the energies come from :meth:`trace`.)"""

    def trace(self, samples: np.ndarray, inputs: np.ndarray) -> None:
        """Add the energies of consecutive steps: row j of ``samples`` holds the exchanged
        outputs after a step, row j of ``inputs`` the inputs held over it."""
        if not len(samples):
            return
        h = self._ex.step_s
        s = np.vstack([self._prev, samples])
        f = s[:, self._f_col]
        x = s[:, self._x_col] * self._pos_scale
        v_given = inputs[:, self._v_col]
        f_given = inputs[:, self._fg_col] / self._force_in_scale
        de_kite = 0.5 * np.einsum("ij,ij->i", f[:-1] + f[1:], v_given) * h
        de_plat = np.einsum("ij,ij->i", f_given, np.diff(x, axis=0))
        self.e_kite += float(de_kite.sum())
        self.e_platform += float(de_plat.sum())
        self.residual_abs += float(np.abs(de_kite - de_plat).sum())
        self.work_abs += float(np.abs(de_plat).sum())
        self.steps += len(samples)
        self._prev[:] = samples[-1]

    def summary(self) -> dict[str, float]:
        """Energies [J], mean powers [W] and the residuals; empty before a step."""
        if self._ex is None or not self.steps:
            return {}
        duration = self.steps * self._ex.step_s
        return {
            "energy_kite_side_J": self.e_kite,
            "energy_platform_side_J": self.e_platform,
            "energy_residual_J": self.e_kite - self.e_platform,
            "energy_residual_abs_J": self.residual_abs,
            "interface_work_abs_J": self.work_abs,
            "power_kite_side_mean_W": self.e_kite / duration,
            "power_platform_side_mean_W": self.e_platform / duration,
            "power_residual_mean_W": (self.e_kite - self.e_platform) / duration,
            "duration_s": duration,
        }


__all__ = ["PowerBond"]
