"""FMI 2.0 co-simulation slave ``AWEKite``: a thin adapter over :class:`kite_unit.unit.KiteUnit`.

Ports (MODEL.md section 3): inputs ``exit_point.x/y/z`` [m] and ``exit_point.vx/vy/vz``
[m/s]; outputs ``tether_force.x/y/z`` [N] (force on the platform at the exit point),
``tether_force.magnitude`` [N] and the unit outputs of MODEL.md 1.7 as ``kite.<name>``
(the :data:`kite_unit.unit.OUTPUT_COLUMNS` without their unit suffix, e.g. ``kite.theta``
[rad]). Every field of the kite, controller and planner parameter records is a fixed FMI
parameter named by its scenario key (``kite.tether_length_m``, ``planner.target_plus[0]``).

Behaviour: the unit is (re)built from the parameters when initialization mode is left (or
when outputs are read during initialization). ``do_step`` holds the inputs over the step
and lets the exit point move linearly with the given velocity. The kite has direct
feedthrough: setting an exit-point input marks the outputs stale and the next
``get_real`` recomputes them at the new exit point. ``fmi2GetFMUstate``/``SetFMUstate``
copy the full internal state (integrator, controller, planner, clock, all variables).

No physics here and no orchestrator import: the FMU carries this file, its support module
(under a unique name) and a copy of ``kite_unit`` (see ``docs/fmus.md``).
"""

from __future__ import annotations

import importlib
import math
import os
import pickle
from pathlib import Path
from typing import Any

import awe_kite_fmi_support as support
from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

_BUNDLE_DIR = Path(__file__).resolve().parent / "awe_kite_bundle"
_FORCE_BUNDLED = os.environ.get("AWE_COSIM_FMU_FORCE_BUNDLED", "") == "1"
_PACKAGE, PACKAGE_ORIGIN = support.choose_package(
    _BUNDLE_DIR, "kite_unit", force_bundled=_FORCE_BUNDLED
)
_unit_mod = importlib.import_module(f"{_PACKAGE}.unit")
_params_mod = importlib.import_module(f"{_PACKAGE}.parameters")
#: Whether the numba kernels were already compiled by the host (else: in-memory compile).
NUMBA_WARM = support.guard_numba_cache(importlib.import_module(f"{_PACKAGE}.dynamics"))

#: Parameter groups: (scenario key, record type).
PARAMETER_GROUPS = (
    ("kite", _params_mod.KiteParameters),
    ("controller", _params_mod.ControllerParameters),
    ("planner", _params_mod.PlannerParameters),
)

#: Input ports: (name, unit, description, start).
INPUTS = (
    ("exit_point.x", "m", "tether exit point x (inertial)", 0.0),
    ("exit_point.y", "m", "tether exit point y (inertial)", 0.0),
    ("exit_point.z", "m", "tether exit point z (inertial)", 7.8475),
    ("exit_point.vx", "m/s", "tether exit point velocity x, held over a step", 0.0),
    ("exit_point.vy", "m/s", "tether exit point velocity y, held over a step", 0.0),
    ("exit_point.vz", "m/s", "tether exit point velocity z, held over a step", 0.0),
)

#: Output ports, one per column of the unit's output row, in row order: (column, name, unit).
OUTPUTS = tuple((c, *_unit_mod.output_port(c)) for c in _unit_mod.OUTPUT_COLUMNS)

#: Outputs with direct feedthrough from the exit-point position inputs.
FEEDTHROUGH_OUTPUTS = tuple(name for _, name, _ in OUTPUTS if name.startswith("tether_force."))
FEEDTHROUGH_INPUTS = ("exit_point.x", "exit_point.y", "exit_point.z")
#: Read by the build to write the output dependencies into the model description.
OUTPUT_DEPENDENCIES = {name: FEEDTHROUGH_INPUTS for name in FEEDTHROUGH_OUTPUTS}

_N_IN = len(INPUTS)
_O0 = _N_IN
_O1 = _O0 + len(OUTPUTS)
_INPUT_VRS = list(range(_N_IN))
#: Value references of the outputs that depend on the exit point (tether force).
_F0 = _O0 + _unit_mod.OUTPUT_COLUMNS.index(_unit_mod.FORCE_COLUMNS[0])
_F1 = _F0 + len(_unit_mod.FORCE_COLUMNS)


class AWEKite(Fmi2Slave):
    """Kite, tether, flight controller and path planner as an FMI 2.0 co-simulation slave."""

    author = "offshore-awe-cosim developers"
    description = "Pumping AWE kite (traction phase): point mass, elastic tether, controller"
    version = "0.1.0"

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        self._table = table = support.ValueTable(self)
        for name, unit, doc, start in INPUTS:
            table.add_real(name, support.K_INPUT, start, unit, doc)
        for column, name, unit in OUTPUTS:
            table.add_real(name, support.K_OUTPUT, 0.0, unit, _unit_mod.OUTPUT_DOCS[column])
        self._slots = support.parameter_slots(PARAMETER_GROUPS)
        for slot in self._slots:
            table.add_parameter(slot, self._can_set_parameters)
        self._real = table.real
        self._kind = table.kind
        self._initialized = False
        self._params_changed = True
        self._stale = True
        self._unit = None
        self._t0 = 0.0
        self._failed: str | None = None
        self.package_origin = PACKAGE_ORIGIN

    # ------------------------------------------------------------------ life cycle
    # No method may raise: pythonfmu 0.7's exception path releases the slave's Python
    # objects twice (once when handling the error, once in fmi2FreeInstance), which
    # corrupts the host's heap. Errors are logged with status error instead; after one,
    # every do_step returns False (fmi2Discard) and the outputs are NaN.
    def _fail(self, message: str) -> None:
        if self._failed is None:
            self._failed = message
            self.log(f"AWEKite: {message}", Fmi2Status.error)
        self._real[_O0:_O1] = [math.nan] * (_O1 - _O0)
        self._stale = False

    def _can_set_parameters(self) -> bool:
        if self._initialized:
            self.log("AWEKite: parameters are fixed after initialization", Fmi2Status.error)
            return False
        return True

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None) -> None:
        self._t0 = float(start_time)

    def _build_unit(self) -> None:
        records = support.build_records(
            PARAMETER_GROUPS, self._table.param_slots, self._table.parameter_values()
        )
        unit = _unit_mod.KiteUnit(records["kite"], records["controller"], records["planner"])
        r = self._real
        unit.reset((r[0], r[1], r[2]), (r[3], r[4], r[5]), t0_s=self._t0)
        self._unit = unit
        self._params_changed = False

    def _refresh(self) -> None:
        """Recompute the outputs for the current exit-point inputs (direct feedthrough:
        after initialization only the tether force depends on them)."""
        if self._failed is not None:
            return
        try:
            r = self._real
            if self._initialized:
                r[_F0:_F1] = self._unit.tether_force((r[0], r[1], r[2]))
                self._stale = False
                return
            if self._unit is None or self._params_changed:
                self._build_unit()
            r[_O0:_O1] = self._unit.outputs((r[0], r[1], r[2])).tolist()
            self._stale = False
        except Exception as exc:  # invalid parameters: reported, never raised (see above)
            self._fail(f"invalid parameters: {exc}")

    def exit_initialization_mode(self) -> None:
        self._params_changed = True
        self._refresh()
        self._initialized = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed is not None:
            return False
        r = self._real
        try:
            row = self._unit.step(step_size, (r[0], r[1], r[2]), (r[3], r[4], r[5]))
        except Exception as exc:  # crash, overload with 'stop', bad step: report the time
            self._fail(f"step from t = {current_time:.9g} s failed: {exc}")
            return False
        r[_O0:_O1] = row.tolist()
        self._stale = False
        return True

    # ------------------------------------------------------------------ values
    def get_real(self, vrs: list[int]) -> list[float]:
        if self._stale:
            self._refresh()
        r = self._real
        out = [r[vr] for vr in vrs]
        if None in out:
            self.log("AWEKite: get_real of a non-Real variable", Fmi2Status.error)
            out = [math.nan if v is None else v for v in out]
        return out

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if vrs == _INPUT_VRS:  # the master's exchange: all inputs at once
            self._real[0:_N_IN] = values
            self._stale = True
            return
        kind, r = self._kind, self._real
        for vr, value in zip(vrs, values, strict=False):
            k = kind[vr]
            if k == support.K_INPUT:
                r[vr] = value
            elif k == support.K_PARAM and not self._initialized and r[vr] is not None:
                r[vr] = value
                self._params_changed = True
            else:
                self.log(
                    f"AWEKite: {self.vars[vr].name} cannot be set now; ignored", Fmi2Status.error
                )
        self._stale = True

    # ------------------------------------------------------------------ state
    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "unit": None if self._unit is None else self._unit.get_state(),
            "real": list(self._real),
            "other": dict(self._table.other),
            "initialized": self._initialized,
            "params_changed": self._params_changed,
            "stale": self._stale,
            "t0": self._t0,
            "failed": self._failed,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            self._restore(state)
        except Exception as exc:  # never raise into pythonfmu (see _fail)
            self._fail(f"cannot restore the FMU state: {exc}")

    def _restore(self, state: dict[str, Any]) -> None:
        self._failed = state.get("failed")
        self._real[:] = state["real"]
        self._table.other.clear()
        self._table.other.update(state["other"])
        self._t0 = state["t0"]
        if state["unit"] is not None:
            if self._unit is None:
                self._build_unit()
            self._unit.set_state(state["unit"])
        self._initialized = state["initialized"]
        self._params_changed = state["params_changed"]
        self._stale = state["stale"]

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return pickle.loads(state)  # produced by _fmu_state_to_bytes (trusted)
