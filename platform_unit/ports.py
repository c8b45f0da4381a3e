"""The platform unit's ports, defined once: names, units, result-file columns and layout.

The coupling interface (docs/model.md, coupling interface) of the spar (``SparPlatform``): inputs
``tether_force.x/y/z`` [N] (force on the platform at the exit point, held over a step);
outputs ``exit_point.x/y/z`` [m], ``exit_point.vx/vy/vz`` [m/s], ``platform.<dof>`` and
``platform.<dof>_rate`` for the six DOF (surge, sway, heave [m]; roll, pitch, yaw [rad]),
``mooring.force.x/y/z`` [N] (the mooring lines' force on the platform, from the
still-water equilibrium) and ``wave.elevation`` [m] (docs/model.md); the FMU also has
``wave.excitation.<dof>`` [N, N m]. The platform is an admittance: no output depends on an
input of the same instant. The FMU slave script (``fmus/spar_platform_slave.py``), the
in-process slave (``orchestrator.units.builtin.PlatformSlave``) and the coupled result
files (``orchestrator.runs.coupled.PLATFORM_COLUMNS``) take their names from here.

Layout: both slaves keep their Real values in one vector, the inputs in :data:`INPUTS`
order followed by the outputs in :data:`FMU_OUTPUTS` order (the in-process slave stops
after :data:`OUTPUTS`). An index into that vector is also the FMU's value reference;
:data:`EXIT_OFFSET`, :data:`STATE_OFFSET`, :data:`MOORING_OFFSET`, :data:`WAVE_OFFSET` and
the slices name its parts: the exit state (``CumminsModel.exit_state``: exit point and
velocity), the state snapshot (nu = x[0:6], nu' = x[6:12] of the Cummins state vector), the
mooring force (``PlatformOutputs.mooring_force``) and the wave elevation.

Pure data and small functions: no FMI, no orchestrator.
"""

from __future__ import annotations

from typing import NamedTuple

from platform_unit.database import DOF_NAMES
from platform_unit.parameters import PlatformParameters, WaveParameters


class Port(NamedTuple):
    """One Real port of the unit.

    Attributes
    ----------
    name : str
        Port (FMI variable) name, e.g. ``tether_force.x``, ``platform.surge``.
    unit : str
        SI unit symbol (FMI ``unit`` attribute).
    description : str
        Short meaning (FMI ``description``, result-file header).
    column : str or None
        Column of a coupled result file (``surge_m``); None if not recorded.
    start : float
        Start value (inputs).
    """

    name: str
    unit: str
    description: str
    column: str | None = None
    start: float = 0.0


def column_name(name: str, unit: str) -> str:
    """Result-file column of a port: name and unit joined by ``_`` (the ``platform.``
    prefix dropped): ``platform.roll_rate`` [rad/s] -> ``roll_rate_rad_s``."""
    stem = name.removeprefix("platform.").replace(".", "_")
    return f"{stem}_{unit.replace('/', '_').replace(' ', '_')}"


def _recorded(name: str, unit: str, description: str) -> Port:
    return Port(name, unit, description, column_name(name, unit))


#: The six rigid-body DOF, in the order of the state vector and the hydro database.
DOF: tuple[str, ...] = tuple(DOF_NAMES)
#: Units of the DOF displacements; rates are per second.
DOF_UNITS: tuple[str, ...] = ("m", "m", "m", "rad", "rad", "rad")
#: Units of the generalised forces on the DOF.
DOF_FORCE_UNITS: tuple[str, ...] = ("N", "N", "N", "N m", "N m", "N m")

# ---------------------------------------------------------------------- inputs
#: Input ports: the tether force on the platform at the exit point (held over a step).
INPUTS: tuple[Port, ...] = (
    Port(
        "tether_force.x", "N", "tether force on the platform at the exit point x, held over a step"
    ),
    Port("tether_force.y", "N", "tether force y"),
    Port("tether_force.z", "N", "tether force z"),
)
TETHER_FORCE_PORTS: tuple[str, ...] = tuple(p.name for p in INPUTS)
N_INPUTS = len(INPUTS)

# ---------------------------------------------------------------------- outputs
#: The exit point and its velocity (the ports connected to the kite).
EXIT_OUTPUTS: tuple[Port, ...] = (
    _recorded("exit_point.x", "m", "tether exit point x (inertial)"),
    _recorded("exit_point.y", "m", "tether exit point y"),
    _recorded("exit_point.z", "m", "tether exit point z"),
    _recorded("exit_point.vx", "m/s", "exit point velocity x"),
    _recorded("exit_point.vy", "m/s", "exit point velocity y"),
    _recorded("exit_point.vz", "m/s", "exit point velocity z"),
)
EXIT_POINT_PORTS: tuple[str, ...] = tuple(p.name for p in EXIT_OUTPUTS)
#: The state snapshot: displacements nu (6), then velocities nu' (6).
MOTION_OUTPUTS: tuple[Port, ...] = (
    *(
        _recorded(f"platform.{d}", u, f"platform {d} about/at the c.o.g.")
        for d, u in zip(DOF, DOF_UNITS, strict=True)
    ),
    *(
        _recorded(f"platform.{d}_rate", f"{u}/s", f"platform {d} rate")
        for d, u in zip(DOF, DOF_UNITS, strict=True)
    ),
)
#: The mooring lines' force on the platform, as its change from the still-water
#: equilibrium: the first three rows of -(K_m nu + B_m nu') (the equivalent line inertia
#: M_m is not a force on the fairleads and is left out; docs/model.md, mooring).
MOORING_OUTPUTS: tuple[Port, ...] = tuple(
    _recorded(f"mooring.force.{a}", "N", f"mooring force on the platform {a} (from equilibrium)")
    for a in "xyz"
)
MOORING_FORCE_PORTS: tuple[str, ...] = tuple(p.name for p in MOORING_OUTPUTS)
WAVE_OUTPUT = _recorded("wave.elevation", "m", "wave elevation at the origin")
#: The outputs of the FMU and of the in-process slave, all recorded in a coupled run.
OUTPUTS: tuple[Port, ...] = (*EXIT_OUTPUTS, *MOTION_OUTPUTS, *MOORING_OUTPUTS, WAVE_OUTPUT)
#: Outputs of the FMU only (not recorded): the wave excitation on each DOF.
EXCITATION_OUTPUTS: tuple[Port, ...] = tuple(
    Port(f"wave.excitation.{d}", u, f"wave excitation force/moment, {d}")
    for d, u in zip(DOF, DOF_FORCE_UNITS, strict=True)
)
#: Every output of the FMU, in value-reference order.
FMU_OUTPUTS: tuple[Port, ...] = (*OUTPUTS, *EXCITATION_OUTPUTS)
#: Result-file column -> port, for the recorded outputs (in output order).
COLUMNS: dict[str, Port] = {p.column: p for p in OUTPUTS}

#: No direct feedthrough (an admittance): output -> inputs it depends on.
OUTPUT_DEPENDENCIES: dict[str, tuple[str, ...]] = {}

# ---------------------------------------------------------------------- layout
#: Position of each port (inputs, then FMU outputs) in the value vector = FMU value
#: reference.
VALUE_INDEX: dict[str, int] = {p.name: i for i, p in enumerate((*INPUTS, *FMU_OUTPUTS))}
N_EXIT = len(EXIT_OUTPUTS)
N_STATE = len(MOTION_OUTPUTS)
N_MOORING = len(MOORING_OUTPUTS)
#: Offsets in the value vector: exit state (6), state snapshot nu, nu' (12), mooring
#: force (3), wave elevation (1), excitation (6, FMU only).
EXIT_OFFSET = VALUE_INDEX[EXIT_OUTPUTS[0].name]
STATE_OFFSET = VALUE_INDEX[MOTION_OUTPUTS[0].name]
MOORING_OFFSET = VALUE_INDEX[MOORING_OUTPUTS[0].name]
WAVE_OFFSET = VALUE_INDEX[WAVE_OUTPUT.name]
EXCITATION_OFFSET = VALUE_INDEX[EXCITATION_OUTPUTS[0].name]
FORCE_VALUES = slice(0, N_INPUTS)
EXIT_VALUES = slice(EXIT_OFFSET, EXIT_OFFSET + N_EXIT)
STATE_VALUES = slice(STATE_OFFSET, STATE_OFFSET + N_STATE)
MOORING_VALUES = slice(MOORING_OFFSET, MOORING_OFFSET + N_MOORING)
EXCITATION_VALUES = slice(EXCITATION_OFFSET, EXCITATION_OFFSET + len(EXCITATION_OUTPUTS))
#: Number of values of the in-process slave (inputs and :data:`OUTPUTS`) and of the
#: FMU's Real inputs and outputs.
N_VALUES = N_INPUTS + len(OUTPUTS)
N_FMU_VALUES = N_INPUTS + len(FMU_OUTPUTS)

# ---------------------------------------------------------------------- parameters
#: FMU parameter groups: (scenario key = FMI name prefix, record type). Every field of a
#: record is one parameter ``<key>.<field>`` (``waves.significant_height_m``).
PARAMETER_GROUPS: tuple[tuple[str, type], ...] = (
    ("platform", PlatformParameters),
    ("waves", WaveParameters),
)
#: Lengths of the variable-length tuple parameters (one element per DOF).
PARAMETER_TUPLE_LENGTHS: dict[str, int] = {
    "platform.mooring_damping": len(DOF),
    "platform.mooring_mass": len(DOF),
}
#: FMU parameters outside the records: the run's length (the FMU does not use the stop
#: time). The sea does not depend on it (the wave record is ``waves.record_length_s`` or
#: the fixed default, :func:`platform_unit.waves.record_length`); a run longer than the
#: record is warned about.
DURATION_PARAMETER = Port(
    "simulation.duration_s",
    "s",
    "run length; the waves do not depend on it (the record is waves.record_length_s, "
    "else 7200 s); a longer run repeats the record, with a warning",
    start=3600.0,
)


def port(name: str) -> Port:
    """The input or output port called ``name`` (FMU outputs included).

    Raises
    ------
    KeyError
        No such port.
    """
    i = VALUE_INDEX[name]
    return INPUTS[i] if i < N_INPUTS else FMU_OUTPUTS[i - N_INPUTS]


assert (EXIT_OFFSET, STATE_OFFSET, WAVE_OFFSET) == (N_INPUTS, N_INPUTS + N_EXIT, N_VALUES - 1)
assert MOORING_OFFSET == STATE_OFFSET + N_STATE and MOORING_VALUES.stop == WAVE_OFFSET
assert EXCITATION_OFFSET == N_VALUES

__all__ = [
    "COLUMNS",
    "DOF",
    "DOF_FORCE_UNITS",
    "DOF_UNITS",
    "DURATION_PARAMETER",
    "EXCITATION_OFFSET",
    "EXCITATION_OUTPUTS",
    "EXCITATION_VALUES",
    "EXIT_OFFSET",
    "EXIT_OUTPUTS",
    "EXIT_POINT_PORTS",
    "EXIT_VALUES",
    "FMU_OUTPUTS",
    "FORCE_VALUES",
    "INPUTS",
    "MOORING_FORCE_PORTS",
    "MOORING_OFFSET",
    "MOORING_OUTPUTS",
    "MOORING_VALUES",
    "MOTION_OUTPUTS",
    "N_EXIT",
    "N_FMU_VALUES",
    "N_INPUTS",
    "N_MOORING",
    "N_STATE",
    "N_VALUES",
    "OUTPUTS",
    "OUTPUT_DEPENDENCIES",
    "PARAMETER_GROUPS",
    "PARAMETER_TUPLE_LENGTHS",
    "STATE_OFFSET",
    "STATE_VALUES",
    "TETHER_FORCE_PORTS",
    "VALUE_INDEX",
    "WAVE_OFFSET",
    "WAVE_OUTPUT",
    "Port",
    "column_name",
    "port",
]
