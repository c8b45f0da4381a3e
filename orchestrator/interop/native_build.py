"""Build the native FMUs ``AWEKite`` and ``SparPlatform``: no Python at run time.

The pipeline (``docs/native_fmus.md``):

1. The FMI variables are derived from the units' ports and parameter records
   (:mod:`kite_unit.ports`, :mod:`platform_unit.ports`; the parameters flattened exactly
   as the pythonfmu FMUs flatten them, by the same ``parameter_slots`` of
   ``fmus/fmi_support.py``): the same names, value references, types, causalities,
   variabilities, units, descriptions and start values.
2. A C header ``awe_model.h`` is generated from them: the variable table, one
   ``VR_<name>`` macro per variable (``kite.tether_length_m`` -> ``VR_kite_tether_length_m``)
   and one ``AWE_CHOICE_<name>_<choice>`` per choice of a string parameter, so the C
   sources (``fmus/native/``) never number a port or a choice themselves.
3. For the platform, everything computed with scipy or from the hydrodynamic database
   (the step matrix of the exact discretisation, X(omega) at the wave heading, the drag
   description and the heights of its kinematics, the mooring rows) is written to
   ``resources/platform.bin`` (:func:`platform_resource`), a blob of float64 the glue
   loads into the unit's buffer. The platform parameters that enter those (the
   *build-fixed* parameters, :data:`PLATFORM_FIXED`) keep the values of the build: the
   FMU declares them with those start values and refuses other values at
   initialization, naming the parameter.
4. Each FMU is its unit's numba kernels compiled ahead of time for the host
   (:mod:`orchestrator.interop.numba_native`; :mod:`kite_unit.native_fmu`,
   :mod:`platform_unit.native_fmu`: the wave realisation and the step of the platform
   are the unit's own kernels) linked with the unit-agnostic glue (``fmi2_glue.c``,
   ``kernel_unit.c``) and the generated ``awe_kernel.h`` (state size, message texts, the
   size kernel and resource of a unit whose buffer depends on its parameters): a binary
   FMU for the host's platform, recording the numba and llvmlite versions that built it.
   There is no source FMU: the physics is not C.
5. ``modelDescription.xml`` goes through the same post-processing as the pythonfmu FMUs
   (:func:`orchestrator.interop.fmu_build.postprocess_model_description`: units, model
   structure, the content hash).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.util
import json
import logging
import os
import re
import shutil
import sys
import tempfile
import uuid
import zipfile
from collections.abc import Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np

from kite_unit import ports as kite_ports
from orchestrator.interop import numba_native
from orchestrator.interop.fmu_build import (
    FmuBuildError,
    _tree_fmu_dir,
    default_out_dir,
    fmu_out_dir,
    fmu_source_dir,
    postprocess_model_description,
)
from platform_unit import ports as platform_ports

log = logging.getLogger(__name__)

#: Version of the native build format (part of the content hash).
NATIVE_BUILD_FORMAT = 3
#: The resource file of the native platform FMU.
PLATFORM_RESOURCE = "platform.bin"
#: Platform parameters fixed when the FMU is built (they enter the matrices, the
#: excitation coefficients or the drag description computed by the build).
PLATFORM_FIXED: tuple[str, ...] = (
    "platform.database",
    "platform.internal_step_s",
    "platform.mooring_damping",
    "platform.mooring_mass",
    "platform.radiation_method",
    "platform.radiation_order",
    "platform.viscous_drag",
    "platform.hull_drag_coefficient",
    "platform.keel_drag_coefficient",
    "platform.drag_strips",
    "platform.drag_wave_kinematics",
    "platform.mooring_set",
    "waves.heading",
    "waves.heading_unit",
)
#: The records check these for >= 0 themselves; the bound makes the null sentinel safe
#: (as in the pythonfmu platform FMU).
PLATFORM_EXTRA_META = {
    "platform.mooring_damping": {"min": 0.0},
    "platform.mooring_mass": {"min": 0.0},
}

#: The native FMUs, each compiled from its unit's numba kernels (binary only): the kernel
#: module (its ``fmu_entry_points``, ``SIGNATURES``, ``MESSAGES`` and the state layout,
#: see :mod:`kite_unit.native_fmu` and :mod:`platform_unit.native_fmu`) and the Python
#: files whose code they compile.
KERNEL_UNITS = {
    "AWEKite": (
        "kite_unit.native_fmu",
        ("dynamics.py", "native_fmu.py", "ports.py", "_jit.py"),
    ),
    "SparPlatform": (
        "platform_unit.native_fmu",
        (
            "native_fmu.py",
            "kernel.py",
            "waves.py",
            "fft.py",
            "ports.py",
            "parameters.py",
            "_jit.py",
        ),
    ),
}
NATIVE_MODELS = ("AWEKite", "SparPlatform")
COMMON_SOURCES = ("fmi2_glue.c", "awe_unit.h")
KERNEL_GLUE = "kernel_unit.c"
DESCRIPTIONS = {
    "AWEKite": "Pumping AWE kite (traction phase): point mass, elastic tether, controller "
    "(native, compiled from the kite unit's numba kernels)",
    "SparPlatform": "Moored spar buoy: Cummins equation, quadratic viscous drag, JONSWAP "
    "waves, linear mooring (native, compiled from the platform unit's numba kernels)",
}


def native_source_dir() -> Path:
    """Folder of the C sources: ``fmus/native`` (or its installed copy)."""
    return fmu_source_dir() / "native"


def fmi_headers_dir() -> Path:
    """The FMI 2.0 headers shipped with fmpy (``fmpy/c-code``)."""
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.submodule_search_locations:
        raise FmuBuildError("native", "fmpy is not installed (its FMI 2.0 headers are needed)")
    path = Path(next(iter(spec.submodule_search_locations))) / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise FmuBuildError("native", f"no fmi2Functions.h in {path}")
    return path


@functools.cache
def _support() -> Any:
    """``fmus/fmi_support.py`` (the parameter flattening of the pythonfmu FMUs), under a
    private module name."""
    path = fmu_source_dir() / "fmi_support.py"
    spec = importlib.util.spec_from_file_location("_awe_native_fmi_support", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # (dataclasses look their module up there)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


# ---------------------------------------------------------------------- variables
@dataclasses.dataclass(frozen=True)
class Variable:
    """One FMI variable of a native FMU (value reference = position in the list)."""

    name: str
    type: str  # Real, Integer, Boolean, String
    causality: str  # input, output, parameter
    start: Any
    unit: str | None
    description: str
    minimum: float | None = None
    maximum: float | None = None
    exclusive_min: bool = False
    optional: bool = False
    fixed: bool = False
    choices: tuple[str, ...] = ()


_KIND_TYPES = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}


def _param_variables(slots: Sequence[Any], fixed: Sequence[str]) -> list[Variable]:
    sup = _support()
    out = []
    for s in slots:
        base = s.name.split("[")[0]
        meta = s.meta
        out.append(
            Variable(
                s.name,
                _KIND_TYPES[s.kind],
                "parameter",
                s.start,
                s.unit if s.kind == "real" and s.unit != "-" else None,
                sup.slot_description(s),
                meta.get("min") if s.kind in ("real", "integer") else None,
                meta.get("max") if s.kind in ("real", "integer") else None,
                bool(meta.get("exclusive_min", False)),
                s.optional,
                base in fixed,
                tuple(s.choices),
            )
        )
    return out


def _port_variables(inputs: Sequence[Any], outputs: Sequence[Any]) -> list[Variable]:
    return [
        *(Variable(p.name, "Real", "input", p.start, p.unit, p.description) for p in inputs),
        *(Variable(p.name, "Real", "output", 0.0, p.unit, p.description) for p in outputs),
    ]


def kite_variables() -> list[Variable]:
    """The variables of ``AWEKite``, in value-reference order (those of the pythonfmu FMU:
    the reeling inputs, reel speed and depower, after every other variable)."""
    slots = _support().parameter_slots(kite_ports.PARAMETER_GROUPS)
    return [
        *_port_variables(kite_ports.INPUTS, kite_ports.OUTPUTS),
        *_param_variables(slots, ()),
        *_port_variables(kite_ports.REELING_INPUTS, ()),
    ]


def platform_variables(fixed_values: Mapping[str, Any] | None = None) -> list[Variable]:
    """The variables of ``SparPlatform``, in value-reference order; the build-fixed
    parameters start at ``fixed_values`` (default: their defaults)."""
    slots = _support().parameter_slots(
        platform_ports.PARAMETER_GROUPS,
        platform_ports.PARAMETER_TUPLE_LENGTHS,
        PLATFORM_EXTRA_META,
    )
    params = _param_variables(slots, PLATFORM_FIXED)
    if fixed_values:
        params = [
            dataclasses.replace(v, start=fixed_values[v.name]) if v.name in fixed_values else v
            for v in params
        ]
    d = platform_ports.DURATION_PARAMETER
    duration = Variable(d.name, "Real", "parameter", d.start, d.unit, d.description)
    return [
        *_port_variables(platform_ports.INPUTS, platform_ports.FMU_OUTPUTS),
        *params,
        duration,
    ]


# ---------------------------------------------------------------------- C header
def c_identifier(name: str) -> str:
    """``VR_`` macro suffix of a variable name: ``planner.target_plus[0]`` ->
    ``planner_target_plus_0``."""
    return re.sub(r"_+$", "", re.sub(r"[^A-Za-z0-9]+", "_", name))


def _c_string(text: str) -> str:
    return json.dumps(text)  # a C string literal for printable ASCII


def _c_double(value: float | None) -> str:
    return "0.0" if value is None else repr(float(value))


def generate_header(model: str, guid: str, variables: Sequence[Variable]) -> str:
    """The C header ``awe_model.h`` of a native FMU."""
    n_in = sum(v.causality == "input" for v in variables)
    lines = [
        f"/* Generated by orchestrator.interop.native_build for {model}: do not edit. */",
        "#ifndef AWE_MODEL_H",
        "#define AWE_MODEL_H",
        '#include "awe_unit.h"',
        f"#define AWE_MODEL_NAME {_c_string(model)}",
        f"#define AWE_GUID {_c_string(guid)}",
        f"#define AWE_NV {len(variables)}",
        f"#define AWE_N_INPUTS {n_in}",
        f"#define AWE_NSTR {sum(v.type == 'String' for v in variables)}",
    ]
    for i, v in enumerate(variables):
        lines.append(f"#define VR_{c_identifier(v.name)} {i}")
        for k, choice in enumerate(v.choices):  # AWE_CHOICE_<variable>_<choice>: its index
            lines.append(f"#define AWE_CHOICE_{c_identifier(v.name)}_{c_identifier(choice)} {k}")
    choices: list[str] = []
    rows = []
    slot = 0
    types = {"Real": "AWE_REAL", "Integer": "AWE_INTEGER", "Boolean": "AWE_BOOLEAN"}
    types["String"] = "AWE_STRING"
    kinds = {"input": "AWE_INPUT", "output": "AWE_OUTPUT", "parameter": "AWE_PARAM"}
    for v in variables:
        flags = []
        if v.minimum is not None:
            flags.append("AWE_HAS_MIN")
        if v.exclusive_min:
            flags.append("AWE_EXCL_MIN")
        if v.maximum is not None:
            flags.append("AWE_HAS_MAX")
        if v.optional:
            flags.append("AWE_OPTIONAL")
        if v.fixed:
            flags.append("AWE_FIXED")
        if v.type == "String":
            start, start_str, str_slot = "0.0", _c_string(str(v.start)), slot
            slot += 1
        else:
            start, start_str, str_slot = _c_double(float(v.start)), "NULL", -1
        rows.append(
            f"    {{{_c_string(v.name)}, {types[v.type]}, {kinds[v.causality]}, "
            f"{' | '.join(flags) or '0'}, {start}, {start_str}, {_c_double(v.minimum)}, "
            f"{_c_double(v.maximum)}, {len(choices)}, {len(v.choices)}, {str_slot}}},"
        )
        choices.extend(v.choices)
    lines.append("static const char *const AWE_CHOICES[] = {")
    lines.extend(f"    {_c_string(c)}," for c in choices or [""])
    lines.append("};")
    lines.append("static const awe_var AWE_VARS[AWE_NV] = {")
    lines.extend(rows)
    lines.append("};")
    lines.append("#endif")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------- model description
def _start_text(v: Variable) -> str:
    if v.type == "Boolean":
        return "true" if v.start else "false"
    if v.type == "String":
        return str(v.start)
    if v.type == "Integer":
        return str(int(v.start))
    return (
        repr(float(v.start)).removesuffix(".0")
        if float(v.start).is_integer()
        else repr(float(v.start))
    )


def model_description(
    model: str,
    guid: str,
    variables: Sequence[Variable],
    sources: Sequence[str],
    generation_tool: str = "offshore-awe-cosim native build",
) -> bytes:
    """The raw ``modelDescription.xml`` (before :func:`postprocess_model_description`);
    ``sources``: the C files shipped (none: no ``SourceFiles`` element)."""
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": model,
            "guid": guid,
            "generationTool": generation_tool,
            "generationDateAndTime": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "variableNamingConvention": "structured",
            "description": DESCRIPTIONS[model],
            "author": "offshore-awe-cosim developers",
            "version": "0.1.0",
        },
    )
    cs = ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": model,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
        },
    )
    if any(name.endswith(".c") for name in sources):
        files = ET.SubElement(cs, "SourceFiles")
        for name in sources:
            if name.endswith(".c"):
                ET.SubElement(files, "File", name=name)
    cats = ET.SubElement(root, "LogCategories")
    for name, text in (
        ("logStatusWarning", "Log messages with fmi2Warning status."),
        ("logStatusError", "Log messages with fmi2Error status."),
        ("logStatusFatal", "Log messages with fmi2Fatal status."),
        ("logAll", "Log all messages."),
    ):
        ET.SubElement(cats, "Category", name=name, description=text)
    mv = ET.SubElement(root, "ModelVariables")
    for i, v in enumerate(variables):
        attrib = {"name": v.name, "valueReference": str(i)}
        if v.description:
            attrib["description"] = v.description
        attrib["causality"] = v.causality
        if v.causality == "parameter":
            attrib.update(variability="fixed", initial="exact")
        elif v.causality == "output":
            attrib.update(variability="continuous", initial="calculated")
        else:
            attrib["variability"] = "continuous"
        sv = ET.SubElement(mv, "ScalarVariable", attrib)
        t = {}
        if v.causality != "output":
            t["start"] = _start_text(v)
        if v.type == "Real" and v.unit:
            t["unit"] = v.unit
        ET.SubElement(sv, v.type, t)
    ET.SubElement(root, "ModelStructure")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_description(model: str, sources: Sequence[str]) -> bytes:
    """``sources/buildDescription.xml``: one build configuration with every C file."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    conf = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model)
    fs = ET.SubElement(conf, "SourceFileSet", language="C99")
    for name in sources:
        if name.endswith(".c"):
            ET.SubElement(fs, "SourceFile", name=name)
    ET.SubElement(conf, "Library", name="m")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


# ---------------------------------------------------------------------- platform data
def platform_fixed_values(scenario: Any | None) -> dict[str, Any]:
    """The build-fixed platform parameters (FMI names and values) of a scenario (default
    records if None)."""
    from orchestrator.interop.fmu_build import flatten_parameters
    from platform_unit.parameters import PlatformParameters, WaveParameters

    platform = scenario.platform if scenario is not None else PlatformParameters()
    waves = scenario.waves if scenario is not None else WaveParameters()
    values = {**flatten_parameters("platform", platform), **flatten_parameters("waves", waves)}
    out = {}
    for v in platform_variables():
        base = v.name.split("[")[0]
        if v.fixed:
            out[v.name] = values.get(v.name, v.start) if base in PLATFORM_FIXED else v.start
            if v.type == "String" and out[v.name] is None:
                out[v.name] = ""
    return out


def platform_resource(scenario: Any | None) -> bytes:
    """``resources/platform.bin`` for the build-fixed parameters of ``scenario``: the blob
    of :func:`platform_unit.native_fmu.resource_blob` (float64, little endian)."""
    from platform_unit import drag as _drag
    from platform_unit import native_fmu
    from platform_unit.cummins import CumminsModel
    from platform_unit.parameters import PlatformParameters, WaveParameters

    params = scenario.platform if scenario is not None else PlatformParameters()
    waves = scenario.waves if scenario is not None else WaveParameters()
    # the matrices only: the FMU realises its own waves (a still record of 8 steps here)
    still = WaveParameters(enabled=False, record_length_s=max(1.0, 8 * params.internal_step_s))
    model = CumminsModel(params, still, db=None)
    db = model.db
    kinematics = None
    if model.drag is not None and params.drag_wave_kinematics:
        kinematics = _drag.kinematics_points(params, db)
    drag = (
        None
        if model.drag is None
        else _drag.drag_array(params, db, waves.heading_rad)  # at the wave heading
    )
    blob = native_fmu.resource_blob(
        model.step_matrix,
        model.dt,
        np.ascontiguousarray(db.omega, dtype=float),
        db.excitation_at(waves.heading_rad),
        drag,
        kinematics,
        model.mooring_rows,
    )
    return np.ascontiguousarray(blob, dtype="<f8").tobytes()


# ---------------------------------------------------------------------- build
def generate_kernel_header(module: Any, args: Sequence[Any] = ()) -> str:
    """The C header ``awe_kernel.h`` of a unit compiled from its kernels: the size of the
    fixed part of its state (what the FMU state saves), where its messages are, their
    texts, and for a unit whose buffer depends on its parameters (a ``kernel_header``
    function in ``module``, called with the factory's ``args``) the slot the glue writes
    the buffer's length to and the resource file it loads after the fixed part."""
    if hasattr(module, "kernel_header"):
        info = module.kernel_header(*args)
    else:
        info = {
            "state_size": module.STATE_SIZE,
            "msg_count": module.S_MSG_COUNT,
            "msg0": module.S_MSG,
        }
    lines = [
        "/* Generated by orchestrator.interop.native_build: do not edit. */",
        "#ifndef AWE_KERNEL_H",
        "#define AWE_KERNEL_H",
        f"#define AWE_STATE_SIZE {info['state_size']}",
        f"#define AWE_MSG_COUNT {info['msg_count']}",
        f"#define AWE_MSG0 {info['msg0']}",
        f"#define AWE_MSG_MAX {module.MSG_MAX}",
        f"#define AWE_MSG_WIDTH {module.MSG_WIDTH}",
        f"#define AWE_KERNEL_ERROR {module.ERROR}",
    ]
    if "size_slot" in info:  # a size kernel: the buffer follows the parameters
        lines += [
            "#define AWE_HAS_SIZE 1",
            f"#define AWE_SIZE_SLOT {info['size_slot']}",
            f"#define AWE_RESOURCE {_c_string(info['resource'])}",
        ]
    lines += [
        "typedef struct { int code, error; const char *format; } awe_message;",
        "static const awe_message AWE_MESSAGES[] = {",
    ]
    for code, (severity, fmt) in sorted(module.MESSAGES.items()):
        lines.append(f"    {{{code}, {int(severity == 'error')}, {_c_string(fmt)}}},")
    lines += ["};", "#endif"]
    return "\n".join(lines) + "\n"


#: Shared libraries compiled from kernels in this process, by content hash (a build
#: compiles the kernels in a fresh process: a few seconds).
_KERNEL_LIBRARIES: dict[str, bytes] = {}
#: The kernels' object files compiled in this process, by the hash of what they are
#: compiled from (the kernel sources, the factory's arguments, the toolchain): builds of
#: the same unit for other build-fixed values only link them again.
_KERNEL_OBJECTS: dict[str, dict[str, bytes]] = {}


def _kernel_digest(name: str, versions: Mapping[str, str], target: Any) -> list[bytes]:
    module, files = KERNEL_UNITS[name]
    package = Path(importlib.util.find_spec(module.split(".")[0]).origin).parent  # type: ignore[arg-type]
    parts = [(package / f).read_bytes() for f in files]
    parts.append(Path(numba_native.__file__).read_bytes())
    parts.append(json.dumps([dict(versions), dataclasses.astuple(target)]).encode())
    return parts


def build_native_fmu(
    name: str, out_dir: str | Path, *, scenario: Any | None = None, file_name: str | None = None
) -> Path:
    """Build the native ``AWEKite`` or ``SparPlatform`` FMU into ``out_dir``: the unit's
    numba kernels compiled for the host (:mod:`orchestrator.interop.numba_native`) with
    the unit-agnostic C glue.

    Parameters
    ----------
    name : {"AWEKite", "SparPlatform"}
    out_dir : path
        Destination folder; the file is ``<name>.fmu`` (or ``file_name``).
    scenario : Scenario, optional
        For the platform: the build-fixed parameters (:data:`PLATFORM_FIXED`) take its
        values (default: the defaults).

    Returns
    -------
    Path
        The FMU.
    """
    if name not in NATIVE_MODELS:
        raise FmuBuildError(name, "unknown native FMU (known: " + ", ".join(NATIVE_MODELS) + ")")
    src = native_source_dir()
    resources: dict[str, bytes] = {}
    fixed: dict[str, Any] = {}
    generated: dict[str, str] = {}
    versions = numba_native.check_toolchain(name)
    target = numba_native.host_target()
    kernel_module = importlib.import_module(KERNEL_UNITS[name][0])
    sources = [*COMMON_SOURCES, KERNEL_GLUE]
    if name == "AWEKite":
        variables = kite_variables()
        extra_args: tuple[Any, ...] = ()
    else:
        fixed = platform_fixed_values(scenario)
        variables = platform_variables(fixed)
        resources[PLATFORM_RESOURCE] = platform_resource(scenario)
        blob = np.frombuffer(resources[PLATFORM_RESOURCE], dtype="<f8")
        extra_args = (int(blob[kernel_module.R_N]),)  # the states of the blob
    args = ([[v.name, list(v.choices)] for v in variables], len(variables), *extra_args)
    generated["awe_kernel.h"] = generate_kernel_header(kernel_module, args)
    digest = hashlib.sha256()
    digest.update(f"native-{NATIVE_BUILD_FORMAT}-{name}".encode())
    for s in sources:
        digest.update((src / s).read_bytes())
    digest.update(Path(__file__).read_bytes())
    digest.update(repr([dataclasses.astuple(v) for v in variables]).encode())
    for key in sorted(resources):
        digest.update(resources[key])
    for part in _kernel_digest(name, versions, target):
        digest.update(part)
    digest.update(repr(extra_args).encode())
    source_hash = digest.hexdigest()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"offshore-awe-cosim/{source_hash}")) + "}"
    generated["awe_model.h"] = generate_header(name, guid, variables)
    out = fmu_out_dir(out_dir, name)
    with tempfile.TemporaryDirectory(prefix=f"awe_native_{name}_") as tmp:
        stage = Path(tmp)
        for s in sources:
            shutil.copyfile(src / s, stage / s)
        for key, text in generated.items():
            (stage / key).write_text(text, encoding="utf-8")
        platform_dir, lib_name = target.platform, f"{name}{target.suffix}"
        lib = stage / lib_name
        if source_hash in _KERNEL_LIBRARIES:
            lib.write_bytes(_KERNEL_LIBRARIES[source_hash])
        else:
            spec = numba_native.KernelSpec(
                KERNEL_UNITS[name][0], "fmu_entry_points", args, kernel_module.SIGNATURES
            )
            kernel_hash = hashlib.sha256(
                b"".join(_kernel_digest(name, versions, target)) + repr(args).encode()
            ).hexdigest()
            if kernel_hash in _KERNEL_OBJECTS:
                (stage / "kernels").mkdir()
                objects = []
                for key, data in _KERNEL_OBJECTS[kernel_hash].items():
                    objects.append(stage / "kernels" / f"{key}.o")
                    objects[-1].write_bytes(data)
            else:
                objects = numba_native.compile_kernels(spec, stage / "kernels", target, name)
                _KERNEL_OBJECTS[kernel_hash] = {o.stem: o.read_bytes() for o in objects}
            numba_native.link_shared(
                name,
                [stage / s for s in sources if s.endswith(".c")],
                objects,
                [stage, fmi_headers_dir()],
                lib,
            )
            _KERNEL_LIBRARIES[source_hash] = lib.read_bytes()
        tool = (
            "offshore-awe-cosim native build ("
            + ", ".join(f"{k} {v}" for k, v in versions.items())
            + f", {target.triple}, cpu {target.cpu})"
        )
        xml = model_description(name, guid, variables, [], generation_tool=tool)
        xml = postprocess_model_description(xml, _dependencies(name), source_hash_value=source_hash)
        info = {
            "flavour": "native",
            "source_hash": source_hash,
            "fixed_parameters": fixed,
            "built": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "compiled_from": KERNEL_UNITS[name][0],
            "toolchain": {**versions, "triple": target.triple, "cpu": target.cpu},
        }
        fmu = stage / f"{name}.fmu"
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", xml)
            z.write(lib, f"binaries/{platform_dir}/{lib_name}")
            for key, data in resources.items():
                z.writestr(f"resources/{key}", data)
            z.writestr("resources/build_info.json", json.dumps(info, indent=2, default=str))
        final = out / (file_name or f"{name}.fmu")
        partial = None
        try:
            fd, partial = tempfile.mkstemp(prefix=f".{name}.", suffix=".fmu.partial", dir=out)
            os.close(fd)
            shutil.copyfile(fmu, partial)
            os.replace(partial, final)
        except OSError as exc:  # a full disk, a folder made read-only meanwhile
            raise FmuBuildError(name, f"cannot write {final} ({exc.strerror or exc})") from None
        finally:
            if partial is not None:
                Path(partial).unlink(missing_ok=True)
    log.info("built native %s (%s)", final, source_hash[:12])
    return final


def read_fixed_parameters(fmu: str | Path) -> dict[str, Any]:
    """The build-fixed parameters a native FMU was built with (empty for the kite or a
    pythonfmu FMU)."""
    from orchestrator.errors import UserError
    from orchestrator.master.archives import open_archive, read_member

    try:  # members checked, at most 1 MiB read
        with open_archive(fmu) as z:
            info = json.loads(read_member(z, "resources/build_info.json", fmu, 1 << 20))
    except (UserError, KeyError, ValueError):
        return {}
    return dict(info.get("fixed_parameters") or {})


def _dependencies(name: str) -> dict[str, tuple[str, ...]]:
    ports = kite_ports if name == "AWEKite" else platform_ports
    return dict(ports.OUTPUT_DEPENDENCIES)


def default_native_dir() -> Path:
    """Where ``build-fmus --native`` puts the native FMUs: ``native/`` in the FMU folder
    (:func:`orchestrator.interop.fmu_build.default_out_dir`) -- beside the C sources in
    the source tree."""
    base = default_out_dir()
    if base == _tree_fmu_dir():
        return base / "native" / "build"
    return base / "native"


def build_native_fmus(
    out_dir: str | Path | None = None,
    *,
    names: Sequence[str] | None = None,
    scenario: Any | None = None,
) -> dict[str, Path]:
    """Build the native FMUs (``{name: path}``); see :func:`build_native_fmu`."""
    names = list(names or NATIVE_MODELS)
    if out_dir is not None and str(out_dir).strip() == "":  # (Path("") is the working dir)
        raise FmuBuildError(names[0], "--out: empty path (expected the folder of the FMUs)")
    out = Path(out_dir) if out_dir is not None else default_native_dir()
    fmu_out_dir(out, names[0] if names else "native FMUs")  # before the first build
    return {n: build_native_fmu(n, out, scenario=scenario) for n in names}


__all__ = [
    "PLATFORM_FIXED",
    "Variable",
    "build_native_fmu",
    "build_native_fmus",
    "c_identifier",
    "default_native_dir",
    "fmi_headers_dir",
    "generate_header",
    "kite_variables",
    "platform_fixed_values",
    "platform_resource",
    "platform_variables",
    "read_fixed_parameters",
]
