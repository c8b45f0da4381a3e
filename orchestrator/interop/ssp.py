"""SSP 1.0 export of a coupled system: ``SystemStructure.ssd`` plus ``resources/*.fmu``.

The System Structure and Parameterization standard (SSP 1.0, Modelica Association, 2019)
describes a system of FMUs as a zip package: ``SystemStructure.ssd`` lists the components
(each an FMU under ``resources/``), their connectors (the connected variables and every
output, with units), the connections between them, and the parameter values of each
component (inline ``ssv:ParameterSet`` in the component's ``ParameterBindings``). A
connection whose unit scale is not 1 (a third-party FMU in other units) carries an
``ssc:LinearTransformation`` with that factor and ``suppressUnitConversion="true"``, so
that a tool applies exactly the scale our master applies, once.

:func:`write_ssp` writes a package from components and connections;
:func:`orchestrator.runs.export.export_scenario` exports a coupled scenario with it (the
runs layer builds the system; this module knows no scenario kind). Tools then run it with
their own master algorithm; see ``docs/interoperability.md``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

from orchestrator.errors import Problem, ScenarioError, UserError
from orchestrator.master.connections import Connection
from orchestrator.master.schemes import jacobi

log = logging.getLogger(__name__)

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
#: Annotation type carrying the coupling settings the system was exported with.
ANNOTATION_TYPE = "org.offshore-awe-cosim.coupling"
_COUPLING_NS = "urn:offshore-awe-cosim:coupling"

#: Coupling settings in the annotation: ``coupling`` record field -> XML attribute.
COUPLING_ATTRIBUTES = {
    "extrapolation_order": "extrapolationOrder",
    "sequence": "sequence",
    "max_iterations": "maxIterations",
    "tolerance": "tolerance",
    "relaxation": "relaxation",
}

_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class SspComponent:
    """One FMU of the system.

    Attributes
    ----------
    name : str
        Component (instance) name, e.g. ``kite``.
    fmu : Path
        The ``.fmu`` file (copied to ``resources/``).
    parameters : mapping
        Parameter values set before initialisation (variable name -> value).
    """

    name: str
    fmu: Path
    parameters: Mapping[str, bool | int | float | str] = dataclasses.field(default_factory=dict)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _value_element(parent: ET.Element, value: Any, type_name: str | None) -> None:
    if type_name == "Boolean" or isinstance(value, bool):
        ET.SubElement(parent, _q("ssv", "Boolean"), value="true" if value else "false")
    elif type_name == "Integer" or (type_name is None and isinstance(value, int)):
        ET.SubElement(parent, _q("ssv", "Integer"), value=str(int(value)))
    elif type_name == "String" or isinstance(value, str):
        ET.SubElement(parent, _q("ssv", "String"), value=str(value))
    else:
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"parameter value {value!r} is not finite")
        ET.SubElement(parent, _q("ssv", "Real"), value=repr(v))


def _model_description(fmu: Path) -> Any:
    """fmpy's model description of ``fmu``, its archive and XML checked first
    (:func:`orchestrator.master.archives.read_model_description`)."""
    from orchestrator.master.archives import read_model_description

    return read_model_description(fmu)


class SspNameError(UserError):
    """A name or text that cannot be written into an SSD (not XML 1.0, not a name).

    Attributes
    ----------
    field : str
        The scenario's YAML path the name comes from ("" if none).
    detail : str
        What is wrong and what was expected.
    """

    def __init__(self, field: str, detail: str):
        self.field, self.detail = field, detail
        super().__init__(f"{SSD_FILE}: {field + ': ' if field else ''}{detail}")


#: What the names written into an SSD must be: XML 1.0 text without control characters;
#: a component's and an FMU file's name also a file name.
NAME_EXPECTED = "expected XML 1.0 characters without control characters"
FILE_NAME_EXPECTED = "expected a file name: no /, \\, :, control character, '.' or '..'"


def check_name(field: str, name: str, *, file_name: bool = False) -> None:
    """Refuse a name an SSD cannot hold (:class:`SspNameError`); ``file_name``: one
    that also becomes a file or folder name (components, FMU files)."""
    from orchestrator.master.archives import name_problem, xml_char_problem

    why = name_problem(name) if file_name else None
    if why is None and not file_name:
        why = xml_char_problem(name)
        if why is None and (not name or any(not c.isprintable() and c != " " for c in name)):
            why = "is empty" if not name else "holds a control character"
    if why is not None:
        shown = ascii(name) if not name.isprintable() else repr(name)
        expected = FILE_NAME_EXPECTED if file_name else NAME_EXPECTED
        raise SspNameError(
            field, f"{shown[:120]} {why}; {expected} (it is written into {SSD_FILE})"
        )


def _check_text(field: str, text: str) -> None:
    """Refuse a String value XML 1.0 cannot hold (:class:`SspNameError`)."""
    from orchestrator.master.archives import xml_char_problem

    why = xml_char_problem(text)
    if why is not None:
        raise SspNameError(field, f"{ascii(text)[:120]} {why}; expected XML 1.0 text")


def system_structure(
    name: str,
    components: Sequence[SspComponent],
    connections: Sequence[Connection],
    *,
    start_s: float = 0.0,
    stop_s: float | None = None,
    step_s: float | None = None,
    scheme: str | None = None,
    coupling: Mapping[str, Any] | None = None,
) -> tuple[bytes, dict[str, str]]:
    """The ``SystemStructure.ssd`` text and the resource file name of each component.

    Parameters
    ----------
    name : str
        System name.
    components : sequence of SspComponent
    connections : sequence of Connection
        ``target.input = scale * source.output``; names are FMU variable names.
    start_s, stop_s : float
        Default experiment [s].
    step_s : float, optional
        Communication step H [s], recorded in an annotation (SSP 1.0 has no field for it).
    scheme : str, optional
        Coupling scheme, recorded in the same annotation.
    coupling : mapping, optional
        Further settings of the scheme for the same annotation (keys of
        :data:`COUPLING_ATTRIBUTES`: extrapolation order, Gauss-Seidel sequence, iteration
        settings), so that :func:`load_ssp` runs the system as it was exported.

    Returns
    -------
    bytes, dict
        The XML document and ``component name -> resources/<file>.fmu``.
    """
    check_name("name", name)
    for c in components:
        check_name(f"units.{c.name}", c.name, file_name=True)
        check_name(f"units.{c.name}.fmu", Path(c.fmu).name, file_name=True)
    mds = {c.name: _model_description(c.fmu) for c in components}
    used: dict[str, list[tuple[str, str]]] = {c.name: [] for c in components}
    for conn in connections:
        for unit, var, kind in (
            (conn.source, conn.output, "output"),
            (conn.target, conn.input, "input"),
        ):
            if unit not in used:
                raise ValueError(f"connection {conn}: no component named {unit!r}")
            if (var, kind) not in used[unit]:
                used[unit].append((var, kind))
    # every output is a connector too (connected or not), so that tools can record it
    for c in components:
        for v in mds[c.name].modelVariables:
            if v.causality == "output" and (v.name, "output") not in used[c.name]:
                used[c.name].append((v.name, "output"))
    sources: dict[str, str] = {}
    taken: set[str] = set()
    for c in components:
        file = Path(c.fmu).name
        if file in taken:  # the same FMU file name from two places
            file = f"{c.name}_{file}"
        taken.add(file)
        sources[c.name] = f"resources/{file}"

    for prefix, uri in NS.items():  # the SSP prefixes in the written XML
        ET.register_namespace(prefix, uri)
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=name)
    system = ET.SubElement(root, _q("ssd", "System"), name=name)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    units: dict[str, Any] = {}
    for c in components:
        md = mds[c.name]
        by_name = {v.name: v for v in md.modelVariables}
        unit_defs = {u.name: u for u in md.unitDefinitions}
        comp = ET.SubElement(
            elements,
            _q("ssd", "Component"),
            name=c.name,
            type="application/x-fmu-sharedlibrary",
            source=sources[c.name],
        )
        connectors = ET.SubElement(comp, _q("ssd", "Connectors"))
        for var, kind in used[c.name]:
            v = by_name.get(var)
            if v is None:
                raise ValueError(f"component {c.name!r} has no variable {var!r}")
            check_name(f"units.{c.name}.fmu (variable)", var)
            con = ET.SubElement(connectors, _q("ssd", "Connector"), name=var, kind=kind)
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            attrs = {"unit": unit} if unit and unit in unit_defs else {}
            if attrs:
                check_name(f"units.{c.name}.fmu (unit)", unit)
                units.setdefault(unit, unit_defs[unit])
            ET.SubElement(con, _q("ssc", v.type), attrs)
        if c.parameters:
            bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
            values = ET.SubElement(binding, _q("ssd", "ParameterValues"))
            pset = ET.SubElement(
                values, _q("ssv", "ParameterSet"), version="1.0", name=f"{c.name}_parameters"
            )
            params = ET.SubElement(pset, _q("ssv", "Parameters"))
            for key, value in c.parameters.items():
                v = by_name.get(key)
                if v is None:
                    raise ValueError(f"component {c.name!r} has no variable {key!r}")
                check_name(f"units.{c.name}.parameters", key)
                if isinstance(value, str):
                    _check_text(f"units.{c.name}.parameters.{key}", value)
                p = ET.SubElement(params, _q("ssv", "Parameter"), name=key)
                _value_element(p, value, v.type)
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    for conn in connections:
        attrs = {
            "startElement": conn.source,
            "startConnector": conn.output,
            "endElement": conn.target,
            "endConnector": conn.input,
        }
        scaled = not math.isclose(conn.scale, 1.0, rel_tol=0, abs_tol=0)
        if scaled:
            attrs["suppressUnitConversion"] = "true"
        e = ET.SubElement(conns, _q("ssd", "Connection"), attrs)
        if scaled:
            ET.SubElement(
                e, _q("ssc", "LinearTransformation"), factor=repr(float(conn.scale)), offset="0.0"
            )
        if conn.mode != "mean":
            # SSP has no input mode: our annotation (other tools hold the sample anyway)
            ann = ET.SubElement(ET.SubElement(e, _q("ssd", "Annotations")), _q("ssc", "Annotation"))
            ann.set("type", ANNOTATION_TYPE)
            ET.SubElement(ann, "Input", {"xmlns": _COUPLING_NS, "mode": conn.mode})
    if units:
        unit_root = ET.SubElement(root, _q("ssd", "Units"))
        for uname, u in units.items():
            ue = ET.SubElement(unit_root, _q("ssc", "Unit"), name=uname)
            b = u.baseUnit
            battrs = {}
            if b is not None:
                battrs = {k: str(getattr(b, k)) for k in _BASE_UNITS if getattr(b, k)}
                if b.factor != 1.0:
                    battrs["factor"] = repr(float(b.factor))
                if b.offset != 0.0:
                    battrs["offset"] = repr(float(b.offset))
            ET.SubElement(ue, _q("ssc", "BaseUnit"), battrs)
    exp = {"startTime": repr(float(start_s))}
    if stop_s is not None:
        exp["stopTime"] = repr(float(stop_s))
    de = ET.SubElement(root, _q("ssd", "DefaultExperiment"), exp)
    if step_s is not None or scheme is not None or coupling:
        ann = ET.SubElement(ET.SubElement(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"))
        ann.set("type", ANNOTATION_TYPE)
        info = {"xmlns": _COUPLING_NS}
        if step_s is not None:
            info["communicationStep"] = repr(float(step_s))
        if scheme is not None:
            info["scheme"] = scheme
        for key, value in (coupling or {}).items():
            if key not in COUPLING_ATTRIBUTES:
                raise ValueError(f"unknown coupling setting {key!r}")
            if isinstance(value, list | tuple):
                text = " ".join(map(str, value))
            else:
                text = repr(float(value)) if isinstance(value, float) else str(value)
            _check_text(f"coupling.{key}", text)
            info[COUPLING_ATTRIBUTES[key]] = text
        ET.SubElement(ann, "Coupling", info)
    ET.indent(root)
    xml = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    from orchestrator.master.archives import parse_xml

    parse_xml(xml, SSD_FILE)  # what is written re-parses (UserError otherwise)
    return xml, sources


def write_ssp(
    path: str | Path,
    name: str,
    components: Sequence[SspComponent],
    connections: Sequence[Connection],
    **experiment: Any,
) -> Path:
    """Write the SSP package ``path`` (``SystemStructure.ssd`` + ``resources/*.fmu``).

    ``experiment``: ``start_s``, ``stop_s``, ``step_s``, ``scheme`` of
    :func:`system_structure`. Returns the path written.
    """
    xml, sources = system_structure(name, components, connections, **experiment)
    from orchestrator.analysis.results import atomic_path

    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path}: is a directory (expected the name of the .ssp file to write)")
    path.parent.mkdir(parents=True, exist_ok=True)
    # under a temporary name, renamed at the end: a symbolic link at ``path`` is replaced,
    # not written through, and a failure leaves the old file
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", xml)
        for c in components:
            zf.write(c.fmu, sources[c.name])
    log.info("wrote %s (%d components, %d connections)", path, len(components), len(connections))
    return path


def fmpy_parameter_set(ssp: str | Path) -> Any:
    """The components' parameter values of ``ssp`` as one fmpy ``ParameterSet``.

    ``fmpy.ssp.simulation.simulate_ssp`` (fmpy 0.3) ignores the components'
    ``ParameterBindings`` and takes a parameter set whose names are prefixed with the
    component name; values are converted to Python numbers here (fmpy would pass the
    XML strings on, and reads every Boolean string as true). fmpy cannot set String
    variables: a String parameter equal to the FMU's start value is left out, any other
    raises.

    Raises
    ------
    ValueError
        A String parameter differs from the FMU's default.
    """
    import shutil

    from fmpy.ssp.ssd import ParameterSet, find_components, read_ssd

    from orchestrator.master.archives import (
        extract,
        name_problem,
        open_archive,
        parse_member,
        read_model_description,
    )

    with open_archive(ssp, what="an SSP package") as zf:  # before fmpy reads it
        parse_member(zf, SSD_FILE, ssp, tree=False)
    ssd = read_ssd(str(ssp))
    out = ParameterSet(name="parameters")
    unzip = None
    try:
        for comp in find_components(ssd.system):
            for binding in comp.parameterBindings:
                for pset in binding.parameterValues:
                    for p in pset.parameters:
                        value: Any = p.value
                        if p.type == "String":
                            if name_problem(comp.source, path=True):
                                raise UserError(f"{ssp}: component source {comp.source!r} refused")
                            if unzip is None:
                                unzip = extract(ssp, prefix="awe-cosim-ssp-")
                            md = read_model_description(unzip.joinpath(*comp.source.split("/")))
                            start = {v.name: v.start for v in md.modelVariables}.get(p.name)
                            if str(start) == str(value):
                                continue
                            raise ValueError(
                                f"{comp.name}.{p.name} = {value!r} differs from the FMU's default "
                                f"{start!r}; fmpy's simulate_ssp cannot set String variables"
                            )
                        if p.type == "Real":
                            value = float(value)
                        elif p.type == "Integer":
                            value = int(value)
                        elif p.type == "Boolean":
                            value = 1.0 if str(value).lower() in ("true", "1") else 0.0
                        p_new = type(p)(name=f"{comp.name}.{p.name}")
                        p_new.type, p_new.value = p.type, value
                        out.parameters.append(p_new)
    finally:
        if unzip is not None:
            shutil.rmtree(unzip, ignore_errors=True)
    return out


# ---------------------------------------------------------------------------- import

#: libcosim's (OSP) annotation of the default experiment: its fixed-step (Jacobi) step.
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
_OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSV_TYPE = "application/x-ssp-parameter-set"
SSD_FILE = "SystemStructure.ssd"


def _local(e: ET.Element) -> tuple[str, str]:
    """(namespace prefix of NS or the URI, local name) of an element."""
    tag = e.tag
    if not isinstance(tag, str) or not tag.startswith("{"):
        return "", str(tag)
    uri, _, name = tag[1:].partition("}")
    prefix = next((k for k, v in NS.items() if v == uri), uri)
    return prefix, name


def _children(e: ET.Element | None, prefix: str, name: str) -> list[ET.Element]:
    return [] if e is None else [c for c in e if _local(c) == (prefix, name)]


def _child(e: ET.Element | None, prefix: str, name: str) -> ET.Element | None:
    found = _children(e, prefix, name)
    return found[0] if found else None


def _boolean(text: str) -> bool:
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise ValueError(f"{text!r} is not an xs:boolean")


def _unit_factor(
    from_unit: str | None, to_unit: str | None, units: Mapping[str, dict[str, float]]
) -> float:
    """Factor converting a value in ``from_unit`` to ``to_unit`` (SSP unit conversion).

    From the ``ssd:Units`` base units when both are defined there, else from the units
    the master knows (:data:`orchestrator.master.connections.UNITS`).

    Raises
    ------
    ValueError
        Different dimensions, an offset (affine conversion), or an unknown unit.
    """
    from orchestrator.master.connections import expected_scale

    if not from_unit or not to_unit or from_unit == to_unit:
        return 1.0
    if from_unit in units and to_unit in units:
        a, b = units[from_unit], units[to_unit]
        dims = [k for k in _BASE_UNITS]
        if any(a.get(k, 0) != b.get(k, 0) for k in dims):
            raise ValueError(f"incompatible units {from_unit!r} and {to_unit!r}")
        if a.get("offset", 0.0) or b.get("offset", 0.0):
            raise ValueError(
                f"{from_unit!r} -> {to_unit!r} has an offset (affine conversions are not supported)"
            )
        return a.get("factor", 1.0) / b.get("factor", 1.0)
    factor = expected_scale(from_unit, to_unit)
    if factor is None:
        raise ValueError(
            f"cannot convert {from_unit!r} to {to_unit!r} (unit not defined in ssd:Units)"
        )
    return factor


class _SsdReader:
    """Reads one package into the plain data of a ``kind: system`` scenario."""

    def __init__(
        self, zf: zipfile.ZipFile, extract_dir: Path, problems: list[Problem], source: str
    ):
        self.zf = zf
        self.source = source
        self.names = set(zf.namelist())
        self.extract_dir = extract_dir
        self.problems = problems
        self.units: dict[str, dict[str, float]] = {}
        # component -> connector name -> (kind, unit)
        self.connectors: dict[str, dict[str, tuple[str, str | None]]] = {}
        self.parameters: dict[str, dict[str, Any]] = {}
        self.fmus: dict[str, Path] = {}
        self.copies: dict[str, Path] = {}  # package member -> its copy

    def problem(self, where: str, message: str) -> None:
        self.problems.append(Problem(where, message))

    # -- package members
    def member(self, uri: str, where: str) -> str | None:
        """The zip member of a relative URI (relative to SystemStructure.ssd: the root)."""
        from urllib.parse import unquote, urlparse

        parsed = urlparse(uri)
        if parsed.scheme or parsed.netloc or parsed.fragment or uri.startswith("/"):
            self.problem(where, f"source {uri!r}: only files inside the package are supported")
            return None
        path = unquote(parsed.path)
        while path.startswith("./"):
            path = path[2:]
        if ".." in Path(path).parts or path not in self.names:
            self.problem(where, f"source {uri!r}: no such file in the package")
            return None
        return path

    def read(self, root: ET.Element) -> dict[str, Any]:
        if _local(root) != ("ssd", "SystemStructureDescription"):
            self.problem(
                SSD_FILE, f"root element {root.tag!r} is not ssd:SystemStructureDescription"
            )
            return {}
        version = root.get("version", "")
        if not version.startswith("1."):
            self.problem(SSD_FILE, f"SSP version {version!r} is not supported (SSP 1.0 only)")
            return {}
        for unit in _children(_child(root, "ssd", "Units"), "ssc", "Unit"):
            base = _child(unit, "ssc", "BaseUnit")
            attrs = {} if base is None else dict(base.attrib)
            try:
                self.units[unit.get("name", "")] = {k: float(v) for k, v in attrs.items()}
            except ValueError:
                self.problem(f"Units/Unit {unit.get('name')!r}", f"invalid BaseUnit {attrs}")
        system = _child(root, "ssd", "System")
        if system is None:
            self.problem(SSD_FILE, "no ssd:System")
            return {}
        data: dict[str, Any] = {
            "name": root.get("name") or system.get("name") or "system",
            "kind": "system",
            "description": f"SSP package, system {system.get('name')!r}",
        }
        data["units"] = self.elements(system)
        self.system_bindings(system)
        for unit in data["units"]:
            if self.parameters.get(unit["name"]):
                unit["parameters"] = self.parameters[unit["name"]]
        data["connections"] = self.connections(system)
        data.update(self.experiment(_child(root, "ssd", "DefaultExperiment")))
        return data

    # -- components
    def elements(self, system: ET.Element) -> list[dict[str, Any]]:
        units = []
        for e in list(_child(system, "ssd", "Elements") or []):
            kind = _local(e)[1]
            where = f"System/Elements/{kind} {e.get('name')!r}"
            if kind == "System":
                self.problem(where, "nested systems are not supported (flat systems of FMUs only)")
                continue
            if kind != "Component":
                self.problem(where, f"ssd:{kind} is not supported (components only)")
                continue
            unit = self.component(e, where)
            if unit is not None:
                units.append(unit)
        return units

    def component(self, e: ET.Element, where: str) -> dict[str, Any] | None:
        name = e.get("name")
        if not name:
            self.problem(where, "a component needs a name")
            return None
        ctype = e.get("type", FMU_TYPE)
        if ctype != FMU_TYPE:
            self.problem(where, f"type {ctype!r} is not supported (FMUs only: {FMU_TYPE})")
            return None
        impl = e.get("implementation", "any")
        if impl not in ("any", "CoSimulation"):
            self.problem(where, f"implementation {impl!r} is not supported (co-simulation FMUs)")
            return None
        from orchestrator.master.archives import copy_member, name_problem

        why = name_problem(name)
        if why is not None:
            self.problem(where, f"the component's name {why} ({FILE_NAME_EXPECTED})")
            return None
        if name in self.fmus:
            self.problem(where, "a second component of this name")
            return None
        member = self.member(e.get("source", ""), where)
        if member is None:
            return None
        # the package's members were checked when it was opened; each FMU is copied
        # once (components may share it) into a numbered folder of its own inside the
        # private extraction folder
        target = self.copies.get(member)
        if target is None:
            # (under its name in the package, which messages then show)
            target = self.extract_dir.joinpath(str(len(self.copies)), *member.split("/"))
            target.parent.mkdir(parents=True)
            copy_member(self.zf, member, self.source, target)
            self.copies[member] = target
        self.fmus[name] = target
        conns: dict[str, tuple[str, str | None]] = {}
        for c in _children(_child(e, "ssd", "Connectors"), "ssd", "Connector"):
            typ = next(iter(c), None)
            conns[c.get("name", "")] = (c.get("kind", ""), None if typ is None else typ.get("unit"))
        self.connectors[name] = conns
        self.parameters[name] = {}
        for j, b in enumerate(
            _children(_child(e, "ssd", "ParameterBindings"), "ssd", "ParameterBinding")
        ):
            for pname, value in self.binding(b, f"{where}/ParameterBinding[{j}]"):
                self.parameters[name][pname] = value
        unit: dict[str, Any] = {"name": name, "fmu": str(target)}
        return unit

    # -- parameters
    def binding(self, b: ET.Element, where: str) -> list[tuple[str, Any]]:
        btype = b.get("type", SSV_TYPE)
        if btype != SSV_TYPE:
            self.problem(where, f"type {btype!r} is not supported (parameter sets: {SSV_TYPE})")
            return []
        if _child(b, "ssd", "ParameterMapping") is not None:
            self.problem(where, "ssd:ParameterMapping is not supported")
            return []
        if b.get("source"):
            member = self.member(b.get("source", ""), where)
            if member is None:
                return []
            from orchestrator.master.archives import parse_member

            try:
                pset = parse_member(self.zf, member, self.source, label=member)
            except UserError as exc:
                self.problem(where, str(exc).removeprefix(f"{self.source}: "))
                return []
        else:
            pset = _child(_child(b, "ssd", "ParameterValues"), "ssv", "ParameterSet")
            if pset is None:
                self.problem(where, "no source and no inline ssv:ParameterSet")
                return []
        if _local(pset) != ("ssv", "ParameterSet"):
            self.problem(where, f"{pset.tag!r} is not an ssv:ParameterSet")
            return []
        prefix = b.get("prefix", "")
        out = []
        for p in _children(_child(pset, "ssv", "Parameters"), "ssv", "Parameter"):
            pwhere = f"{where}/Parameter {p.get('name')!r}"
            value_e = next(iter(p), None)
            if value_e is None:
                self.problem(pwhere, "no value")
                continue
            typ = _local(value_e)[1]
            text = value_e.get("value", "")
            try:
                if typ == "Real":
                    value: Any = float(text)
                    if value_e.get("unit"):
                        value = ("unit", value, value_e.get("unit"))
                elif typ == "Integer":
                    value = int(text)
                elif typ == "Boolean":
                    value = _boolean(text)
                elif typ == "String":
                    value = text
                else:
                    self.problem(
                        pwhere,
                        f"ssv:{typ} values are not supported (Real, Integer, Boolean, String)",
                    )
                    continue
            except ValueError:
                self.problem(pwhere, f"invalid {typ} value {text!r}")
                continue
            out.append((prefix + p.get("name", ""), value))
        return out

    def system_bindings(self, system: ET.Element) -> None:
        """System-level bindings: names ``component.variable``."""
        comps = sorted(self.fmus, key=len, reverse=True)
        bindings = _children(_child(system, "ssd", "ParameterBindings"), "ssd", "ParameterBinding")
        for j, b in enumerate(bindings):
            where = f"System/ParameterBinding[{j}]"
            for name, value in self.binding(b, where):
                comp = next((c for c in comps if name.startswith(c + ".")), None)
                if comp is None:
                    self.problem(
                        where, f"parameter {name!r} names no component (component.variable)"
                    )
                    continue
                self.parameters[comp][name[len(comp) + 1 :]] = value
        # values with a unit: converted to the unit of the FMU's variable
        for comp, values in self.parameters.items():
            if not any(isinstance(v, tuple) for v in values.values()):
                continue
            md = _model_description(self.fmus[comp])
            var_units = {
                v.name: v.unit or (v.declaredType.unit if v.declaredType is not None else None)
                for v in md.modelVariables
            }
            for key, v in list(values.items()):
                if not isinstance(v, tuple):
                    continue
                try:
                    values[key] = v[1] * _unit_factor(v[2], var_units.get(key), self.units)
                except ValueError as exc:
                    self.problem(f"Component {comp!r}/Parameter {key!r}", str(exc))
                    del values[key]

    # -- connections
    def connections(self, system: ET.Element) -> list[dict[str, Any]]:
        out = []
        for j, c in enumerate(_children(_child(system, "ssd", "Connections"), "ssd", "Connection")):
            ends = [
                (c.get("startElement"), c.get("startConnector")),
                (c.get("endElement"), c.get("endConnector")),
            ]
            a, b = (".".join(map(str, end)) for end in ends)
            where = f"System/Connection[{j}] ({a} -> {b})"
            if any(el is None for el, _ in ends):
                self.problem(where, "connections to the system's own connectors are not supported")
                continue
            info = []
            for el, con in ends:
                if el not in self.connectors:
                    self.problem(where, f"no component named {el!r}")
                    break
                if con not in self.connectors[el]:
                    self.problem(where, f"component {el!r} declares no connector {con!r}")
                    break
                info.append(self.connectors[el][con])
            if len(info) != 2:
                continue
            kinds = (info[0][0], info[1][0])
            if kinds == ("input", "output"):
                ends.reverse()
                info.reverse()
            elif kinds != ("output", "input"):
                self.problem(
                    where,
                    f"connector kinds {kinds}: only output -> input connections are supported",
                )
                continue
            factor, offset, transformed = 1.0, 0.0, False
            for t in c:
                kind = _local(t)
                if kind == ("ssc", "LinearTransformation"):
                    try:
                        factor = float(t.get("factor", "1.0"))
                        offset = float(t.get("offset", "0.0"))
                    except ValueError:
                        self.problem(where, f"invalid LinearTransformation {dict(t.attrib)}")
                        break
                    transformed = True
                elif kind[0] == "ssc" and kind[1].endswith("Transformation"):
                    self.problem(
                        where, f"ssc:{kind[1]} is not supported (LinearTransformation only)"
                    )
                    break
            else:
                if offset != 0.0:
                    self.problem(
                        where,
                        f"LinearTransformation offset {offset!r} is not supported (factor only)",
                    )
                    continue
                try:
                    suppress = _boolean(c.get("suppressUnitConversion", "false"))
                except ValueError as exc:
                    self.problem(where, f"suppressUnitConversion: {exc}")
                    continue
                conv = 1.0
                converted = not suppress and info[0][1] and info[1][1] and info[0][1] != info[1][1]
                if converted:
                    try:
                        conv = _unit_factor(info[0][1], info[1][1], self.units)
                    except ValueError as exc:
                        self.problem(where, str(exc))
                        continue
                entry: dict[str, Any] = {
                    "from": f"{ends[0][0]}.{ends[0][1]}",
                    "to": f"{ends[1][0]}.{ends[1][1]}",
                }
                if transformed or converted:
                    # SSP: the unit conversion first, then the transformation
                    entry["scale"] = conv * factor
                mode = self.connection_mode(c)
                if mode is not None:
                    entry["mode"] = mode
                out.append(entry)
        return out

    @staticmethod
    def connection_mode(c: ET.Element) -> str | None:
        for ann in _children(_child(c, "ssd", "Annotations"), "ssc", "Annotation"):
            if ann.get("type") == ANNOTATION_TYPE:
                for e in ann:
                    if _local(e)[1] == "Input" and e.get("mode"):
                        return e.get("mode")
        return None

    # -- experiment
    def experiment(self, de: ET.Element | None) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if de is None:
            return out
        try:
            start = float(de.get("startTime", "0"))
            stop = None if de.get("stopTime") is None else float(de.get("stopTime", ""))
        except ValueError:
            self.problem("DefaultExperiment", f"invalid start/stop time {dict(de.attrib)}")
            return out
        sim: dict[str, Any] = {}
        if start:
            sim["start_s"] = start
        if stop is not None:
            sim["duration_s"] = stop - start
        if sim:
            out["simulation"] = sim
        coupling: dict[str, Any] = {}
        for ann in _children(_child(de, "ssd", "Annotations"), "ssc", "Annotation"):
            if ann.get("type") == ANNOTATION_TYPE:
                coupling.update(self.coupling_annotation(ann))
            elif ann.get("type") == OSP_ANNOTATION_TYPE:
                algo = ann.find(f"{{{_OSP_NS}}}Algorithm/{{{_OSP_NS}}}FixedStepAlgorithm")
                if algo is not None and algo.get("baseStepSize"):
                    try:
                        coupling.setdefault("step_s", float(algo.get("baseStepSize", "")))
                    except ValueError:
                        self.problem(
                            "DefaultExperiment", "invalid osp:FixedStepAlgorithm baseStepSize"
                        )
                    coupling.setdefault("scheme", jacobi.NAME)  # libcosim's fixed-step algorithm
            else:
                log.debug("SSP annotation %r ignored", ann.get("type"))
        if coupling:
            out["coupling"] = coupling
        return out

    def coupling_annotation(self, ann: ET.Element) -> dict[str, Any]:
        e = next((x for x in ann if _local(x)[1] == "Coupling"), None)
        if e is None:
            return {}
        convert = {
            "communicationStep": ("step_s", float),
            "scheme": ("scheme", str),
            "extrapolationOrder": ("extrapolation_order", int),
            "sequence": ("sequence", str.split),
            "maxIterations": ("max_iterations", int),
            "tolerance": ("tolerance", float),
            "relaxation": ("relaxation", float),
        }
        out: dict[str, Any] = {}
        for attr, text in e.attrib.items():
            if attr not in convert:
                continue
            key, func = convert[attr]
            try:
                out[key] = func(text)
            except ValueError:
                self.problem(
                    f"DefaultExperiment/Annotation {ANNOTATION_TYPE}", f"invalid {attr} {text!r}"
                )
        return out


def read_ssp(path: str | Path, extract_dir: str | Path | None = None) -> dict[str, Any]:
    """An SSP 1.0 package as the plain data of a ``kind: system`` scenario.

    Components are FMUs, copied into a new private folder (in the temporary directory,
    removed when the process ends; in a new folder inside ``extract_dir`` if given),
    never beside the package: the package's members are checked first
    (:func:`orchestrator.master.archives.open_archive`: names, kinds, sizes), its XML
    read bounded and without DOCTYPE (:func:`orchestrator.master.archives.parse_xml`),
    and a component's name must be a file name. Parameter values from inline or ``.ssv``
    parameter bindings (of the components or of the system, ``component.variable``),
    connections with their ``LinearTransformation`` factor and SSP unit conversion as
    the ``scale``, the run from ``DefaultExperiment`` and the communication step and
    coupling settings from its annotations (ours, or libcosim's
    ``osp:FixedStepAlgorithm``). See ``docs/interoperability.md`` for what is refused
    and for the limits.

    Raises
    ------
    UserError
        The file is not an SSP package.
    ScenarioError
        Every part of the package that is not supported, each with its place in the SSD.
    """
    import atexit
    import shutil
    import tempfile

    from orchestrator.master.archives import open_archive, parse_member

    p = Path(path)
    if not p.is_file():
        raise UserError(f"{p}: SSP package not found")
    problems: list[Problem] = []
    with open_archive(p, what="an SSP package") as zf:
        if SSD_FILE not in zf.NameToInfo:
            raise UserError(f"{p}: not an SSP package (no {SSD_FILE})")
        root = parse_member(zf, SSD_FILE, p)
        if extract_dir is not None:
            Path(extract_dir).mkdir(parents=True, exist_ok=True)
        dest = Path(tempfile.mkdtemp(prefix="awe-cosim-ssp-", dir=extract_dir))
        try:
            data = _SsdReader(zf, dest, problems, str(p)).read(root)
        except BaseException:
            shutil.rmtree(dest, ignore_errors=True)
            raise
    if problems:
        shutil.rmtree(dest, ignore_errors=True)
        raise ScenarioError(str(p), problems)
    atexit.register(shutil.rmtree, dest, ignore_errors=True)
    return data


def load_ssp(path: str | Path, overrides: Sequence[str] = ()) -> Any:
    """Read an SSP package and apply ``--set`` overrides into a system scenario.

    The package becomes the data of a ``kind: system`` scenario (:func:`read_ssp`);
    overrides (``coupling.scheme=...``, ``coupling.step_s=...``,
    ``simulation.duration_s=...``, ``output.record=[...]``) are applied to it and the
    result is validated like a scenario file
    (:func:`orchestrator.scenario.system.system_from_data`).

    Raises
    ------
    UserError, ScenarioError
    """
    from orchestrator.scenario.model import parse_override
    from orchestrator.scenario.schema import set_dotted
    from orchestrator.scenario.system import system_from_data

    data = read_ssp(path)
    for text in overrides:
        key, value = parse_override(text)
        if key.split(".")[0] in ("units", "connections", "kind"):
            raise ScenarioError(
                str(path), [Problem(key, "cannot be overridden in an SSP package (edit the .ssd)")]
            )
        set_dotted(data, key, value)
    if "duration_s" not in data.get("simulation", {}):
        raise ScenarioError(
            str(path),
            [
                Problem(
                    "simulation.duration_s",
                    "the package has no DefaultExperiment stopTime: give "
                    "--set simulation.duration_s=...",
                )
            ],
        )
    if "step_s" not in data.get("coupling", {}):
        log.warning(
            "%s: no communication step in the package; coupling.step_s = 0.05 s "
            "(use --set coupling.step_s=...)",
            path,
        )
    return system_from_data(data, str(path))


__all__ = [
    "SspComponent",
    "SspNameError",
    "check_name",
    "fmpy_parameter_set",
    "load_ssp",
    "read_ssp",
    "system_structure",
    "write_ssp",
]
