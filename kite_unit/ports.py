"""The kite unit's ports, defined once: names, units, result-file columns and layout.

The coupling interface (docs/model.md, coupling interface) of the kite (``AWEKite``): inputs
``exit_point.x/y/z`` [m] and ``exit_point.vx/vy/vz`` [m/s]; outputs one port per column
of the unit's output row (docs/model.md, kite outputs), the tether force on the platform among them;
the FMU parameters are the fields of the parameter records of :data:`PARAMETER_GROUPS`.
The FMU slave script (``fmus/awe_kite_slave.py``), the in-process slave
(``orchestrator.units.builtin.KiteSlave``) and the result files all take their names
from here.

Layout: both slaves keep their Real values in one vector, the inputs in :data:`INPUTS`
order followed by the output row in :data:`OUTPUT_COLUMNS` order. An index into that
vector is also the FMU's value reference; :data:`FORCE_OFFSET` and the slices below name
the parts of it.

Pure data and small functions: no FMI, no orchestrator, no numba (importable anywhere).
"""

from __future__ import annotations

from typing import NamedTuple

from kite_unit.parameters import (
    ControllerParameters,
    KiteParameters,
    PlannerParameters,
    WinchParameters,
)


class Port(NamedTuple):
    """One Real port of the unit.

    Attributes
    ----------
    name : str
        Port (FMI variable) name, e.g. ``exit_point.x``, ``kite.theta``.
    unit : str or None
        SI unit symbol (FMI ``unit`` attribute); None for a dimensionless value.
    description : str
        Short meaning (FMI ``description``, result-file header).
    column : str or None
        Result-file column name (``theta_rad``); None for an input.
    start : float
        Start value (inputs).
    """

    name: str
    unit: str | None
    description: str
    column: str | None = None
    start: float = 0.0


# ---------------------------------------------------------------------- inputs
#: Input ports, in value-vector order: exit point (3) and its velocity (3).
INPUTS: tuple[Port, ...] = (
    Port("exit_point.x", "m", "tether exit point x (inertial)", start=0.0),
    Port("exit_point.y", "m", "tether exit point y (inertial)", start=0.0),
    Port("exit_point.z", "m", "tether exit point z (inertial)", start=7.8475),
    Port("exit_point.vx", "m/s", "tether exit point velocity x, held over a step", start=0.0),
    Port("exit_point.vy", "m/s", "tether exit point velocity y, held over a step", start=0.0),
    Port("exit_point.vz", "m/s", "tether exit point velocity z, held over a step", start=0.0),
)
#: Names of the input ports (the exit point, then its velocity).
EXIT_POINT_PORTS: tuple[str, ...] = tuple(p.name for p in INPUTS)
#: Number of inputs = offset of the output row in the value vector.
N_INPUTS = len(INPUTS)
#: The exit-point position and velocity in the value vector (and in :data:`INPUTS`).
EXIT_POSITION = slice(0, 3)
EXIT_VELOCITY = slice(3, 6)

# ---------------------------------------------------------------------- output row
#: Names (with units) of the columns of an output row, in order.
OUTPUT_COLUMNS: tuple[str, ...] = (
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "r_m",
    "theta_rad",
    "phi_rad",
    "r_dot_m_s",
    "theta_dot_rad_s",
    "phi_dot_rad_s",
    "speed_m_s",
    "gamma_rad",
    "gamma_ref_rad",
    "delta_m",
    "active_target",
    "target_theta_rad",
    "target_phi_rad",
    "span_rad",
    "tether_force_N",
    "tether_force_x_N",
    "tether_force_y_N",
    "tether_force_z_N",
    "apparent_wind_m_s",
    "figure_eights",
    "mean_speed_m_s",
)
#: The columns that depend on the exit point (dynamics.tether_force_packed's values).
FORCE_COLUMNS = ("tether_force_N", "tether_force_x_N", "tether_force_y_N", "tether_force_z_N")

#: Human-readable meaning of each output column (for the docs and file headers).
OUTPUT_DOCS: dict[str, str] = {
    "t_s": "time",
    "x_m": "kite position x (inertial, origin at the platform c.o.g. at rest)",
    "y_m": "kite position y",
    "z_m": "kite position z",
    "vx_m_s": "kite velocity x",
    "vy_m_s": "kite velocity y",
    "vz_m_s": "kite velocity z",
    "r_m": "distance of the kite from the inertial origin O_W",
    "theta_rad": "elevation theta about O_W",
    "phi_rad": "azimuth phi about O_W (0 = downwind)",
    "r_dot_m_s": "rate of r",
    "theta_dot_rad_s": "rate of theta",
    "phi_dot_rad_s": "rate of phi",
    "speed_m_s": "kite speed |v|",
    "gamma_rad": "velocity angle gamma at the last controller sample (0 = up, +pi/2 = +phi)",
    "gamma_ref_rad": "reference velocity angle gamma_ref at the last controller sample",
    "delta_m": "steering input delta (held between samples)",
    "active_target": "active target point: +1 = P+, -1 = P-",
    "target_theta_rad": "elevation of the active target",
    "target_phi_rad": "azimuth of the active target",
    "span_rad": "azimuth span Delta_phi between the targets (planner)",
    "tether_force_N": "tether force magnitude F_t",
    "tether_force_x_N": "tether force on the platform at the exit point, x",
    "tether_force_y_N": "tether force on the platform at the exit point, y",
    "tether_force_z_N": "tether force on the platform at the exit point, z",
    "apparent_wind_m_s": "apparent wind speed |W - v|",
    "figure_eights": "completed figure-eights (azimuth zero up-crossings after the first)",
    "mean_speed_m_s": "mean kite speed over the last completed figure-eight (planner estimate)",
}

#: Position of each column in the output row.
COLUMN_INDEX: dict[str, int] = {name: i for i, name in enumerate(OUTPUT_COLUMNS)}

# Unit suffixes of the column names, longest first ("speed_m_s" must not match "_s").
_SUFFIX_UNITS = (
    ("_rad_s", "rad/s"),
    ("_m_s", "m/s"),
    ("_rad", "rad"),
    ("_N", "N"),
    ("_m", "m"),
    ("_s", "s"),
)
_SPECIAL_PORTS = {
    "t_s": "kite.time",
    "tether_force_N": "tether_force.magnitude",
    "tether_force_x_N": "tether_force.x",
    "tether_force_y_N": "tether_force.y",
    "tether_force_z_N": "tether_force.z",
}


def output_port(column: str) -> tuple[str, str | None]:
    """Port name and unit of an output column (``theta_rad`` -> ``kite.theta``, rad).

    The names the FMU and the in-process slave give the unit's outputs (docs/model.md, ports).
    """
    unit, stem = None, column
    for suffix, u in _SUFFIX_UNITS:
        if column.endswith(suffix):
            unit, stem = u, column[: -len(suffix)]
            break
    return _SPECIAL_PORTS.get(column, f"kite.{stem}"), unit


#: Output ports, one per column of the output row, in row order.
OUTPUTS: tuple[Port, ...] = tuple(
    Port(*output_port(c), OUTPUT_DOCS[c], column=c) for c in OUTPUT_COLUMNS
)
#: Position of each output port in the output row (``OUTPUT_INDEX["kite.theta"]``).
OUTPUT_INDEX: dict[str, int] = {p.name: i for i, p in enumerate(OUTPUTS)}
#: Position of each port (inputs, then outputs) in the value vector = FMU value reference.
VALUE_INDEX: dict[str, int] = {p.name: i for i, p in enumerate((*INPUTS, *OUTPUTS))}

#: The tether force ports: magnitude, then x, y, z (the outputs with direct feedthrough).
FORCE_PORTS: tuple[str, ...] = tuple(output_port(c)[0] for c in FORCE_COLUMNS)
#: The tether force on the platform at the exit point, x, y, z [N] (docs/model.md, ports).
TETHER_FORCE_PORTS: tuple[str, ...] = FORCE_PORTS[1:]
#: The tether force block (magnitude, x, y, z) in the value vector.
FORCE_OFFSET = VALUE_INDEX[FORCE_PORTS[0]]
FORCE_VALUES = slice(FORCE_OFFSET, FORCE_OFFSET + len(FORCE_PORTS))
#: The output row in the value vector.
OUTPUT_VALUES = slice(N_INPUTS, N_INPUTS + len(OUTPUTS))

#: Direct feedthrough: output -> the inputs it depends on (the tether force follows the
#: exit-point position; the FMU declares this in ``<ModelStructure><Outputs>``).
OUTPUT_DEPENDENCIES: dict[str, tuple[str, ...]] = {
    name: EXIT_POINT_PORTS[EXIT_POSITION] for name in FORCE_PORTS
}

# ---------------------------------------------------------------------- parameters
#: FMU parameter groups: (scenario key = FMI name prefix, record type). Every field of a
#: record is one parameter ``<key>.<field>`` (``kite.tether_length_m``).
PARAMETER_GROUPS: tuple[tuple[str, type], ...] = (
    ("kite", KiteParameters),
    ("controller", ControllerParameters),
    ("planner", PlannerParameters),
)


# ---------------------------------------------------------------------- reeling (kite)
#: Additional kite inputs for a varying tether length, after the output row in the value
#: vector (the value references above are unchanged): the reel speed of the drum (positive
#: reeling out; the unstretched length grows at this rate) and the depower command (0 =
#: powered, 1 = the reel-in aerodynamics). Both 0 give the fixed-length kite exactly.
REELING_INPUTS: tuple[Port, ...] = (
    Port("tether.reel_speed", "m/s", "reel speed of the tether at the drum (+ = reel-out)"),
    Port("control.depower", None, "depower command, 0 = powered, 1 = fully depowered"),
)
REELING_PORTS: tuple[str, ...] = tuple(p.name for p in REELING_INPUTS)
#: Value references of the reeling inputs (after the inputs and the output row).
REELING_VALUE_INDEX: dict[str, int] = {
    p.name: N_INPUTS + len(OUTPUTS) + i for i, p in enumerate(REELING_INPUTS)
}

# ---------------------------------------------------------------------- winch unit
#: Winch inputs, in value-vector order: the tether force at the drum (magnitude and the
#: force vector at the exit point, whose direction is the tether's) and the exit-point
#: velocity (for the wave-compensating option).
WINCH_INPUTS: tuple[Port, ...] = (
    Port("tether_force.magnitude", "N", "tether force magnitude at the drum"),
    Port("tether_force.x", "N", "tether force on the platform at the exit point x"),
    Port("tether_force.y", "N", "tether force y"),
    Port("tether_force.z", "N", "tether force z"),
    Port("exit_point.vx", "m/s", "exit point velocity x (wave compensation)"),
    Port("exit_point.vy", "m/s", "exit point velocity y"),
    Port("exit_point.vz", "m/s", "exit point velocity z"),
)
#: Winch outputs, in the order of the winch kernel's output row.
WINCH_OUTPUTS: tuple[Port, ...] = (
    Port("winch.reel_speed", "m/s", "reel speed v (+ = reel-out)", "reel_speed_m_s"),
    Port("winch.tether_length", "m", "unstretched tether length paid out L", "tether_length_m"),
    Port("winch.depower", None, "depower command to the kite", "depower"),
    Port(
        "winch.phase",
        None,
        "cycle phase: 0 reel-out, 1 transition out-in, 2 reel-in, 3 transition in-out",
        "phase",
    ),
    Port("winch.cycles", None, "completed pumping cycles", "cycles"),
    Port("winch.tether_power", "W", "mechanical power at the drum F v (+ = generated)", "power_W"),
    Port("winch.generator_power", "W", "generator power F_g v", "generator_power_W"),
    Port("winch.generator_torque", "N m", "generator torque at the drum tau_g", "torque_N_m"),
    Port("winch.reel_speed_ref", "m/s", "reel speed reference of the controller", "v_ref_m_s"),
    Port("winch.time", "s", "time of the winch", "t_s"),
)
WINCH_N_INPUTS = len(WINCH_INPUTS)
#: Position of each winch port (inputs, then outputs) = value reference.
WINCH_VALUE_INDEX: dict[str, int] = {
    p.name: i for i, p in enumerate((*WINCH_INPUTS, *WINCH_OUTPUTS))
}
#: The winch has no direct feedthrough (its outputs follow its state).
WINCH_OUTPUT_DEPENDENCIES: dict[str, tuple[str, ...]] = {}


#: The winch's FMU parameter group (``winch.drum_radius_m`` ...).
WINCH_PARAMETER_GROUPS: tuple[tuple[str, type], ...] = (("winch", WinchParameters),)


def port(name: str) -> Port:
    """The input or output port called ``name``.

    Raises
    ------
    KeyError
        No such port.
    """
    i = VALUE_INDEX[name]
    return INPUTS[i] if i < N_INPUTS else OUTPUTS[i - N_INPUTS]


assert OUTPUT_COLUMNS[COLUMN_INDEX[FORCE_COLUMNS[0]] :][: len(FORCE_COLUMNS)] == FORCE_COLUMNS
assert EXIT_POINT_PORTS[EXIT_VELOCITY] == ("exit_point.vx", "exit_point.vy", "exit_point.vz")

__all__ = [
    "COLUMN_INDEX",
    "EXIT_POINT_PORTS",
    "EXIT_POSITION",
    "EXIT_VELOCITY",
    "FORCE_COLUMNS",
    "FORCE_OFFSET",
    "FORCE_PORTS",
    "FORCE_VALUES",
    "INPUTS",
    "N_INPUTS",
    "OUTPUTS",
    "OUTPUT_COLUMNS",
    "OUTPUT_DEPENDENCIES",
    "OUTPUT_DOCS",
    "OUTPUT_INDEX",
    "OUTPUT_VALUES",
    "PARAMETER_GROUPS",
    "REELING_INPUTS",
    "REELING_PORTS",
    "REELING_VALUE_INDEX",
    "TETHER_FORCE_PORTS",
    "VALUE_INDEX",
    "WINCH_INPUTS",
    "WINCH_N_INPUTS",
    "WINCH_OUTPUTS",
    "WINCH_OUTPUT_DEPENDENCIES",
    "WINCH_PARAMETER_GROUPS",
    "WINCH_VALUE_INDEX",
    "Port",
    "output_port",
    "port",
]
