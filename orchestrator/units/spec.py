"""What a unit is to the orchestrator: its :class:`UnitSpec`.

A unit is a physics package (no orchestrator, no FMI: :mod:`kite_unit`,
:mod:`platform_unit`, or a third-party one) and one spec, an instance of
:class:`UnitSpec` in the adapter layer (:mod:`orchestrator.units`), registered under the
entry-point group :data:`orchestrator.units.registry.ENTRY_POINT_GROUP`. The spec says
everything the scenario schema, the runners, the checks, the FMU builders and the
analysis need to know about the unit, so none of them spells a unit's name or ports:

* its ports (inputs and outputs with their units) and which of them form the power bond
  with another unit;
* the parameter sections of the scenario it takes (``kite``, ``controller`` ...);
* its in-process slave factory and its native entry points;
* its checks (cross-section rules of the scenario, a set-up trial, the problems that need
  no unit built), the conservative rate of its internal steps (the wall-time estimate of
  a run), its run validity;
* its FMU build recipe (the builders of :mod:`orchestrator.interop`), the result columns
  and figures it contributes and its metrics.

Code of a layer above the units (the runners, the FMU builders, the analysis) is named
by reference, ``"package.module:attribute"`` as an entry point is, and resolved when
used (:func:`resolve`); code of the unit's own adapter is given as a callable.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable, Mapping
from typing import Any, Literal

#: A callable, or the ``"module:attribute"`` reference of one.
Hook = Callable[..., Any] | str


def resolve(hook: Hook) -> Any:
    """The object a hook names: a callable as is, ``"module:attribute"`` imported.

    Raises
    ------
    ImportError, AttributeError
        The reference does not name an importable object.
    """
    if not isinstance(hook, str):
        return hook
    module, sep, attr = hook.partition(":")
    if not (sep and module and attr):
        raise ValueError(f"reference {hook!r}: expected 'package.module:attribute'")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


class UnitBuildError(ValueError):
    """The values of a unit do not fit it (raised by a slave factory): a problem of the
    unit's entry in the scenario, not a defect."""


@dataclasses.dataclass(frozen=True)
class Port:
    """One Real port of a unit.

    Attributes
    ----------
    name : str
        Variable name (``exit_point.x``).
    unit : str or None
        SI unit symbol; None for a dimensionless value.
    causality : {"input", "output"}
    description : str
        Short meaning.
    """

    name: str
    unit: str | None
    causality: Literal["input", "output"]
    description: str = ""


def ports_of(items: Any, causality: Literal["input", "output"]) -> tuple[Port, ...]:
    """Ports from a physics package's port records (anything with ``name``, ``unit`` and
    ``description``, e.g. :class:`kite_unit.ports.Port`)."""
    return tuple(Port(p.name, p.unit, causality, getattr(p, "description", "")) for p in items)


@dataclasses.dataclass(frozen=True)
class PowerBondPorts:
    """The ports of the unit on the flow side of a power bond (docs/architecture.md):
    the force it computes on the other unit and the point velocity and position it is
    given (:class:`orchestrator.master.powerbond.PowerBond`).

    Attributes
    ----------
    force : tuple of str
        Its outputs: the three force components on the other unit [N].
    position, velocity : tuple of str
        Its inputs: the three components of the attachment point's position [m] and
        velocity [m/s].
    """

    force: tuple[str, str, str]
    position: tuple[str, str, str]
    velocity: tuple[str, str, str]


@dataclasses.dataclass(frozen=True)
class FmuRecipe:
    """How the unit's FMUs are built.

    Attributes
    ----------
    model_name : str
        The FMU's model name (``AWEKite``; :data:`orchestrator.interop.fmu_build.FMU_SPECS`).
    builder : str
        Reference of the function that builds it (``build_fmu(name, out_dir)``).
    parameters : str or None
        Reference of the function giving its parameter values from a scenario
        (``builtin_parameters(unit, scenario, duration_s)``).
    native_builder : str or None
        Reference of the builder of its native FMU, if it has one.
    duration_parameter : str or None
        The FMU's parameter of the run's length [s], if it has one.
    """

    model_name: str
    builder: str = "orchestrator.interop.fmu_build:build_fmu"
    parameters: str | None = "orchestrator.interop.fmu_build:builtin_parameters"
    native_builder: str | None = None
    duration_parameter: str | None = None


@dataclasses.dataclass(frozen=True)
class Validity:
    """The run validity of a unit (rule (n) of docs/reliability.md).

    Attributes
    ----------
    ports : dict
        Column name the check takes -> the unit's output (``heave_m`` -> ``platform.heave``).
    required : tuple of str
        The columns a unit (also an FMU of another make) must have for the check to apply.
    check : str
        Reference of ``check(t, cols, duration_s=..., **records)``.
    records : dict
        Keyword of ``check`` -> the unit's section passed there (None for a unit that is
        not this one, e.g. another FMU with the same outputs).
    """

    ports: Mapping[str, str]
    required: tuple[str, ...]
    check: str
    records: Mapping[str, str] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class UnitContext:
    """What a unit's hooks are given about the system a unit is built in.

    Attributes
    ----------
    name : str
        The unit's name in the system.
    sections : dict
        Its parameter sections, with the unit's overrides applied.
    scenario : Any
        The whole system scenario (other sections a unit reads, e.g. the exit point).
    kinds : tuple of str
        The builtin kinds of every unit of the system (None for an FMU).
    duration_s : float or None
        Run length [s].
    """

    name: str
    sections: Mapping[str, Any]
    scenario: Any
    kinds: tuple[str | None, ...] = ()
    duration_s: float | None = None
    others: Callable[[str], Mapping[str, Any] | None] | None = None

    def sections_of(self, kind: str) -> Mapping[str, Any] | None:
        """The sections (with its overrides) of the system's one unit of ``kind``; None if
        the system has none or several, or if its sections have problems."""
        return None if self.others is None else self.others(kind)


@dataclasses.dataclass(frozen=True)
class UnitSpec:
    """A unit as the orchestrator knows it (see the module docstring).

    Attributes
    ----------
    name : str
        The unit kind, ``builtin: <name>`` of a system scenario (letters, digits, ``_``).
    description : str
        One line, for the schema's documentation.
    sections : dict
        Scenario section key -> its parameter record (a dataclass of the schema engine,
        every field with a default). Sections may be shared with other units (the same
        key and record type).
    inputs, outputs : tuple of Port
        The ports every instance has (a unit may add more, e.g. one tension per line).
    slave : callable
        ``slave(ctx: UnitContext)``: the in-process slave (a
        :class:`~orchestrator.master.slaves.Slave`).
    feedthrough : bool
        Its outputs depend directly on its inputs.
    internal_step : str or None
        ``section.field`` of its internal step [s]; ``coupling.step_s`` must be a
        multiple of it.
    steps_per_s : float or None
        Conservative rate of its internal steps [1/s] (the wall-time estimate of a run).
    counted_step : str or None
        ``section.field`` of the step [s] whose number ``steps_per_s`` counts, for a unit
        whose own step need not divide ``coupling.step_s`` (no ``internal_step``; the
        MoorDyn lines adjust theirs within a step).
    starts_at_zero : bool
        It starts at t = 0 only (``simulation.start_s`` must be 0).
    check : callable or None
        ``check(ctx, where) -> list[Problem]``: cross-section rules of its sections.
    setup : callable or None
        ``setup(**sections)``: the set-up a check of the run tries (errors are problems).
    problems : Hook or None
        ``problems(scenario, duration_s) -> list[Problem]`` of a coupled scenario with
        this unit builtin: what needs no unit built (a database, a record length).
    validity : Validity or None
    wave_record : dict or None
        For a unit that synthesises a wave record: the records the size check of a run
        reckons it from (attribute -> its section; the ``wave_units`` of
        :func:`orchestrator.runs.checks.size_problems`).
    native : tuple of str
        References of its compiled entry points (the in-process slave's kernels).
    fmu : FmuRecipe or None
    power_bond : PowerBondPorts or None
        The ports it puts into a power bond (flow side), if any.
    columns : dict
        Result-file column -> its output (the columns it contributes to a coupled run).
    figures : tuple of str
        The figure files it contributes to a coupled run.
    metrics : Hook or None
        ``metrics(t, columns) -> dict``: its metrics of a run.
    extra : str or None
        The optional dependency (pip extra) it needs, for the error of a missing one.
    order : int
        Its place among the registered units (the kinds listed by the schema, the
        sections of a resolved scenario): by ``order``, then by the entry point's name.
        The builtin units have 10 to 40, a plug-in comes after them by default.
    """

    name: str
    description: str
    sections: Mapping[str, type]
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    slave: Callable[[UnitContext], Any]
    feedthrough: bool = False
    internal_step: str | None = None
    steps_per_s: float | None = None
    counted_step: str | None = None
    starts_at_zero: bool = False
    check: Callable[[UnitContext, str], list[Any]] | None = None
    setup: Callable[..., Any] | None = None
    problems: Hook | None = None
    validity: Validity | None = None
    wave_record: Mapping[str, str] | None = None
    native: tuple[str, ...] = ()
    fmu: FmuRecipe | None = None
    power_bond: PowerBondPorts | None = None
    columns: Mapping[str, str] = dataclasses.field(default_factory=dict)
    figures: tuple[str, ...] = ()
    metrics: Hook | None = None
    extra: str | None = None
    order: int = 1000

    @property
    def section(self) -> str | None:
        """Its main section (the first of :attr:`sections`), None if it has none."""
        return next(iter(self.sections), None)

    @property
    def port_names(self) -> tuple[str, ...]:
        """Names of its inputs and outputs."""
        return tuple(p.name for p in (*self.inputs, *self.outputs))

    def step_s(self, sections: Mapping[str, Any]) -> float | None:
        """Its internal step [s] in ``sections``, or None if it declares none."""
        if self.internal_step is None:
            return None
        section, _, field = self.internal_step.partition(".")
        return float(getattr(sections[section], field))

    def work_step_s(self, sections: Mapping[str, Any]) -> float | None:
        """The step [s] whose number its ``steps_per_s`` counts: its internal step, else
        its ``counted_step``; None if it declares neither."""
        ref = self.internal_step or self.counted_step
        if ref is None:
            return None
        section, _, field = ref.partition(".")
        return float(getattr(sections[section], field))


__all__ = [
    "FmuRecipe",
    "Hook",
    "Port",
    "PowerBondPorts",
    "UnitBuildError",
    "UnitContext",
    "UnitSpec",
    "Validity",
    "ports_of",
    "resolve",
]
