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
import os
from pathlib import Path
from typing import Any

import awe_kite_fmi_support as support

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
#: Value references of the outputs that depend on the exit point (tether force).
_F0 = _O0 + _unit_mod.OUTPUT_COLUMNS.index(_unit_mod.FORCE_COLUMNS[0])
_F1 = _F0 + len(_unit_mod.FORCE_COLUMNS)


class AWEKite(support.UnitSlave):
    """Kite, tether, flight controller and path planner as an FMI 2.0 co-simulation slave."""

    author = "offshore-awe-cosim developers"
    description = "Pumping AWE kite (traction phase): point mass, elastic tether, controller"
    version = "0.1.0"
    LABEL = "AWEKite"
    N_INPUTS = _N_IN
    OUTPUTS_START, OUTPUTS_END = _O0, _O1

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        table = self._table
        for name, unit, doc, start in INPUTS:
            table.add_real(name, support.K_INPUT, start, unit, doc)
        for column, name, unit in OUTPUTS:
            table.add_real(name, support.K_OUTPUT, 0.0, unit, _unit_mod.OUTPUT_DOCS[column])
        self._slots = support.parameter_slots(PARAMETER_GROUPS)
        for slot in self._slots:
            table.add_parameter(slot, self._can_set_parameters)
        self._stale = True
        self._unit = None
        self._t0 = 0.0
        self.package_origin = PACKAGE_ORIGIN

    # ------------------------------------------------------------------ life cycle
    # (no method may raise into pythonfmu: see support.UnitSlave)
    def _fail(self, message: str) -> None:
        super()._fail(message)
        self._stale = False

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

    def _advance(self, step_size: float) -> None:
        r = self._real
        row = self._unit.step(step_size, (r[0], r[1], r[2]), (r[3], r[4], r[5]))
        r[_O0:_O1] = row.tolist()
        self._stale = False

    # ------------------------------------------------------------------ values
    def get_real(self, vrs: list[int]) -> list[float]:
        if self._stale:
            self._refresh()
        return self._values(vrs)

    def _inputs_set(self) -> None:
        self._stale = True  # direct feedthrough: the tether force follows the exit point

    # ------------------------------------------------------------------ state
    def _unit_state(self) -> dict[str, Any]:
        return {
            "unit": None if self._unit is None else self._unit.get_state(),
            "stale": self._stale,
            "t0": self._t0,
        }

    def _restore_unit(self, state: dict[str, Any]) -> None:
        self._t0 = state["t0"]
        if state["unit"] is not None:
            if self._unit is None:
                self._build_unit()
            self._unit.set_state(state["unit"])
        self._stale = state["stale"]
