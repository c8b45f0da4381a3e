"""FMI 2.0 co-simulation slave ``SparPlatform``: a thin adapter over the Cummins model
(:class:`platform_unit.cummins.CumminsModel`).

Ports (MODEL.md section 3): inputs ``tether_force.x/y/z`` [N] (force on the platform at
the exit point, held over a step); outputs ``exit_point.x/y/z`` [m],
``exit_point.vx/vy/vz`` [m/s], ``platform.<dof>`` (surge, sway, heave [m]; roll, pitch,
yaw [rad]), ``platform.<dof>_rate``, ``wave.elevation`` [m] and
``wave.excitation.<dof>`` [N, N m]. The platform is an admittance: no output depends on
the inputs of the same instant (no direct feedthrough).

Parameters: every field of the platform and wave records, named by scenario key
(``platform.internal_step_s``, ``waves.significant_height_m``, ``waves.seed``...), plus
``simulation.duration_s``, the length of the wave record when ``waves.record_length_s`` is
null (the stop time is not used, so the realisation equals the in-process one given the
same duration). ``platform.database`` null (empty string) = the database carried in the
FMU's resources. State get/set copies the full internal state (integrator, wave-series
position, inputs, outputs).

No physics here, no orchestrator import; see ``docs/fmus.md``.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from typing import Any

import numpy as np
import spar_platform_fmi_support as support

_BUNDLE_DIR = Path(__file__).resolve().parent / "spar_platform_bundle"
_FORCE_BUNDLED = os.environ.get("AWE_COSIM_FMU_FORCE_BUNDLED", "") == "1"
_PACKAGE, PACKAGE_ORIGIN = support.choose_package(
    _BUNDLE_DIR, "platform_unit", force_bundled=_FORCE_BUNDLED
)
_cummins = importlib.import_module(f"{_PACKAGE}.cummins")
#: Whether the numba kernel was already compiled by the host (else: in-memory compile).
NUMBA_WARM = support.guard_numba_cache(importlib.import_module(f"{_PACKAGE}.kernel"))
_params_mod = importlib.import_module(f"{_PACKAGE}.parameters")
_database = importlib.import_module(f"{_PACKAGE}.database")

PARAMETER_GROUPS = (
    ("platform", _params_mod.PlatformParameters),
    ("waves", _params_mod.WaveParameters),
)
TUPLE_LENGTHS = {"platform.mooring_damping": 6, "platform.mooring_mass": 6}
#: The records check these for >= 0 themselves; the bound makes the null sentinel safe.
EXTRA_META = {"platform.mooring_damping": {"min": 0.0}, "platform.mooring_mass": {"min": 0.0}}

DOF = ("surge", "sway", "heave", "roll", "pitch", "yaw")
_DOF_UNIT = ("m", "m", "m", "rad", "rad", "rad")
_FORCE_UNIT = ("N", "N", "N", "N m", "N m", "N m")

INPUTS = (
    ("tether_force.x", "N", "tether force on the platform at the exit point x, held over a step"),
    ("tether_force.y", "N", "tether force y"),
    ("tether_force.z", "N", "tether force z"),
)
#: Outputs in buffer order: exit point (3), its velocity (3), nu (6), nu_dot (6),
#: wave elevation (1), excitation (6).
OUTPUTS = (
    ("exit_point.x", "m", "tether exit point x (inertial)"),
    ("exit_point.y", "m", "tether exit point y"),
    ("exit_point.z", "m", "tether exit point z"),
    ("exit_point.vx", "m/s", "exit point velocity x"),
    ("exit_point.vy", "m/s", "exit point velocity y"),
    ("exit_point.vz", "m/s", "exit point velocity z"),
    *(
        (f"platform.{d}", u, f"platform {d} about/at the c.o.g.")
        for d, u in zip(DOF, _DOF_UNIT, strict=True)
    ),
    *(
        (f"platform.{d}_rate", f"{u}/s", f"platform {d} rate")
        for d, u in zip(DOF, _DOF_UNIT, strict=True)
    ),
    ("wave.elevation", "m", "wave elevation at the origin"),
    *(
        (f"wave.excitation.{d}", u, f"wave excitation force/moment, {d}")
        for d, u in zip(DOF, _FORCE_UNIT, strict=True)
    ),
)
#: No direct feedthrough (read by the build for the model description).
OUTPUT_DEPENDENCIES: dict[str, tuple[str, ...]] = {}

_N_IN = len(INPUTS)
_O0 = _N_IN
_O1 = _O0 + len(OUTPUTS)
_EXIT_VRS = list(range(_O0, _O0 + 6))  # exit point and velocity


def _resource_database() -> str | None:
    """The default database inside the FMU's resources (bundled package copy), if any."""
    manifest = _BUNDLE_DIR / support.MANIFEST_NAME
    if not manifest.is_file():
        return None
    import json

    alias = json.loads(manifest.read_text(encoding="utf-8"))["alias"]
    default = Path(_database.DEFAULT_DATABASE)
    rel = default.relative_to(Path(_database.__file__).resolve().parent)
    path = _BUNDLE_DIR / alias / rel
    return str(path) if path.is_file() else None


class SparPlatform(support.UnitSlave):
    """The moored spar (Cummins equation, waves, mooring) as an FMI 2.0 co-simulation slave."""

    author = "offshore-awe-cosim developers"
    description = "Moored spar buoy: Cummins equation, JONSWAP waves, linear mooring"
    version = "0.1.0"
    LABEL = "SparPlatform"
    N_INPUTS = _N_IN
    OUTPUTS_START, OUTPUTS_END = _O0, _O1

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        self._pending: Any = None  # outputs of the last step not yet copied (lazy)
        table = self._table
        for name, unit, doc in INPUTS:
            table.add_real(name, support.K_INPUT, 0.0, unit, doc)
        for name, unit, doc in OUTPUTS:
            table.add_real(name, support.K_OUTPUT, 0.0, unit, doc)
        self._slots = support.parameter_slots(PARAMETER_GROUPS, TUPLE_LENGTHS, EXTRA_META)
        for slot in self._slots:
            table.add_parameter(slot, self._can_set_parameters)
        self._vr_duration = table.add_real(
            "simulation.duration_s",
            support.K_PARAM,
            3600.0,
            "s",
            "length of the wave record when waves.record_length_s is null",
        )
        self._model = None
        self.package_origin = PACKAGE_ORIGIN

    # (no method may raise into pythonfmu: see support.UnitSlave)

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None) -> None:
        if start_time != 0.0:
            self._fail(f"the platform unit starts at t = 0 (got start time {start_time})")

    def _build_model(self) -> None:
        values = self._table.parameter_values()
        records = support.build_records(
            PARAMETER_GROUPS,
            self._table.param_slots[: len(self._slots)],
            values[: len(self._slots)],
        )
        params = records["platform"]
        if params.database is None:
            db = _resource_database()
            if db is not None:
                params = _params_mod.PlatformParameters(**{**params.__dict__, "database": db})
        duration = float(self._real[self._vr_duration])
        if not duration > 0.0:
            raise ValueError(f"simulation.duration_s = {duration}: expected a value > 0 s")
        self._model = _cummins.CumminsModel(params, records["waves"], duration_s=duration)
        self._params_changed = False

    def _write(self, out: Any) -> None:
        r = self._real
        r[_O0 : _O0 + 6] = self._model.exit_state.tolist()  # exit point, velocity (= out's)
        # the other outputs (motions, waves) are filled in when they are read
        self._pending = out

    def _write_rest(self) -> None:
        out, r = self._pending, self._real
        self._pending = None
        r[_O0 + 6 : _O0 + 18] = out._x[0:12].tolist()
        r[_O0 + 18] = float(out.wave_elevation)
        r[_O0 + 19 : _O1] = out.excitation.tolist()

    def _refresh(self) -> None:
        if self._failed is not None:
            return
        try:
            if self._model is None or (self._params_changed and not self._initialized):
                self._build_model()
            self._write(self._model.outputs())
        except Exception as exc:  # invalid parameters or database: reported, never raised
            self._fail(f"invalid parameters: {exc}")

    def _advance(self, step_size: float) -> None:
        r = self._real
        self._write(self._model.step(step_size, (r[0], r[1], r[2])))

    # ------------------------------------------------------------------ values
    def get_real(self, vrs: list[int]) -> list[float]:
        if vrs == _EXIT_VRS and self._initialized:  # the master's exchange
            return self._real[_O0 : _O0 + 6]
        if self._model is None and not self._initialized:
            self._refresh()
        if self._pending is not None and max(vrs) >= _O0 + 6:
            self._write_rest()
        return self._values(vrs)

    def _parameter_changed(self) -> None:
        self._params_changed = True
        self._model = None  # rebuilt when next needed

    # ------------------------------------------------------------------ state
    def _unit_state(self) -> dict[str, Any]:
        if self._pending is not None:
            self._write_rest()
        return {"model": None if self._model is None else self._model.get_state()}

    def _restore_unit(self, state: dict[str, Any]) -> None:
        self._pending = None
        if state["model"] is not None:
            if self._model is None:
                self._build_model()
            self._model.set_state(state["model"])


_ = np  # numpy is the platform unit's runtime dependency; imported here to fail early
