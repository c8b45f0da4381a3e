"""The registry of units: every :class:`~orchestrator.units.spec.UnitSpec` installed.

A unit is registered by an entry point of the group :data:`ENTRY_POINT_GROUP` whose name
is the unit's kind and whose value names its spec (``kite = "orchestrator.units.kite:SPEC"``
in this project's ``pyproject.toml``); a third-party package declares its own in its
``[project.entry-points."offshore_awe_cosim.units"]`` table. The registry is read once,
when first asked (nothing is loaded at import time); a plug-in that cannot be used raises
:class:`~orchestrator.errors.UnitPluginError` naming the entry point and what is wrong.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from orchestrator.errors import UnitPluginError
from orchestrator.units.spec import UnitSpec

#: The entry-point group of the units.
ENTRY_POINT_GROUP = "offshore_awe_cosim.units"

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


class UnitRegistry(Mapping[str, UnitSpec]):
    """The registered units by kind, in the order given (:func:`load_registry`: by the
    specs' ``order``, then by name).

    Parameters
    ----------
    specs : iterable of UnitSpec
        Checked together (names, ports, sections shared with the same record type).
    where : dict, optional
        Unit kind -> where the spec comes from (the entry point), for the messages.
    """

    def __init__(self, specs: Iterable[UnitSpec], where: Mapping[str, str] | None = None):
        self._specs: dict[str, UnitSpec] = {}
        where = dict(where or {})
        sections: dict[str, tuple[type, str]] = {}
        for spec in specs:
            origin = where.get(spec.name, f"unit {spec.name!r}")
            if spec.name in self._specs:
                raise UnitPluginError(f"{origin}: unit {spec.name!r} is registered twice")
            for problem in spec_problems(spec):
                raise UnitPluginError(f"{origin}: {problem}")
            for key, record in spec.sections.items():
                other = sections.get(key)
                if other is not None and other[0] is not record:
                    raise UnitPluginError(
                        f"{origin}: section {key!r} is {record.__name__}, but unit "
                        f"{other[1]!r} has it as {other[0].__name__}; expected one record type"
                    )
                sections.setdefault(key, (record, spec.name))
            self._specs[spec.name] = spec
        self.where = where
        self._sections = {key: record for key, (record, _) in sections.items()}

    def __getitem__(self, name: str) -> UnitSpec:
        return self._specs[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._specs)

    def __len__(self) -> int:
        return len(self._specs)

    def __hash__(self) -> int:
        return id(self)

    def __eq__(self, other: object) -> bool:
        return self is other

    def spec(self, name: str) -> UnitSpec:
        """The spec of unit kind ``name``.

        Raises
        ------
        KeyError
            With the registered kinds.
        """
        try:
            return self._specs[name]
        except KeyError:
            raise KeyError(
                f"no unit {name!r} registered (units: {', '.join(self._specs)})"
            ) from None

    @property
    def sections(self) -> dict[str, type]:
        """Every scenario section of a unit -> its record type, in registry order."""
        return dict(self._sections)

    def by_model_name(self, model_name: str) -> UnitSpec | None:
        """The unit whose FMU has the model name ``model_name`` (``SparPlatform``), or None."""
        for spec in self._specs.values():
            if spec.fmu is not None and spec.fmu.model_name == model_name:
                return spec
        return None

    def power_bond(self) -> UnitSpec:
        """The unit whose ports form the power bond (the first that declares them).

        Raises
        ------
        KeyError
            No unit declares a power bond.
        """
        for spec in self._specs.values():
            if spec.power_bond is not None:
                return spec
        raise KeyError("no registered unit declares power-bond ports")


def spec_problems(spec: Any) -> list[str]:
    """What is wrong with a spec, one sentence each (empty: usable)."""
    if not isinstance(spec, UnitSpec):
        return [f"expected a UnitSpec (orchestrator.units.spec), got {type(spec).__name__}"]
    out = []
    if not isinstance(spec.name, str) or not _NAME.match(spec.name):
        out.append(f"name {spec.name!r}: expected letters, digits and '_', starting with a letter")
    names = [p.name for p in (*spec.inputs, *spec.outputs)]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        out.append(f"ports {dupes} are declared twice")
    if not callable(spec.slave):
        out.append("slave: expected a callable slave(ctx) -> Slave")
    for key, record in spec.sections.items():
        if not (isinstance(key, str) and _NAME.match(key)):
            out.append(f"section {key!r}: expected an identifier")
        elif not (isinstance(record, type) and dataclasses.is_dataclass(record)):
            out.append(f"section {key!r}: expected a dataclass record, got {record!r}")
        else:
            required = [
                f.name
                for f in dataclasses.fields(record)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
            ]
            if required:
                out.append(f"section {key!r}: fields {required} have no default")
    for what, ref in (("internal_step", spec.internal_step), ("counted_step", spec.counted_step)):
        if ref is None:
            continue
        section, dot, field = ref.partition(".")
        record = spec.sections.get(section)
        is_record = isinstance(record, type) and dataclasses.is_dataclass(record)
        fields = {f.name for f in dataclasses.fields(record)} if is_record else set()
        if not dot or field not in fields:
            out.append(f"{what} {ref!r}: not a field of its sections")
    if spec.power_bond is not None:
        outputs = {p.name for p in spec.outputs}
        inputs = {p.name for p in spec.inputs}
        bond = spec.power_bond
        bad = [n for n in bond.force if n not in outputs]
        bad += [n for n in (*bond.position, *bond.velocity) if n not in inputs]
        if bad:
            out.append(f"power_bond: {bad} are not its outputs (force) / inputs (point)")
    return out


def _entry_points() -> Iterable[Any]:
    """The installed entry points of :data:`ENTRY_POINT_GROUP`."""
    from importlib.metadata import entry_points

    return entry_points(group=ENTRY_POINT_GROUP)


def load_registry(entry_points: Iterable[Any]) -> UnitRegistry:
    """The registry of ``entry_points`` (``importlib.metadata.EntryPoint`` objects).

    Raises
    ------
    UnitPluginError
        An entry point does not load, does not name a :class:`UnitSpec`, names a spec of
        another kind, or the spec is wrong; the message names the entry point.
    """
    specs: list[UnitSpec] = []
    where: dict[str, str] = {}
    for ep in entry_points:
        origin = f"unit plug-in {ep.name} = {ep.value!r} (entry point group {ENTRY_POINT_GROUP})"
        try:
            spec = ep.load()
        except Exception as exc:
            raise UnitPluginError(
                f"{origin}: cannot be loaded ({type(exc).__name__}: {exc})"
            ) from None
        if not isinstance(spec, UnitSpec):
            raise UnitPluginError(
                f"{origin}: expected a UnitSpec (orchestrator.units.spec), "
                f"got {type(spec).__name__}"
            )
        if spec.name != ep.name:
            raise UnitPluginError(
                f"{origin}: the spec is named {spec.name!r}; expected the entry point's "
                f"name {ep.name!r}"
            )
        if spec.name in where:
            raise UnitPluginError(f"{origin}: unit {spec.name!r} is already {where[spec.name]}")
        where[spec.name] = origin
        specs.append(spec)
    specs.sort(key=lambda s: (s.order, s.name))  # stable: not the installer's order
    if not specs:
        raise UnitPluginError(
            f"no unit is registered under the entry point group {ENTRY_POINT_GROUP}: the "
            "package's metadata is missing or stale; reinstall it (pip install -e .)"
        )
    return UnitRegistry(specs, where)


@functools.cache
def unit_registry() -> UnitRegistry:
    """The registry of the installed units (read once; :func:`clear_cache` re-reads it).

    Raises
    ------
    UnitPluginError
        A unit plug-in cannot be used (see :func:`load_registry`).
    """
    return load_registry(_entry_points())


def clear_cache() -> None:
    """Forget the registry read so far (after installing a plug-in, in tests)."""
    unit_registry.cache_clear()


def unit_spec(name: str) -> UnitSpec:
    """The installed spec of unit kind ``name`` (see :meth:`UnitRegistry.spec`)."""
    return unit_registry().spec(name)


__all__ = [
    "ENTRY_POINT_GROUP",
    "UnitRegistry",
    "clear_cache",
    "load_registry",
    "spec_problems",
    "unit_registry",
    "unit_spec",
]
