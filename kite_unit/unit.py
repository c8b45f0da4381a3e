"""The kite unit's stepping interface, used by the FMU slave and the in-process runners.

Call order: construct with parameters -> :meth:`KiteUnit.reset` (initial state at the
exit point) -> :meth:`KiteUnit.step` any number of times (or
:meth:`KiteUnit.run_recorded` for long runs with a fixed or uniformly moving exit
point) -> read :meth:`KiteUnit.outputs`. :meth:`get_state` / :meth:`set_state` save and
restore everything (integrator, controller, planner, clock).

Within a caller's step of length h the exit point moves linearly,
e(tau) = e_start + v_e tau, using the exit-point velocity the caller gives; the internal
RK4 step is fixed (``KiteParameters.internal_step_s``) and independent of h. The kite is
an impedance with direct feedthrough: its tether force output depends on the current
exit-point position, so :meth:`outputs` takes it as an argument.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kite_unit import dynamics as dyn
from kite_unit.parameters import ControllerParameters, KiteParameters, PlannerParameters
from kite_unit.ports import COLUMN_INDEX, FORCE_COLUMNS, OUTPUT_COLUMNS, OUTPUT_DOCS, output_port

log = logging.getLogger(__name__)

# The output row's columns and ports are defined in kite_unit.ports (one definition for
# the unit, its FMU and the in-process slave); re-exported here for the unit's callers.
assert len(OUTPUT_COLUMNS) == dyn.N_OUT


NS_PER_S = 1_000_000_000


class KiteCrashError(RuntimeError):
    """The kite came down to the height of the exit point (it hit the sea or the ground)."""

    def __init__(self, time_s: float):
        self.time_s = time_s
        super().__init__("the kite came down below the tether exit point (crash)")


class TetherOverloadError(RuntimeError):
    """The tether force exceeded the breaking load and ``overload_action`` is ``stop``."""

    def __init__(self, time_s: float, force_n: float, breaking_load_n: float):
        self.time_s = time_s
        self.force_n = force_n
        super().__init__(
            f"tether force {force_n / 1e3:.1f} kN exceeded the breaking load "
            f"{breaking_load_n / 1e3:.1f} kN"
        )


def seconds_to_ns(seconds: float) -> int:
    """Round a time in seconds to integer nanoseconds."""
    return round(seconds * NS_PER_S)


@dataclass
class KiteState:
    """A full copy of the unit's mutable state (see :meth:`KiteUnit.get_state`)."""

    x: np.ndarray
    ctrl: np.ndarray
    clock: np.ndarray
    overload_reported: bool
    #: The packed constants (they follow the tether length when it varies); None: keep.
    packed: np.ndarray | None = None


class KiteUnit:
    """Point-mass kite, elastic tether, flight controller and path planner.

    Parameters
    ----------
    kite, controller, planner :
        The unit's parameter records (:mod:`kite_unit.parameters`).
    """

    def __init__(
        self,
        kite: KiteParameters | None = None,
        controller: ControllerParameters | None = None,
        planner: PlannerParameters | None = None,
    ):
        self.kite = kite or KiteParameters()
        self.controller = controller or ControllerParameters()
        self.planner = planner or PlannerParameters()
        self.dt_ns = seconds_to_ns(self.kite.internal_step_s)
        self.ts_ns = seconds_to_ns(self.controller.sample_time_s)
        if self.ts_ns % self.dt_ns:
            raise ValueError(
                f"controller sample time {self.controller.sample_time_s} s is not a multiple "
                f"of the internal step {self.kite.internal_step_s} s"
            )
        self._p = self.parameter_vector()
        self._nominal = np.zeros(len(dyn.KiteConstants._fields))
        self._reel = np.zeros(dyn.N_REEL)
        dyn.set_up(self._p, self._nominal, self._reel)
        self.constants = dyn.KiteConstants(*(float(v) for v in self._nominal))
        self._packed = self._nominal.copy()
        self.x = np.zeros(6)
        self.ctrl = np.zeros(dyn.N_CTRL)
        self.clock = np.zeros(2, dtype=np.int64)
        self._row = np.zeros(dyn.N_OUT)
        self._overload_reported = False
        self._warned_steps: set[int] = set()
        self._step_cache: dict[float, int] = {}
        self.reset((0.0, 0.0, 0.0))

    # ------------------------------------------------------------------ set-up
    def parameter_vector(self) -> np.ndarray:
        """The parameters as the kernels' set-up reads them (layout
        :data:`kite_unit.dynamics.PARAMETER_VECTOR`: None as -1.0, the flags of
        :data:`kite_unit.dynamics.PARAMETER_FLAGS` as 0.0 or 1.0)."""
        records = {"kite": self.kite, "controller": self.controller, "planner": self.planner}
        p = np.zeros(dyn.N_PARAMETERS)
        for i, name in enumerate(dyn.PARAMETER_VECTOR):
            group, field = name.split(".")
            field, _, index = field.partition("[")
            value = getattr(records[group], field)
            if index:
                value = value[int(index[:-1])]
            if name in dyn.PARAMETER_FLAGS:
                value = 1.0 if value == dyn.PARAMETER_FLAGS[name] else 0.0
            p[i] = -1.0 if value is None else float(value)
        return p

    def reeling_constants(self) -> np.ndarray:
        """The constants of a varying tether length and of the depowered kite
        (:data:`kite_unit.dynamics.N_REEL` values, layout ``dynamics.R_*``)."""
        return self._reel.copy()

    @property
    def tether_length_m(self) -> float:
        """The current unstretched tether length L [m]."""
        return float(self._packed[dyn.KiteConstants._fields.index("length")])

    def crosswind_speed_estimate(self, elevation_rad: float) -> float:
        """Ideal crosswind speed W cos(theta) C_L / C_D,eq at phi = 0 [m/s] (Loyd)."""
        return float(dyn.crosswind_speed(self._nominal, float(elevation_rad)))

    def reset(
        self,
        exit_point_position: Sequence[float],
        exit_point_velocity: Sequence[float] = (0.0, 0.0, 0.0),
        t0_s: float = 0.0,
    ) -> None:
        """Set the initial state: the kite at the initial angles seen from the exit point.

        The kite starts on the initial course at the initial speed (default: the ideal
        crosswind speed) with the tether pre-stretched to carry the matching ideal
        crosswind force, so the start-up transient is short.
        """
        self._packed[:] = self._nominal  # the nominal length (a reeled run changes it)
        e = np.asarray(exit_point_position, dtype=float)
        ev = np.asarray(exit_point_velocity, dtype=float)
        dyn.initial_state(
            self._p,
            self._packed,
            self.x,
            self.ctrl,
            self.clock,
            (float(e[0]), float(e[1]), float(e[2])),
            (float(ev[0]), float(ev[1]), float(ev[2])),
            seconds_to_ns(t0_s),
        )
        self._overload_reported = False
        self._exit_point = tuple(float(v) for v in e)

    # ------------------------------------------------------------------ stepping
    @property
    def time_s(self) -> float:
        """Current time of the unit [s]."""
        return int(self.clock[dyn.K_TIME]) / NS_PER_S

    def _step_ns(self, h: float) -> int:
        h_ns = self._step_cache.get(h)
        if h_ns is not None:
            return h_ns
        h_ns = seconds_to_ns(h)
        if h_ns <= 0:
            raise ValueError(f"step size must be positive, got {h} s")
        if h_ns % self.dt_ns and h_ns not in self._warned_steps:
            self._warned_steps.add(h_ns)
            log.warning(
                "kite unit: step %.9g s is not a multiple of the internal step %.9g s; "
                "using %d equal internal steps",
                h,
                self.kite.internal_step_s,
                -(-h_ns // self.dt_ns),
            )
        self._step_cache[h] = h_ns
        return h_ns

    def step(
        self,
        h: float,
        exit_point_position: Sequence[float],
        exit_point_velocity: Sequence[float] = (0.0, 0.0, 0.0),
        reel_speed: float = 0.0,
        depower: float = 0.0,
    ) -> np.ndarray:
        """Advance by ``h`` [s]; return the output row at the end of the step.

        Parameters
        ----------
        h : float
            Step [s]; ideally a multiple of the internal step.
        exit_point_position : (3,) array_like
            Exit-point position at the start of the step [m] (inertial).
        exit_point_velocity : (3,) array_like
            Exit-point velocity over the step [m/s].
        reel_speed : float
            Reel speed of the drum over the step [m/s] (+ = reel-out; the unstretched
            length grows at this rate).
        depower : float
            Depower command over the step [-] (0 powered, 1 depowered).

        Returns
        -------
        (N_OUT,) ndarray
            Outputs (``OUTPUT_COLUMNS``) with the exit point at the end of the step (the
            unit's own buffer: copy it to keep it past the next call).
        """
        e0 = (
            float(exit_point_position[0]),
            float(exit_point_position[1]),
            float(exit_point_position[2]),
        )
        ev = (
            float(exit_point_velocity[0]),
            float(exit_point_velocity[1]),
            float(exit_point_velocity[2]),
        )
        h_ns = self._step_ns(h)
        if not dyn.needs_reeling(self._packed, self._reel, float(reel_speed), float(depower)):
            status = dyn.step_packed(
                self.x,
                self.ctrl,
                self.clock,
                self._packed,
                h_ns,
                self.dt_ns,
                self.ts_ns,
                e0,
                ev,
                self._row,
            )
        else:
            status = dyn.step_reeling_packed(
                self.x,
                self.ctrl,
                self.clock,
                self._packed,
                self._reel,
                h_ns,
                self.dt_ns,
                self.ts_ns,
                e0,
                ev,
                float(reel_speed),
                float(depower),
                self._row,
            )
        tau = h_ns * 1e-9
        self._exit_point = (e0[0] + ev[0] * tau, e0[1] + ev[1] * tau, e0[2] + ev[2] * tau)
        if status != dyn.STATUS_OK or (self.ctrl[dyn.C_OVERLOAD] and not self._overload_reported):
            self._check_health()
        return self._row

    def tether_force(
        self, exit_point_position: Sequence[float]
    ) -> tuple[float, float, float, float]:
        """Tether force for the given exit point, which becomes the unit's exit point:
        (magnitude, force on the platform x, y, z) [N] -- the output columns
        ``tether_force_N``, ``tether_force_x_N`` .. ``tether_force_z_N``, the only ones that
        depend on the exit point (cheaper than :meth:`outputs` for a direct-feedthrough update)."""
        e = exit_point_position
        self._exit_point = (float(e[0]), float(e[1]), float(e[2]))
        return dyn.tether_force_packed(self.x, self._packed, self._exit_point)

    def outputs(self, exit_point_position: Sequence[float] | None = None) -> np.ndarray:
        """The output row (a copy) for the given or the last exit-point position."""
        if exit_point_position is not None:
            e = exit_point_position
            self._exit_point = (float(e[0]), float(e[1]), float(e[2]))
        dyn.write_outputs_packed(
            self.x, self.ctrl, self.clock, self._packed, self._exit_point, self._row
        )
        return self._row.copy()

    def run_recorded(
        self,
        n_records: int,
        record_interval_s: float,
        exit_point_position: Sequence[float],
        exit_point_velocity: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> np.ndarray:
        """Advance ``n_records`` intervals, returning an ``(n, N_OUT)`` array of outputs.

        Same physics as repeated :meth:`step` calls, without per-step Python overhead.
        The exit point moves as e0 + v_e (t - t_start). If the run fails (non-finite
        state, crash, overload with ``stop``) the exception carries the rows computed
        up to the failure as ``exc.records``.
        """
        e0 = tuple(float(v) for v in exit_point_position)
        ev = tuple(float(v) for v in exit_point_velocity)
        out = np.empty((n_records, dyn.N_OUT))
        rec_ns = self._step_ns(record_interval_s)
        n = dyn.advance_recorded_packed(
            self.x,
            self.ctrl,
            self.clock,
            self._packed,
            n_records,
            rec_ns,
            self.dt_ns,
            self.ts_ns,
            e0,
            ev,
            out,
        )
        tau = n * rec_ns * 1e-9
        self._exit_point = tuple(a + b * tau for a, b in zip(e0, ev, strict=True))
        first = None  # the first recorded sample above the breaking load (the batch ends later)
        if self.ctrl[dyn.C_OVERLOAD] and not self._overload_reported:
            over = out[:n, COLUMN_INDEX["tether_force_N"]] > self.kite.tether_breaking_load_n
            if over.any():
                first = float(out[int(np.argmax(over)), COLUMN_INDEX["t_s"]])
        try:
            self._check_health(first)
        except (FloatingPointError, KiteCrashError, TetherOverloadError) as exc:
            exc.records = out[:n]  # type: ignore[attr-defined]
            raise
        return out[:n]

    def _check_health(self, overload_time_s: float | None = None) -> None:
        """Raise on a non-finite state or a crash; report a first overload (a warning, or
        TetherOverloadError with ``stop``) at ``overload_time_s`` if known (the first
        recorded sample above the load), else at the unit's time (its step's end)."""
        if self.tether_length_m <= 1.0:
            raise RuntimeError(
                f"tether reeled in to {self.tether_length_m:.2f} m at t = {self.time_s:.3f} s"
            )
        if not np.all(np.isfinite(self.x)):
            raise FloatingPointError(f"kite state is not finite at t = {self.time_s:.3f} s")
        if self.x[2] < self._exit_point[2]:
            raise KiteCrashError(self.time_s)
        if self.ctrl[dyn.C_OVERLOAD] and not self._overload_reported:
            self._overload_reported = True
            fmax = float(self.ctrl[dyn.C_F_MAX])
            when = self.time_s if overload_time_s is None else overload_time_s
            if self.kite.overload_action == "stop":
                raise TetherOverloadError(when, fmax, self.kite.tether_breaking_load_n)
            log.warning(
                "t = %.2f s: the tether force exceeded the breaking load %.1f kN "
                "(largest %.1f kN by t = %.2f s)",
                when,
                self.kite.tether_breaking_load_n / 1e3,
                fmax / 1e3,
                self.time_s,
            )

    # ------------------------------------------------------------------ state
    def get_state(self) -> KiteState:
        """A deep copy of the full mutable state."""
        return KiteState(
            self.x.copy(),
            self.ctrl.copy(),
            self.clock.copy(),
            self._overload_reported,
            self._packed.copy(),
        )

    def set_state(self, state: KiteState) -> None:
        """Restore a state saved with :meth:`get_state`."""
        self.x[:] = state.x
        self.ctrl[:] = state.ctrl
        self.clock[:] = state.clock
        self._overload_reported = state.overload_reported
        if state.packed is not None:
            self._packed[:] = state.packed


def compile_kernels() -> None:
    """Compile (or load from numba's cache) every kernel entry point the unit calls:
    reset, outputs, tether force, step (fixed and varying length) and recorded runs, and
    the winch's (the FMU host's preparation)."""
    unit = KiteUnit()
    e = (0.0, 0.0, 7.8475)
    unit.reset(e)
    unit.outputs(e)
    unit.tether_force(e)
    unit.step(unit.controller.sample_time_s, e, (0.0, 0.0, 0.0))
    unit.step(unit.controller.sample_time_s, e, (0.0, 0.0, 0.0), 1e-3, 0.5)
    unit.run_recorded(1, unit.controller.sample_time_s, e, (0.0, 0.0, 0.0))
    from kite_unit.winch import WinchUnit  # the winch FMU's kernels (same package)

    winch = WinchUnit()
    winch.step(unit.controller.sample_time_s, np.zeros(7))


__all__ = [
    "COLUMN_INDEX",
    "FORCE_COLUMNS",
    "NS_PER_S",
    "OUTPUT_COLUMNS",
    "OUTPUT_DOCS",
    "KiteCrashError",
    "KiteState",
    "KiteUnit",
    "TetherOverloadError",
    "compile_kernels",
    "output_port",
    "seconds_to_ns",
]
