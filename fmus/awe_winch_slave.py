"""FMI 2.0 co-simulation slave ``AWEWinch``: a thin adapter over :class:`kite_unit.winch.WinchUnit`.

Ports (names, units and layout from :mod:`kite_unit.ports`, ``WINCH_*``): inputs
``tether_force.magnitude`` [N] (the tether force at the drum), ``tether_force.x/y/z`` [N]
(its direction at the exit point) and ``exit_point.vx/vy/vz`` [m/s] (for the
wave-compensating option); outputs ``winch.reel_speed`` [m/s], ``winch.tether_length``
[m], ``winch.depower`` [-], ``winch.phase`` [-], ``winch.cycles`` [-], the tether and
generator power [W], the generator torque [N m], the reference speed [m/s] and the time
[s]. Every field of the winch parameter record is a fixed FMI parameter named by its
scenario key (``winch.drum_radius_m``). No direct feedthrough.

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

import awe_winch_fmi_support as support

_BUNDLE_DIR = Path(__file__).resolve().parent / "awe_winch_bundle"

#: Import name -> what to install, checked when the FMU starts (the physics package is
#: carried by the FMU; numba is optional: without it the kernels run interpreted).
REQUIREMENTS = {"numpy": "numpy>=1.24"}

#: The warning of an instance when numba is not installed.
NO_NUMBA_WARNING = (
    "numba is not installed: the winch's kernels run as interpreted Python (much slower, "
    "same results); for full speed: python -m pip install 'numba>=0.59'"
)


class Package(NamedTuple):
    """The physics package this slave runs on (see :func:`package`)."""

    name: str
    origin: str
    have_numba: bool
    log_handler: Any
    numba_warm: bool
    winch: types.ModuleType
    ports: types.ModuleType


@functools.cache
def package() -> Package:
    """Choose, import and guard the kite package (its winch module), once per process."""
    missing = support.missing_requirements(REQUIREMENTS)
    if missing:
        raise ImportError(support.missing_message("AWEWinch", missing))
    force = os.environ.get("AWE_COSIM_FMU_FORCE_BUNDLED", "") == "1"
    name, origin = support.choose_package(_BUNDLE_DIR, "kite_unit", force_bundled=force)
    try:
        winch = importlib.import_module(f"{name}.winch")
    except ModuleNotFoundError as exc:  # a dependency REQUIREMENTS does not list
        raise ImportError(support.missing_message("AWEWinch", [exc.name or str(exc)])) from None
    have_numba = importlib.import_module(f"{name}._jit").HAVE_NUMBA
    warm = support.guard_numba_cache(winch)
    ports = importlib.import_module(f"{name}.ports")
    handler = support.route_package_logs(name)
    return Package(name, origin, have_numba, handler, warm, winch, ports)


def output_dependencies() -> dict[str, tuple[str, ...]]:
    """Output name -> the inputs it depends on directly (none: no feedthrough)."""
    return dict(package().ports.WINCH_OUTPUT_DEPENDENCIES)


class AWEWinch(support.UnitSlave):
    """Winch (drum and generator) and its pumping-cycle controller as an FMI 2.0 slave."""

    author = "offshore-awe-cosim developers"
    description = "AWE winch on the platform deck: drum and generator, pumping-cycle control"
    version = "0.1.0"
    LABEL = "AWEWinch"

    def __init__(self, **kwargs: Any):
        pkg = package()
        ports = pkg.ports
        self._pkg = pkg
        self.N_INPUTS = ports.WINCH_N_INPUTS
        self.OUTPUTS_START = ports.WINCH_N_INPUTS
        self.OUTPUTS_END = ports.WINCH_N_INPUTS + len(ports.WINCH_OUTPUTS)
        super().__init__(**kwargs)
        table = self._table
        for p in ports.WINCH_INPUTS:
            table.add_real(p.name, support.K_INPUT, p.start, p.unit, p.description)
        for p in ports.WINCH_OUTPUTS:
            table.add_real(p.name, support.K_OUTPUT, 0.0, p.unit, p.description)
        self._groups = ports.WINCH_PARAMETER_GROUPS
        self._slots = support.parameter_slots(self._groups)
        for slot in self._slots:
            table.add_parameter(slot, self._can_set_parameters)
        self._unit = None
        self._t0 = 0.0
        self.package_origin = pkg.origin
        self._log_handler = pkg.log_handler
        if not pkg.have_numba:
            self.log(f"{self.LABEL}: {NO_NUMBA_WARNING}", support.Fmi2Status.warning)

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None) -> None:
        self._t0 = float(start_time)

    def _build_unit(self) -> None:
        records = support.build_records(
            self._groups, self._table.param_slots, self._table.parameter_values()
        )
        unit = self._pkg.winch.WinchUnit(records["winch"])
        unit.reset(self._t0)
        self._unit = unit
        self._params_changed = False

    def _refresh(self) -> None:
        if self._failed is not None:
            return
        try:
            if self._unit is None or (self._params_changed and not self._initialized):
                self._build_unit()
            r = self._real
            r[self.OUTPUTS_START : self.OUTPUTS_END] = self._unit.outputs(r[0]).tolist()
        except Exception as exc:  # invalid parameters: reported, never raised
            self._fail(f"invalid parameters: {exc}")

    def _advance(self, current_time: float, step_size: float) -> None:
        r = self._real
        row = self._unit.step(step_size, r[0 : self.N_INPUTS])
        r[self.OUTPUTS_START : self.OUTPUTS_END] = row.tolist()

    def get_real(self, vrs: list[int]) -> list[float]:
        if self._unit is None and self._failed is None:
            self._refresh()
        return self._values(vrs)

    def _unit_state(self) -> dict[str, Any]:
        unit = None
        if self._unit is not None:
            st, t_ns = self._unit.get_state()
            unit = {"state": st, "time_ns": int(t_ns)}
        return {"unit": unit, "t0": self._t0}

    def _restore_unit(self, state: dict[str, Any]) -> None:
        self._t0 = state["t0"]
        if state["unit"] is not None:
            if self._unit is None:
                self._build_unit()
            u = state["unit"]
            self._unit.set_state((u["state"], u["time_ns"]))
