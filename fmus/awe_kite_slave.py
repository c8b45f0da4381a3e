"""FMI 2.0 co-simulation slave ``AWEKite``: a thin adapter over :class:`kite_unit.unit.KiteUnit`.

Ports (docs/model.md, ports): inputs ``exit_point.x/y/z`` [m] and ``exit_point.vx/vy/vz``
[m/s]; outputs ``tether_force.x/y/z`` [N] (force on the platform at the exit point),
``tether_force.magnitude`` [N] and the unit outputs (docs/model.md) as ``kite.<name>``
(the :data:`kite_unit.ports.OUTPUT_COLUMNS` without their unit suffix, e.g. ``kite.theta``
[rad]); names, units and layout come from :mod:`kite_unit.ports`. Every field of the
kite, controller and planner parameter records is a fixed FMI parameter named by its
scenario key (``kite.tether_length_m``, ``planner.target_plus[0]``).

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

import functools
import importlib
import os
import types
from pathlib import Path
from typing import Any, NamedTuple

import awe_kite_fmi_support as support

_BUNDLE_DIR = Path(__file__).resolve().parent / "awe_kite_bundle"

#: What the kite package needs at run time: import name -> what to install (numba is
#: optional: without it the kernels run as interpreted Python, with one warning).
REQUIREMENTS = {"numpy": "numpy>=1.24"}

#: The warning of an instance when numba is not installed.
NO_NUMBA_WARNING = (
    "numba is not installed: the kite's kernels run as interpreted Python (much slower, "
    "same results); for full speed: python -m pip install 'numba>=0.59'"
)


class Package(NamedTuple):
    """The physics package this slave runs on (see :func:`package`)."""

    #: Module name it was imported under: ``kite_unit`` or the bundled copy's alias.
    name: str
    #: ``"installed"`` or ``"bundled"``.
    origin: str
    #: Whether numba is installed (else the kernels run as interpreted Python).
    have_numba: bool
    #: Routes the package's log records to the FMI logger of the slave in a call.
    log_handler: Any
    #: Whether the numba kernels were already compiled by the host (else: in-memory compile).
    numba_warm: bool
    #: Its ``unit`` module (:class:`KiteUnit`).
    unit: types.ModuleType
    #: Its ``ports`` module: names, units, layout, parameter groups, output dependencies.
    ports: types.ModuleType


@functools.cache
def package() -> Package:
    """Choose, import and guard the kite package, once per process (on first use).

    Prefers the installed ``kite_unit`` when it is identical to the FMU's bundled copy,
    else imports the bundled copy under its alias (``support.choose_package``);
    ``AWE_COSIM_FMU_FORCE_BUNDLED=1`` (read here, at the first call) forces the bundled
    copy. Then keeps numba's on-disk cache out of the FMU calls
    (``support.guard_numba_cache``). Called when a slave is instantiated and when a
    module attribute below is read.
    """
    missing = support.missing_requirements(REQUIREMENTS)
    if missing:
        raise ImportError(support.missing_message("AWEKite", missing))
    force = os.environ.get("AWE_COSIM_FMU_FORCE_BUNDLED", "") == "1"
    name, origin = support.choose_package(_BUNDLE_DIR, "kite_unit", force_bundled=force)
    try:
        unit = importlib.import_module(f"{name}.unit")
    except ModuleNotFoundError as exc:  # a dependency REQUIREMENTS does not list
        raise ImportError(support.missing_message("AWEKite", [exc.name or str(exc)])) from None
    have_numba = importlib.import_module(f"{name}._jit").HAVE_NUMBA
    warm = support.guard_numba_cache(importlib.import_module(f"{name}.dynamics"))
    ports = importlib.import_module(f"{name}.ports")
    handler = support.route_package_logs(name)
    return Package(name, origin, have_numba, handler, warm, unit, ports)


def output_dependencies() -> dict[str, tuple[str, ...]]:
    """Output name -> the inputs it depends on directly, read by the build for the model
    description (direct feedthrough: the tether force follows the exit-point position)."""
    return dict(package().ports.OUTPUT_DEPENDENCIES)


#: Module attributes computed on first access (:func:`package`): name -> getter.
_LAZY = {
    # "installed" or "bundled"
    "PACKAGE_ORIGIN": lambda p: p.origin,
    # whether the numba kernels were already compiled by the host
    "NUMBA_WARM": lambda p: p.numba_warm,
    # parameter groups: (scenario key, record type)
    "PARAMETER_GROUPS": lambda p: p.ports.PARAMETER_GROUPS,
    # input ports (name, unit, description, column, start): the exit point and velocity
    "INPUTS": lambda p: p.ports.INPUTS,
    # output ports, one per column of the unit's output row, in row order
    "OUTPUTS": lambda p: p.ports.OUTPUTS,
    # output -> inputs it depends on directly (see output_dependencies)
    "OUTPUT_DEPENDENCIES": lambda p: p.ports.OUTPUT_DEPENDENCIES,
}


def __getattr__(name: str) -> Any:
    """``PACKAGE_ORIGIN``, ``NUMBA_WARM``, ``PARAMETER_GROUPS``, ``INPUTS``, ``OUTPUTS`` and
    ``OUTPUT_DEPENDENCIES``, from :func:`package` (nothing is imported at import time)."""
    getter = _LAZY.get(name)
    if getter is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getter(package())


class AWEKite(support.UnitSlave):
    """Kite, tether, flight controller and path planner as an FMI 2.0 co-simulation slave."""

    author = "offshore-awe-cosim developers"
    description = "Pumping AWE kite (traction phase): point mass, elastic tether, controller"
    version = "0.1.0"
    LABEL = "AWEKite"

    def __init__(self, **kwargs: Any):
        pkg = package()  # the first instance chooses and imports the package
        ports = pkg.ports
        self._pkg = pkg
        # the layout of the value references (read by support.UnitSlave)
        self.N_INPUTS = ports.N_INPUTS
        self.OUTPUTS_START, self.OUTPUTS_END = ports.OUTPUT_VALUES.start, ports.OUTPUT_VALUES.stop
        #: Value references of the outputs, and of those that depend on the exit point
        #: (the tether force).
        self._outputs_vrs, self._force_vrs = ports.OUTPUT_VALUES, ports.FORCE_VALUES
        super().__init__(**kwargs)
        table = self._table
        for p in ports.INPUTS:
            table.add_real(p.name, support.K_INPUT, p.start, p.unit, p.description)
        for p in ports.OUTPUTS:
            table.add_real(p.name, support.K_OUTPUT, 0.0, p.unit, p.description)
        self._slots = support.parameter_slots(ports.PARAMETER_GROUPS)
        for slot in self._slots:
            table.add_parameter(slot, self._can_set_parameters)
        # the reeling inputs (reel speed, depower) after every other variable
        self._reeling_vrs = [
            table.add_real(p.name, support.K_INPUT, p.start, p.unit, p.description)
            for p in getattr(ports, "REELING_INPUTS", ())
        ]
        self._stale = True
        self._unit = None
        self._t0 = 0.0
        self.package_origin = pkg.origin
        self._log_handler = pkg.log_handler
        if not pkg.have_numba:
            self.log(f"{self.LABEL}: {NO_NUMBA_WARNING}", support.Fmi2Status.warning)

    # ------------------------------------------------------------------ life cycle
    # (no method may raise into pythonfmu: see support.UnitSlave)
    def _fail(self, message: str) -> None:
        super()._fail(message)
        self._stale = False

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None) -> None:
        self._t0 = float(start_time)

    def _build_unit(self) -> None:
        records = support.build_records(
            self._pkg.ports.PARAMETER_GROUPS,
            self._table.param_slots,
            self._table.parameter_values(),
        )
        unit = self._pkg.unit.KiteUnit(records["kite"], records["controller"], records["planner"])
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
                r[self._force_vrs] = self._unit.tether_force((r[0], r[1], r[2]))
                self._stale = False
                return
            if self._unit is None or self._params_changed:
                with self._logs_to_fmi():
                    self._build_unit()
            r[self._outputs_vrs] = self._unit.outputs((r[0], r[1], r[2])).tolist()
            self._stale = False
        except Exception as exc:  # invalid parameters: reported, never raised (see above)
            self._fail(f"invalid parameters: {exc}")

    def _advance(self, current_time: float, step_size: float) -> None:
        r = self._real
        reeling = [r[vr] for vr in self._reeling_vrs]
        row = self._unit.step(step_size, (r[0], r[1], r[2]), (r[3], r[4], r[5]), *reeling)
        r[self._outputs_vrs] = row.tolist()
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
        unit = None
        if self._unit is not None:  # as plain data (the state is serialized without pickle)
            st = self._unit.get_state()
            unit = {
                "x": st.x,
                "ctrl": st.ctrl,
                "clock": st.clock,
                "overload_reported": bool(st.overload_reported),
                "packed": st.packed,
            }
        return {"unit": unit, "stale": self._stale, "t0": self._t0}

    def _restore_unit(self, state: dict[str, Any]) -> None:
        self._t0 = state["t0"]
        if state["unit"] is not None:
            if self._unit is None:
                self._build_unit()
            u = state["unit"]
            self._unit.set_state(
                self._pkg.unit.KiteState(
                    u["x"], u["ctrl"], u["clock"], u["overload_reported"], u.get("packed")
                )
            )
        self._stale = state["stale"]
