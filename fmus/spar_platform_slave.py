"""FMI 2.0 co-simulation slave ``SparPlatform``: a thin adapter over the Cummins model
(:class:`platform_unit.cummins.CumminsModel`).

Ports (docs/model.md, ports): inputs ``tether_force.x/y/z`` [N] (force on the platform at
the exit point, held over a step); outputs ``exit_point.x/y/z`` [m],
``exit_point.vx/vy/vz`` [m/s], ``platform.<dof>`` (surge, sway, heave [m]; roll, pitch,
yaw [rad]), ``platform.<dof>_rate``, ``mooring.force.x/y/z`` [N] (the mooring lines'
force on the platform from the still-water equilibrium, -(K_m nu + B_m nu') without the
equivalent line inertia), ``wave.elevation`` [m] and
``wave.excitation.<dof>`` [N, N m]. The platform is an admittance: no output depends on
the inputs of the same instant (no direct feedthrough). Names, units and the output
layout come from :mod:`platform_unit.ports`.

Parameters: every field of the platform and wave records, named by scenario key
(``platform.internal_step_s``, ``waves.significant_height_m``, ``waves.seed``...), plus
``simulation.duration_s``, the run's length: the sea does not depend on it (the wave
record is ``waves.record_length_s`` or the fixed default of
:func:`platform_unit.waves.record_length`, so the realisation equals the in-process one
whatever the duration); a run longer than the record is warned about (the sea repeats).
``platform.database`` null (empty string) = the database carried in the
FMU's resources. The physics is that of the in-process unit, viscous drag included
(``platform.viscous_drag``, ``platform.hull_drag_coefficient``, ... are parameters too).
State get/set copies the full internal state (integrator, wave-series position, inputs,
outputs). The platform advances in whole internal steps (``platform.internal_step_s``): a
communication step that is not a multiple of it gives one warning, and the outputs are
those of the last internal step at or before each communication point (no drift).

No physics here, no orchestrator import; see ``docs/fmus.md``.
"""

from __future__ import annotations

import functools
import importlib
import math
import os
import types
from pathlib import Path
from typing import Any, NamedTuple

import spar_platform_fmi_support as support

_BUNDLE_DIR = Path(__file__).resolve().parent / "spar_platform_bundle"

#: What the platform package needs at run time: import name -> what to install (numba is
#: optional: without it the kernel runs as interpreted Python, with one warning).
REQUIREMENTS = {"numpy": "numpy>=1.24", "scipy": "scipy>=1.10"}

#: The warning of an instance when numba is not installed.
NO_NUMBA_WARNING = (
    "numba is not installed: the platform's kernel runs as interpreted Python (slower, "
    "same results to round-off); for full speed: python -m pip install 'numba>=0.59'"
)

#: Largest distance of a communication point from the internal-step grid still taken as
#: on it, in internal steps (host clocks accumulate round-off).
GRID_TOLERANCE = 1e-6

#: The records check these for >= 0 themselves; the bound makes the null sentinel safe.
EXTRA_META = {"platform.mooring_damping": {"min": 0.0}, "platform.mooring_mass": {"min": 0.0}}


class Package(NamedTuple):
    """The physics package this slave runs on (see :func:`package`)."""

    #: Module name it was imported under: ``platform_unit`` or the bundled copy's alias.
    name: str
    #: ``"installed"`` or ``"bundled"``.
    origin: str
    #: Whether numba is installed (else the kernels run as interpreted Python).
    have_numba: bool
    #: Routes the package's log records to the FMI logger of the slave in a call.
    log_handler: Any
    #: Whether the numba kernel was already compiled by the host (else: in-memory compile).
    numba_warm: bool
    #: Its ``cummins`` module (:class:`CumminsModel`).
    cummins: types.ModuleType
    #: Its ``parameters`` module (the records).
    parameters: types.ModuleType
    #: Its ``database`` module (the default hydrodynamic database).
    database: types.ModuleType
    #: Its ``ports`` module: names, units, layout, parameter groups, output dependencies.
    ports: types.ModuleType


@functools.cache
def package() -> Package:
    """Choose, import and guard the platform package, once per process (on first use).

    Prefers the installed ``platform_unit`` when it is identical to the FMU's bundled
    copy, else imports the bundled copy under its alias (``support.choose_package``);
    ``AWE_COSIM_FMU_FORCE_BUNDLED=1`` (read here, at the first call) forces the bundled
    copy. Then keeps numba's on-disk cache out of the FMU calls
    (``support.guard_numba_cache``). Called when a slave is instantiated and when a
    module attribute below is read.
    """
    missing = support.missing_requirements(REQUIREMENTS)
    if missing:
        raise ImportError(support.missing_message("SparPlatform", missing))
    force = os.environ.get("AWE_COSIM_FMU_FORCE_BUNDLED", "") == "1"
    name, origin = support.choose_package(_BUNDLE_DIR, "platform_unit", force_bundled=force)
    try:
        cummins = importlib.import_module(f"{name}.cummins")
        database = importlib.import_module(f"{name}.database")
    except ModuleNotFoundError as exc:  # a dependency REQUIREMENTS does not list
        message = support.missing_message("SparPlatform", [exc.name or str(exc)])
        raise ImportError(message) from None
    have_numba = importlib.import_module(f"{name}._jit").HAVE_NUMBA
    warm = support.guard_numba_cache(importlib.import_module(f"{name}.kernel"))
    parameters = importlib.import_module(f"{name}.parameters")
    ports = importlib.import_module(f"{name}.ports")
    handler = support.route_package_logs(name)
    return Package(name, origin, have_numba, handler, warm, cummins, parameters, database, ports)


def output_dependencies() -> dict[str, tuple[str, ...]]:
    """Output name -> the inputs it depends on directly, read by the build for the model
    description: none (no direct feedthrough)."""
    return dict(package().ports.OUTPUT_DEPENDENCIES)


#: Module attributes computed on first access (:func:`package`): name -> getter.
_LAZY = {
    # "installed" or "bundled"
    "PACKAGE_ORIGIN": lambda p: p.origin,
    # whether the numba kernel was already compiled by the host
    "NUMBA_WARM": lambda p: p.numba_warm,
    # parameter groups: (scenario key, record type), and the variable tuple lengths
    "PARAMETER_GROUPS": lambda p: p.ports.PARAMETER_GROUPS,
    "TUPLE_LENGTHS": lambda p: p.ports.PARAMETER_TUPLE_LENGTHS,
    # input ports (name, unit, description, column, start): the tether force
    "INPUTS": lambda p: p.ports.INPUTS,
    # outputs in value-reference order: exit point (3), its velocity (3), nu (6),
    # nu_dot (6), mooring force (3), wave elevation (1), excitation (6)
    "OUTPUTS": lambda p: p.ports.FMU_OUTPUTS,
    # no direct feedthrough (see output_dependencies)
    "OUTPUT_DEPENDENCIES": lambda p: p.ports.OUTPUT_DEPENDENCIES,
}


def __getattr__(name: str) -> Any:
    """``PACKAGE_ORIGIN``, ``NUMBA_WARM``, ``PARAMETER_GROUPS``, ``TUPLE_LENGTHS``,
    ``INPUTS``, ``OUTPUTS`` and ``OUTPUT_DEPENDENCIES``, from :func:`package` (nothing is
    imported at import time)."""
    getter = _LAZY.get(name)
    if getter is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getter(package())


def _resource_database() -> str | None:
    """The default database inside the FMU's resources (bundled package copy), if any."""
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


class SparPlatform(support.UnitSlave):
    """The moored spar (Cummins equation, waves, mooring) as an FMI 2.0 co-simulation slave."""

    author = "offshore-awe-cosim developers"
    description = (
        "Moored spar buoy: Cummins equation, quadratic viscous drag, JONSWAP waves, linear mooring"
    )
    version = "0.1.0"
    LABEL = "SparPlatform"

    def __init__(self, **kwargs: Any):
        pkg = package()  # the first instance chooses and imports the package
        ports = pkg.ports
        self._pkg = pkg
        # the layout of the value references (read by support.UnitSlave): inputs, then
        # the outputs in FMU order
        self.N_INPUTS = ports.N_INPUTS
        self.OUTPUTS_START = ports.N_INPUTS
        self.OUTPUTS_END = ports.N_INPUTS + len(ports.FMU_OUTPUTS)
        self._exit = ports.EXIT_VALUES  # exit point and velocity
        self._exit_vrs = list(range(self._exit.start, self._exit.stop))
        self._state = ports.STATE_VALUES  # nu, nu_dot
        self._n_state = ports.N_STATE
        self._mooring = ports.MOORING_VALUES  # the mooring force
        self._wave = ports.WAVE_OFFSET
        self._excitation = ports.EXCITATION_VALUES
        super().__init__(**kwargs)
        self._pending: Any = None  # outputs of the last step not yet copied (lazy)
        table = self._table
        for p in ports.INPUTS:
            table.add_real(p.name, support.K_INPUT, p.start, p.unit, p.description)
        for p in ports.FMU_OUTPUTS:
            table.add_real(p.name, support.K_OUTPUT, 0.0, p.unit, p.description)
        self._slots = support.parameter_slots(
            ports.PARAMETER_GROUPS, ports.PARAMETER_TUPLE_LENGTHS, EXTRA_META
        )
        for slot in self._slots:
            table.add_parameter(slot, self._can_set_parameters)
        duration = ports.DURATION_PARAMETER
        self._vr_duration = table.add_real(
            duration.name, support.K_PARAM, duration.start, duration.unit, duration.description
        )
        self._model = None
        self._k = 0  # internal steps done since t = 0
        self._off_grid_reported = False
        self.package_origin = pkg.origin
        self._log_handler = pkg.log_handler
        if not pkg.have_numba:
            self.log(f"{self.LABEL}: {NO_NUMBA_WARNING}", support.Fmi2Status.warning)

    # (no method may raise into pythonfmu: see support.UnitSlave)

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None) -> None:
        if start_time != 0.0:
            self._fail(f"the platform unit starts at t = 0 (got start time {start_time})")

    def _build_model(self) -> None:
        values = self._table.parameter_values()
        records = support.build_records(
            self._pkg.ports.PARAMETER_GROUPS,
            self._table.param_slots[: len(self._slots)],
            values[: len(self._slots)],
        )
        params = records["platform"]
        if getattr(params, "mooring", "linear") != "linear":
            raise ValueError(
                f"platform.mooring = {params.mooring!r}: this FMU has the linear mooring; "
                "the MoorDyn lines are a unit of their own (the MooringLines FMU)"
            )
        if params.database is None:
            db = _resource_database()
            if db is not None:
                params = self._pkg.parameters.PlatformParameters(
                    **{**params.__dict__, "database": db}
                )
        duration = float(self._real[self._vr_duration])
        if not duration > 0.0:
            raise ValueError(f"simulation.duration_s = {duration}: expected a value > 0 s")
        with self._logs_to_fmi():
            model = self._pkg.cummins.CumminsModel(params, records["waves"])
        record = model.waves.duration_s
        if records["waves"].enabled and duration > record:
            self.log(
                f"{self.LABEL}: the run ({duration:g} s) is longer than its wave record "
                f"({record:g} s): the sea state repeats every {record:g} s (set "
                "waves.record_length_s for a longer record)",
                support.Fmi2Status.warning,
            )
        self._model = model
        self._k = 0
        self._params_changed = False

    def _write(self, out: Any) -> None:
        r = self._real
        r[self._exit] = self._model.exit_state.tolist()  # exit point, velocity (= out's)
        # the other outputs (motions, waves) are filled in when they are read
        self._pending = out

    def _write_rest(self) -> None:
        out, r = self._pending, self._real
        self._pending = None
        r[self._state] = out._x[0 : self._n_state].tolist()
        r[self._mooring] = out.mooring_force.tolist()
        r[self._wave] = float(out.wave_elevation)
        r[self._excitation] = out.excitation.tolist()

    def _refresh(self) -> None:
        if self._failed is not None:
            return
        try:
            if self._model is None or (self._params_changed and not self._initialized):
                self._build_model()
            self._write(self._model.outputs())
        except Exception as exc:  # invalid parameters or database: reported, never raised
            self._fail(f"invalid parameters: {exc}")

    def _advance(self, current_time: float, step_size: float) -> None:
        """Advance to the communication point ``current_time + step_size`` in whole
        internal steps: on the internal-step grid exactly (the step is passed on as
        given); off it (a step that is not a multiple of the internal step), to the last
        internal step at or before the point, with one warning: no drift, the outputs lag
        the point by less than an internal step."""
        model = self._model
        ahead = (current_time + step_size) / model.dt - self._k
        n = round(ahead)
        on_grid = abs(ahead - n) <= GRID_TOLERANCE
        if not on_grid:
            n = math.floor(ahead)
        # the step as given when it is n internal steps (the master's case: bit for bit as
        # in process), else exactly n internal steps
        h = step_size if abs(step_size / model.dt - n) <= GRID_TOLERANCE else n * model.dt
        if not on_grid or h != step_size:
            if not self._off_grid_reported:
                self._off_grid_reported = True
                self.log(
                    f"{self.LABEL}: communication step {step_size:.6g} s at t = "
                    f"{current_time:.6g} s is not a multiple of the internal step "
                    f"{model.dt:.6g} s (platform.internal_step_s): the platform advances in "
                    "whole internal steps and its outputs are those of the last internal step "
                    "at or before each communication point",
                    support.Fmi2Status.warning,
                )
        if n < 1:
            return  # the point is before the next internal step: the outputs hold
        r = self._real
        self._k += n
        self._write(model.step(h, (r[0], r[1], r[2])))

    # ------------------------------------------------------------------ values
    def get_real(self, vrs: list[int]) -> list[float]:
        if vrs == self._exit_vrs and self._initialized:  # the master's exchange
            return self._real[self._exit]
        if self._model is None and not self._initialized:
            self._refresh()
        if self._pending is not None and max(vrs) >= self._state.start:
            self._write_rest()
        return self._values(vrs)

    def _parameter_changed(self) -> None:
        self._params_changed = True
        self._model = None  # rebuilt when next needed

    # ------------------------------------------------------------------ state
    def _unit_state(self) -> dict[str, Any]:
        if self._pending is not None:
            self._write_rest()
        return {
            "model": None if self._model is None else self._model.get_state(),
            "k": self._k,
            "off_grid_reported": self._off_grid_reported,
        }

    def _restore_unit(self, state: dict[str, Any]) -> None:
        self._pending = None
        if state["model"] is not None:
            if self._model is None:
                self._build_model()
            self._model.set_state(state["model"])
        self._k = int(state["k"])
        self._off_grid_reported = bool(state["off_grid_reported"])
