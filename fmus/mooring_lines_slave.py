"""FMI 2.0 co-simulation slave ``MooringLines``: a thin adapter over the MoorDyn lines
(:class:`platform_unit.moordyn_mooring.MoorDynMooring`, the ``mooring`` extra).

Ports (those of the in-process unit, :mod:`platform_unit.moordyn_mooring`): inputs
``platform.<dof>`` (surge, sway, heave [m]; roll, pitch, yaw [rad]) and
``platform.<dof>_rate``, the platform's pose and velocity about the still-water
equilibrium at the step start (MoorDyn moves the fairleads linearly from them over the
step); outputs ``mooring.force.x/y/z`` [N] and ``mooring.moment.x/y/z`` [N m] (the lines'
force and moment on the platform about the c.o.g. from the still-water equilibrium) and
``mooring.tension.<i>`` [N] (the fairlead tensions). No direct feedthrough.

Parameters: every field of the MoorDyn settings record, named by scenario key
(``mooring.segments``, ``mooring.dt_s``, ...). The lines are the design of the database
carried in the FMU (the committed default platform's). The inputs' values at
initialisation are the pose and velocity of the lines' initial condition. State get/set
copies MoorDyn's serialised system and the outputs.

No physics here, no orchestrator import; see ``docs/fmus.md``.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import os
import types
from pathlib import Path
from typing import Any, NamedTuple

import mooring_lines_fmi_support as support

_BUNDLE_DIR = Path(__file__).resolve().parent / "mooring_lines_bundle"

#: What the lines need at run time: import name -> what to install.
REQUIREMENTS = {"numpy": "numpy>=1.24", "moordyn": "moordyn>=2.3"}


class Package(NamedTuple):
    """The physics package this slave runs on (see :func:`package`)."""

    name: str
    origin: str
    log_handler: Any
    moordyn_mooring: types.ModuleType
    database: types.ModuleType


@functools.cache
def package() -> Package:
    """Choose and import the platform package (its MoorDyn module), once per process."""
    missing = support.missing_requirements(REQUIREMENTS)
    if missing:
        raise ImportError(support.missing_message("MooringLines", missing))
    force = os.environ.get("AWE_COSIM_FMU_FORCE_BUNDLED", "") == "1"
    name, origin = support.choose_package(_BUNDLE_DIR, "platform_unit", force_bundled=force)
    try:
        lines = importlib.import_module(f"{name}.moordyn_mooring")
        database = importlib.import_module(f"{name}.database")
    except ModuleNotFoundError as exc:  # a dependency REQUIREMENTS does not list
        raise ImportError(support.missing_message("MooringLines", [exc.name or str(exc)])) from None
    handler = support.route_package_logs(name)
    return Package(name, origin, handler, lines, database)


def output_dependencies() -> dict[str, tuple[str, ...]]:
    """Output name -> the inputs it depends on directly (none: no feedthrough)."""
    return {}


def _database_path() -> str | None:
    """The default database of the package copy in use (None: the installed default)."""
    manifest = _BUNDLE_DIR / support.MANIFEST_NAME
    if not manifest.is_file():
        return None
    import json

    alias = json.loads(manifest.read_text(encoding="utf-8"))["alias"]
    database = package().database
    default = Path(database.DEFAULT_DATABASE)
    rel = default.relative_to(Path(database.__file__).resolve().parent)
    path = _BUNDLE_DIR / alias / rel
    return str(path) if path.is_file() else None


class MooringLines(support.UnitSlave):
    """The spar's four chains in MoorDyn v2 as an FMI 2.0 slave."""

    author = "offshore-awe-cosim developers"
    description = "Mooring lines of the spar buoy: four studless chains in MoorDyn v2"
    version = "0.1.0"
    LABEL = "MooringLines"

    def __init__(self, **kwargs: Any):
        pkg = package()
        lines = pkg.moordyn_mooring
        self._pkg = pkg
        n_lines = len(lines.LINE_HEADINGS_DEG)
        outputs = (*lines.FORCE_OUTPUTS, *lines.tension_outputs(n_lines))
        self.N_INPUTS = len(lines.INPUTS)
        self.OUTPUTS_START = self.N_INPUTS
        self.OUTPUTS_END = self.N_INPUTS + len(outputs)
        super().__init__(**kwargs)
        table = self._table
        for p in lines.INPUTS:
            table.add_real(p.name, support.K_INPUT, 0.0, p.unit, p.description)
        for p in outputs:
            table.add_real(p.name, support.K_OUTPUT, 0.0, p.unit, p.description)
        self._groups = [("mooring", lines.MoorDynSettings)]
        self._slots = support.parameter_slots(self._groups)
        for slot in self._slots:
            table.add_parameter(slot, self._can_set_parameters)
        self._unit = None
        self.package_origin = pkg.origin
        self._log_handler = pkg.log_handler

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None) -> None:
        if float(start_time) != 0.0:
            self._fail(f"start time {start_time} s: the mooring lines start at t = 0")

    def _close(self) -> None:
        if self._unit is not None:
            self._unit.close()
            self._unit = None

    def _build_unit(self) -> None:
        self._close()
        lines, r = self._pkg.moordyn_mooring, self._real
        records = support.build_records(
            self._groups, self._table.param_slots, self._table.parameter_values()
        )
        db = self._pkg.database.load_database(_database_path())
        unit = lines.MoorDynMooring(lines.MooringDesign.from_database(db), records["mooring"])
        try:
            unit.start(r[0:6], r[6 : self.N_INPUTS])
        except Exception:
            unit.close()
            raise
        self._unit = unit
        self._params_changed = False

    def _write(self) -> None:
        self._real[self.OUTPUTS_START : self.OUTPUTS_END] = self._unit.output_values().tolist()

    def _refresh(self) -> None:
        if self._failed is not None:
            return
        try:
            if self._unit is None or (self._params_changed and not self._initialized):
                self._build_unit()
            self._write()
        except Exception as exc:  # invalid parameters, a failed initial condition
            self._fail(f"invalid parameters: {exc}")

    def _advance(self, current_time: float, step_size: float) -> None:
        r = self._real
        self._unit.step(current_time, step_size, r[0:6], r[6 : self.N_INPUTS])
        self._write()

    def get_real(self, vrs: list[int]) -> list[float]:
        if self._unit is None and self._failed is None and self._initialized:
            self._refresh()
        return self._values(vrs)

    def _parameter_changed(self) -> None:
        self._params_changed = True

    def _unit_state(self) -> dict[str, Any]:
        import numpy as np

        if self._unit is None:
            return {"unit": None}
        data, t, force, tensions = self._unit.get_state()
        return {
            "unit": {
                "data": np.frombuffer(data, dtype=np.uint8).copy(),
                "time_s": float(t),
                "force": np.asarray(force, dtype=float),
                "tensions": np.asarray(tensions, dtype=float),
            }
        }

    def _restore_unit(self, state: dict[str, Any]) -> None:
        u = state["unit"]
        if u is None:
            return
        if self._unit is None:
            self._build_unit()
        self._unit.set_state((bytes(u["data"]), u["time_s"], u["force"], u["tensions"]))

    def terminate(self) -> None:
        self._close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # (never raise from a finaliser)
            self._close()
