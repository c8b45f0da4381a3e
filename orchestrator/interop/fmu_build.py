"""Build the project's FMUs (``AWEKite``, ``SparPlatform``) and keep them up to date.

The pipeline (``docs/fmus.md``):

1. *Stage* the slave script, its support module renamed to ``<prefix>_fmi_support.py``
   and a copy of the physics package renamed to a unique alias (pythonfmu FMUs share
   ``sys.modules``: same-named modules of two FMUs collide, docs/model.md, FMU pitfalls), with a
   manifest of the original files' digests.
2. *Build* with pythonfmu's ``FmuBuilder`` in a child process, so that the builder's
   imports (it imports the slave script and puts its folder on ``sys.path``) never leak
   into the caller's process, which may load the FMU next.
3. *Post-process* ``modelDescription.xml``: ``<UnitDefinitions>`` for every unit used (SI
   base-unit exponents), output dependencies (declared by the slave module's
   ``output_dependencies()``), and ``<InitialUnknowns>``, so that
   :func:`fmpy.validation.validate_fmu` finds no problem.
4. On Linux with a C compiler and a shared libpython, replace pythonfmu's library in
   ``binaries/linux64`` by a small *loader* (``fmus/pythonfmu_loader.c``, compiled here)
   that loads libpython (and sets the interpreter's paths) when the host has no Python,
   then forwards every FMI call to pythonfmu's library, kept beside it: a C host needs no
   ``LD_PRELOAD`` or environment variables. Without a compiler the FMU keeps pythonfmu's
   library as is (logged).
5. Store the *content hash* of everything the FMU is made from (slave script, support
   module, package files, this module, the pythonfmu version) in
   ``resources/build_info.json`` and a vendor annotation. :func:`ensure_fmus` rebuilds
   an FMU exactly when that hash differs from the current sources; it never returns a
   stale FMU.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import json
import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

log = logging.getLogger(__name__)

#: Version of the staging and post-processing format; part of the content hash.
BUILD_FORMAT = 2


def _tree_fmu_dir() -> Path:
    """``fmus/`` next to the packages in the source tree."""
    return Path(__file__).resolve().parents[2] / "fmus"


def fmu_source_dir() -> Path:
    """Folder of the slave scripts: ``fmus/`` next to the packages in the source tree (also
    with an editable install), else their installed copy ``orchestrator/fmu_sources``."""
    tree = _tree_fmu_dir()
    if (tree / "awe_kite_slave.py").is_file():
        return tree
    return Path(__file__).resolve().parents[1] / "fmu_sources"


SUPPORT_MODULE = "fmi_support.py"
#: C source of the loader of pythonfmu's library (in :func:`fmu_source_dir`).
LOADER_SOURCE = "pythonfmu_loader.c"
#: File name of pythonfmu's own library beside the loader in ``binaries/linux64``.
PYTHONFMU_LIBRARY = "libpythonfmu-export.so"
BUILD_INFO = "build_info.json"
TOOL_NAME = "offshore-awe-cosim"

_IGNORED_SUFFIXES = {".pyc", ".pyo", ".nbi", ".nbc"}


class FmuBuildError(RuntimeError):
    """Building or post-processing an FMU failed.

    Parameters
    ----------
    name : str
        The FMU (``AWEKite``).
    message : str
        What went wrong.
    """

    def __init__(self, name: str, message: str):
        self.name = name
        super().__init__(f"{name}: {message}")


@dataclasses.dataclass(frozen=True)
class FmuSpec:
    """What one FMU is built from.

    Attributes
    ----------
    name : str
        Model identifier and file stem (``AWEKite`` -> ``AWEKite.fmu``).
    script : str
        Slave script in :func:`fmu_source_dir` (a unique file name).
    prefix : str
        Unique prefix of the FMU's helper modules (``awe_kite``).
    package : str
        Physics package bundled into the FMU (``kite_unit``).
    requires : str
        Module that must be importable for this FMU to be buildable.
    on_request : bool
        Built only when asked for by name (an optional unit: not among the FMUs that
        :func:`ensure_fmus` builds by default).
    """

    name: str
    script: str
    prefix: str
    package: str
    requires: str
    on_request: bool = False


FMU_SPECS: dict[str, FmuSpec] = {
    "AWEKite": FmuSpec("AWEKite", "awe_kite_slave.py", "awe_kite", "kite_unit", "kite_unit.unit"),
    "SparPlatform": FmuSpec(
        "SparPlatform",
        "spar_platform_slave.py",
        "spar_platform",
        "platform_unit",
        "platform_unit.cummins",
    ),
    "AWEWinch": FmuSpec(
        "AWEWinch", "awe_winch_slave.py", "awe_winch", "kite_unit", "kite_unit.winch"
    ),
    # the MoorDyn lines (the mooring extra): built when asked for
    "MooringLines": FmuSpec(
        "MooringLines",
        "mooring_lines_slave.py",
        "mooring_lines",
        "platform_unit",
        "moordyn",
        on_request=True,
    ),
}


# ---------------------------------------------------------------------- sources and hash
def _module_available(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def is_available(spec: FmuSpec) -> bool:
    """Whether the slave script and the physics module of ``spec`` exist."""
    return (fmu_source_dir() / spec.script).is_file() and _module_available(spec.requires)


def package_dir(package: str) -> Path:
    """Source folder of an importable package."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise FmuBuildError(package, "package not importable")
    return Path(next(iter(spec.submodule_search_locations)))


def package_files(root: Path) -> dict[str, Path]:
    """Files of a package (sources and data, no caches), by POSIX relative path, sorted."""
    files = {}
    for path in sorted(root.rglob("*")):
        if not path.is_file() or "__pycache__" in path.parts:
            continue
        if path.suffix in _IGNORED_SUFFIXES:
            continue
        files[path.relative_to(root).as_posix()] = path
    return files


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _pythonfmu_version() -> str:
    from pythonfmu import __version__

    return str(__version__)


def source_hash(spec: FmuSpec) -> str:
    """Content hash of everything ``spec``'s FMU is made from.

    Covers the slave script, the support module, every file of the bundled package, this
    build module, :data:`BUILD_FORMAT` and the pythonfmu version.
    """
    h = hashlib.sha256()
    h.update(f"format {BUILD_FORMAT}\npythonfmu {_pythonfmu_version()}\n".encode())
    parts: list[tuple[str, Path]] = [
        ("script", fmu_source_dir() / spec.script),
        ("support", fmu_source_dir() / SUPPORT_MODULE),
        ("loader", fmu_source_dir() / LOADER_SOURCE),
        ("builder", Path(__file__).resolve()),
    ]
    parts += [
        (f"{spec.package}/{rel}", p) for rel, p in package_files(package_dir(spec.package)).items()
    ]
    for label, path in parts:
        h.update(f"{label} {_digest(path)}\n".encode())
    return h.hexdigest()


# ---------------------------------------------------------------------- staging
_IMPORT_RE = r"(?m)^(\s*)(from|import)(\s+){pkg}\b"


def _stage(spec: FmuSpec, stage: Path, digest: str) -> list[Path]:
    """Write the build inputs of ``spec`` into ``stage``; return the project files."""
    shutil.copy2(fmu_source_dir() / spec.script, stage / spec.script)
    support = stage / f"{spec.prefix}_fmi_support.py"
    shutil.copy2(fmu_source_dir() / SUPPORT_MODULE, support)
    bundle = stage / f"{spec.prefix}_bundle"
    alias = f"{spec.prefix}_{spec.package}_{digest[:10]}"
    target = bundle / alias
    pattern = re.compile(_IMPORT_RE.format(pkg=re.escape(spec.package)))
    files = package_files(package_dir(spec.package))
    for rel, path in files.items():
        out = target / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix == ".py":
            text = path.read_text(encoding="utf-8")
            out.write_text(pattern.sub(rf"\g<1>\g<2>\g<3>{alias}", text), encoding="utf-8")
        else:
            shutil.copy2(path, out)
    manifest = {
        "package": spec.package,
        "alias": alias,
        "files": {rel: _digest(p) for rel, p in files.items()},
    }
    (bundle / "manifest.json").write_text(json.dumps(manifest, indent=1), encoding="utf-8")
    info = stage / BUILD_INFO
    info.write_text(
        json.dumps(
            {
                "name": spec.name,
                "source_hash": digest,
                "format": BUILD_FORMAT,
                "pythonfmu": _pythonfmu_version(),
                "package": spec.package,
                "package_source": str(package_dir(spec.package)),
                "built_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            },
            indent=1,
        ),
        encoding="utf-8",
    )
    return [support, bundle, info]


_CHILD = r"""
import json, sys
from pathlib import Path
args = json.loads(sys.argv[1])
from pythonfmu.builder import FmuBuilder
path = FmuBuilder.build_FMU(args["script"], dest=args["dest"],
                            project_files=args["project_files"], **args["options"])
module = sys.modules[Path(args["script"]).stem]
# the slave script imports its unit package lazily: ask it (a function) for the ports
read = getattr(module, "output_dependencies", None)
deps = read() if read is not None else getattr(module, "OUTPUT_DEPENDENCIES", {})
deps = {k: list(v) for k, v in deps.items()}
print("FMU_BUILD_RESULT " + json.dumps({"fmu": str(path), "dependencies": deps}))
"""


def _run_builder(spec: FmuSpec, stage: Path, project_files: list[Path], dest: Path) -> dict:
    args = {
        "script": str(stage / spec.script),
        "dest": str(dest),
        "project_files": [str(p) for p in project_files],
        "options": {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True},
    }
    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, json.dumps(args)],
        capture_output=True,
        text=True,
        cwd=stage,
        env=env,
        check=False,
    )
    for line in proc.stdout.splitlines():
        if line.startswith("FMU_BUILD_RESULT "):
            return json.loads(line.split(" ", 1)[1])
    tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-15:])
    raise FmuBuildError(spec.name, f"pythonfmu build failed (exit {proc.returncode}):\n{tail}")


# ---------------------------------------------------------------------- post-processing
#: SI base-unit exponents of the unit symbols the project uses.
_SYMBOLS: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "kg": {"kg": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "A": {"A": 1},
    "K": {"K": 1},
    "mol": {"mol": 1},
    "cd": {"cd": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "Hz": {"s": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
}
_TOKEN = re.compile(r"^([A-Za-z]+)(?:\^(-?\d+))?$")
_BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def parse_unit(text: str) -> dict[str, int] | None:
    """SI base-unit exponents of a unit like ``m/s^2``, ``kg m^2`` or ``N m/rad``.

    Products are separated by spaces or ``*``, one ``/`` starts the denominator. Returns
    None for anything else (lists such as ``"N s/m, N m s/rad"``, ``"-"``).
    """
    text = text.strip()
    if not text or text == "-" or text.count("/") > 1:
        return None
    num, _, den = text.partition("/")
    out: dict[str, int] = {}
    for part, sign in ((num, 1), (den, -1)):
        tokens = part.replace("*", " ").split()
        if part and not tokens:
            return None
        for tok in tokens:
            if tok == "1" and sign == 1:
                continue
            m = _TOKEN.match(tok)
            if not m or m.group(1) not in _SYMBOLS:
                return None
            power = int(m.group(2) or 1) * sign
            for base, e in _SYMBOLS[m.group(1)].items():
                out[base] = out.get(base, 0) + e * power
    return {k: out[k] for k in _BASE_ORDER if out.get(k)}


def postprocess_model_description(
    xml: bytes, dependencies: Mapping[str, Sequence[str]], *, source_hash_value: str
) -> bytes:
    """Complete pythonfmu's model description so that it validates.

    Adds ``<UnitDefinitions>`` for every ``unit`` attribute (dropping units that are not a
    product of SI symbols), rewrites ``<ModelStructure>`` with ``<Outputs>`` (declared
    dependencies; none for the others) and ``<InitialUnknowns>`` (every output, which is
    ``initial="calculated"``), and records the content hash in a vendor annotation.
    """
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables")
    if variables is None:
        raise FmuBuildError(root.get("modelName", "?"), "no ModelVariables")
    svs = list(variables)
    index = {sv.get("name"): i + 1 for i, sv in enumerate(svs)}

    units: dict[str, dict[str, int]] = {}
    for sv in svs:
        real = sv.find("Real")
        if real is None or real.get("unit") is None:
            continue
        unit = real.get("unit")
        base = parse_unit(unit)
        if base is None:
            log.debug("%s: unit %r is not an SI product; dropped", sv.get("name"), unit)
            del real.attrib["unit"]
            continue
        units[unit] = base

    for tag in ("UnitDefinitions", "VendorAnnotations", "ModelStructure"):
        for old in root.findall(tag):
            root.remove(old)
    children = list(root)
    pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
    if units:
        defs = ET.Element("UnitDefinitions")
        for name in sorted(units):
            u = ET.SubElement(defs, "Unit", name=name)
            ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in units[name].items()})
        root.insert(pos, defs)
    vendor = ET.Element("VendorAnnotations")
    tool = ET.SubElement(vendor, "Tool", name=TOOL_NAME)
    ET.SubElement(tool, "Build", sourceHash=source_hash_value, format=str(BUILD_FORMAT))
    root.insert(list(root).index(variables), vendor)

    structure = ET.SubElement(root, "ModelStructure")
    outputs = [sv for sv in svs if sv.get("causality") == "output"]
    for name in dependencies:
        if name not in index:
            raise FmuBuildError(root.get("modelName", "?"), f"dependency of unknown output {name}")
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for sv in outputs:
            deps = [index[d] for d in dependencies.get(sv.get("name"), ())]
            attrib = {"index": str(index[sv.get("name")]), "dependencies": " ".join(map(str, deps))}
            if deps:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in deps)
            ET.SubElement(node, "Unknown", attrib)
        initial = ET.SubElement(structure, "InitialUnknowns")
        for sv in outputs:
            if sv.get("initial", "calculated") in ("calculated", "approx"):
                ET.SubElement(initial, "Unknown", index=str(index[sv.get("name")]))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _rewrite_zip(
    path: Path, replacements: Mapping[str, bytes], additions: Mapping[str, bytes] | None = None
) -> None:
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = replacements.get(item.filename)
            dst.writestr(item, data if data is not None else src.read(item.filename))
        for name, data in (additions or {}).items():
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.external_attr = 0o755 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            dst.writestr(info, data)
    os.replace(tmp, path)


# ---------------------------------------------------------------------- the loader
def _c_string(text: str) -> str:
    """A C string literal of ``text`` (for a ``-D`` definition)."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def python_runtime() -> dict[str, str] | None:
    """What the loader gives a host without Python: this interpreter's shared libpython
    (absolute path and soname), ``PYTHONHOME`` and ``PYTHONPATH`` (its site-packages), or
    None without a shared libpython."""
    import site
    import sysconfig

    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    if not soname or not (Path(libdir) / soname).is_file():
        return None
    paths = [sysconfig.get_path("purelib"), sysconfig.get_path("platlib"), *site.getsitepackages()]
    unique = [p for i, p in enumerate(paths) if p and p not in paths[:i] and Path(p).is_dir()]
    return {
        "libpython": str(Path(libdir) / soname),
        "soname": soname,
        "pythonhome": sys.base_prefix,
        "pythonpath": os.pathsep.join(unique),
    }


def fixed_variables(xml: bytes) -> tuple[int, list[int], bool]:
    """From a model description: the number of value references (the largest + 1), the
    value references of the fixed (or constant) Real variables, and whether every
    Integer, Boolean and String variable is fixed or constant. The loader keeps their
    values after initialisation."""
    svs = list(ET.fromstring(xml).find("ModelVariables"))
    fixed = [sv.get("variability") in ("fixed", "constant") for sv in svs]
    real = [sv.find("Real") is not None for sv in svs]
    vrs = [int(sv.get("valueReference")) for sv in svs]
    reals = [vr for vr, f, r in zip(vrs, fixed, real, strict=True) if f and r]
    others = all(f or r for f, r in zip(fixed, real, strict=True))
    return max(vrs, default=-1) + 1, reals, others


def compile_loader(out: Path, n_vr: int, fixed_reals: Sequence[int]) -> dict[str, str] | None:
    """Compile the loader (``fmus/pythonfmu_loader.c``) into ``out``, for an FMU of
    ``n_vr`` value references (0 .. n_vr - 1) whose Real variables ``fixed_reals`` are
    fixed parameters.

    Returns the Python runtime it was built for (:func:`python_runtime`), or None when it
    cannot be built here (not Linux, no ``gcc``, no shared libpython): the FMU then keeps
    pythonfmu's library, which a C host must run with libpython preloaded.
    """
    if not sys.platform.startswith("linux") or shutil.which("gcc") is None:
        return None
    runtime = python_runtime()
    if runtime is None:
        return None
    import fmpy

    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    cmd = ["gcc", "-std=c99", "-O2", "-fPIC", "-shared", f"-I{headers}"]
    cmd += [
        f"-DAWE_LIBPYTHON={_c_string(runtime['libpython'])}",
        f"-DAWE_LIBPYTHON_SONAME={_c_string(runtime['soname'])}",
        f"-DAWE_PYTHONHOME={_c_string(runtime['pythonhome'])}",
        f"-DAWE_PYTHONPATH={_c_string(runtime['pythonpath'])}",
        f"-DPYTHONFMU_LIBRARY={_c_string(PYTHONFMU_LIBRARY)}",
        f"-DAWE_N_VR={max(int(n_vr), 1)}",
        "-DAWE_FIXED_REALS=" + ",".join(map(str, [2**32 - 1, *fixed_reals])),
        str(fmu_source_dir() / LOADER_SOURCE),
        "-o",
        str(out),
        "-ldl",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        log.warning("the FMU loader did not compile; keeping pythonfmu's library:\n%s", proc.stderr)
        return None
    return runtime


# ---------------------------------------------------------------------- public API
def read_build_info(fmu: str | Path) -> dict[str, Any] | None:
    """The ``resources/build_info.json`` of an FMU, or None if absent or unreadable."""
    from orchestrator.errors import UserError
    from orchestrator.master.archives import open_archive, read_member

    try:  # any FMU a user names (members checked, at most 1 MiB read)
        with open_archive(fmu) as z:
            return json.loads(read_member(z, f"resources/{BUILD_INFO}", fmu, 1 << 20))
    except (UserError, KeyError, ValueError):
        return None


def fmu_status(spec: FmuSpec, fmu: str | Path) -> str:
    """``"fresh"``, ``"stale"`` (hash differs or unreadable) or ``"missing"``."""
    if not Path(fmu).is_file():
        return "missing"
    info = read_build_info(fmu)
    if info is None or info.get("source_hash") != source_hash(spec):
        return "stale"
    return "fresh"


def build_fmu(spec: FmuSpec | str, out_dir: str | Path) -> Path:
    """Build one FMU into ``out_dir`` (atomically replacing an existing file).

    Parameters
    ----------
    spec : FmuSpec or str
        The FMU or its name (a key of :data:`FMU_SPECS`).
    out_dir : path
        Destination folder; the file is ``<name>.fmu``.

    Returns
    -------
    Path
        The FMU.
    """
    if isinstance(spec, str):
        spec = FMU_SPECS[spec]
    if not is_available(spec):
        raise FmuBuildError(spec.name, f"sources missing ({spec.script} or {spec.requires})")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    digest = source_hash(spec)
    with tempfile.TemporaryDirectory(prefix=f"awe_fmu_{spec.prefix}_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        project_files = _stage(spec, stage, digest)
        built = Path(tmp) / f"{spec.name}.fmu"
        result = _run_builder(spec, stage, project_files, built)
        fmu = Path(result["fmu"])
        with zipfile.ZipFile(fmu) as z:
            xml = z.read("modelDescription.xml")
        new_xml = postprocess_model_description(
            xml, result["dependencies"], source_hash_value=digest
        )
        replacements = {"modelDescription.xml": new_xml}
        additions = {}
        binary = f"binaries/linux64/{spec.name}.so"
        loader = Path(tmp) / "loader.so"
        n_vr, fixed_reals, fixed = fixed_variables(new_xml)
        if not fixed:  # the loader keeps non-Real values after initialisation
            raise FmuBuildError(spec.name, "an Integer, Boolean or String that is not fixed")
        runtime = compile_loader(loader, n_vr, fixed_reals)
        if runtime is not None:
            with zipfile.ZipFile(fmu) as z:
                additions[f"binaries/linux64/{PYTHONFMU_LIBRARY}"] = z.read(binary)
            replacements[binary] = loader.read_bytes()
            info = json.loads((stage / BUILD_INFO).read_text(encoding="utf-8"))
            info["loader"] = runtime
            replacements[f"resources/{BUILD_INFO}"] = json.dumps(info, indent=1).encode()
        else:
            log.info("%s: no loader (Linux, gcc and a shared libpython needed)", spec.name)
        _rewrite_zip(fmu, replacements, additions)
        final = out / f"{spec.name}.fmu"
        # a name of this build's own: concurrent builds never write the same file
        fd, partial_name = tempfile.mkstemp(prefix=f".{spec.name}.", suffix=".fmu.partial", dir=out)
        os.close(fd)
        partial = Path(partial_name)
        try:
            shutil.copyfile(fmu, partial)
            os.replace(partial, final)
        finally:
            partial.unlink(missing_ok=True)
    log.info("built %s (%s)", final, digest[:12])
    return final


def prepare_host() -> None:
    """Compile the units' numba kernels in this process before an FMU is loaded.

    The ``AWEKite`` and ``SparPlatform`` FMUs import the installed ``kite_unit`` and
    ``platform_unit`` when they are identical to their bundled copies and then share the
    kernels compiled here (loaded from numba's on-disk cache, well under a second).
    Without this, an FMU compiles them in memory on every instantiation (seconds),
    because numba's cache must not be touched from inside pythonfmu's calls (see
    ``fmus/fmi_support.py``, :func:`guard_numba_cache`).
    """
    from kite_unit.unit import compile_kernels as compile_kite
    from platform_unit.kernel import compile_kernels as compile_platform

    compile_kite()
    compile_platform()


def builtin_parameter_groups(unit: str) -> tuple[str, ...]:
    """The scenario records behind a builtin FMU's parameters: the sections of the unit
    kind ``unit`` (its spec, :mod:`orchestrator.units.registry`; the parameter groups of
    kite_unit.ports and platform_unit.ports).

    Raises
    ------
    ValueError
        ``unit`` is not a registered unit with an FMU.
    """
    from orchestrator.units.registry import unit_registry

    spec = unit_registry().get(unit)
    if spec is None or spec.fmu is None:
        raise ValueError(f"unknown builtin unit {unit!r}")
    return tuple(spec.sections)


def flatten_parameters(prefix: str, record: Any) -> dict[str, Any]:
    """FMI parameter values of a parameter record, named like the builtin FMUs' parameters.

    ``{"kite.tether_length_m": 900.0, "planner.target_plus[0]": 0.6, ...}``; null values
    are left out (the FMU's start value is its null sentinel).
    """
    out: dict[str, Any] = {}
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        name = f"{prefix}.{f.name}"
        if value is None:
            continue
        if isinstance(value, tuple):
            for i, item in enumerate(value):
                out[f"{name}[{i}]"] = item
        else:
            out[name] = value
    return out


def builtin_parameters(unit: str, scenario: Any, duration_s: float) -> dict[str, Any]:
    """Parameter values for a builtin FMU from a scenario.

    Parameters
    ----------
    unit : str
        The registered unit kind whose FMU it is (``kite``: ``AWEKite`` ...).
    scenario : Scenario
        Its ``kite``/``controller``/``planner`` or ``platform``/``waves`` records are used.
    duration_s : float
        Run length [s] (FMU parameter ``simulation.duration_s``; the platform's waves do
        not depend on it, only the warning of a run longer than its record does).
    """
    from orchestrator.units.registry import unit_spec

    values: dict[str, Any] = {}
    for attr in builtin_parameter_groups(unit):
        values.update(flatten_parameters(attr, getattr(scenario, attr)))
    recipe = unit_spec(unit).fmu
    if recipe is not None and recipe.duration_parameter is not None:
        values[recipe.duration_parameter] = float(duration_s)
    return values


def default_out_dir() -> Path:
    """Where FMUs go by default: ``$AWE_COSIM_FMU_DIR``, else ``fmus/`` of the source tree
    if writable, else ``~/.cache/offshore-awe-cosim/fmus`` (also for an installed wheel:
    nothing is built into site-packages)."""
    env = os.environ.get("AWE_COSIM_FMU_DIR")
    if env:
        return Path(env)
    if fmu_source_dir() == _tree_fmu_dir() and os.access(_tree_fmu_dir(), os.W_OK):
        return _tree_fmu_dir()
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "offshore-awe-cosim" / "fmus"


#: Longest wait for another process's build of the same FMU [s].
BUILD_LOCK_TIMEOUT_S = 900.0


def _cache_lock(out: Path, name: str) -> Any:
    """The lock of the cache entry ``out/name.fmu`` (``out/.name.fmu.lock``)."""
    from filelock import FileLock

    out.mkdir(parents=True, exist_ok=True)
    return FileLock(str(out / f".{name}.fmu.lock"), timeout=BUILD_LOCK_TIMEOUT_S)


def fmu_out_dir(out_dir: str | Path, name: str) -> Path:
    """The folder ``out_dir`` of the FMU ``name``, created if missing.

    Raises
    ------
    FmuBuildError
        One line: ``out_dir`` is a file (or under one), cannot be created or is not
        writable; checked before anything is built.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise FmuBuildError(name, f"{out}: exists and is not a directory (expected a folder)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FmuBuildError(
            name, f"{out}: cannot create the folder ({exc.strerror or exc})"
        ) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise FmuBuildError(name, f"{out}: the folder is not writable")
    return out


def ensure_fmus(
    out_dir: str | Path | None = None,
    *,
    names: Iterable[str] | None = None,
    force: bool = False,
    prepare: bool = True,
) -> dict[str, Path]:
    """Return up-to-date FMUs, building those that are missing or stale.

    Parameters
    ----------
    out_dir : path, optional
        Folder of the FMUs (default :func:`default_out_dir`).
    names : iterable of str, optional
        FMUs wanted (keys of :data:`FMU_SPECS`); default every FMU whose sources exist
        (an unavailable one is skipped with a warning), except those built on request.
    force : bool
        Rebuild even when the content hash matches.
    prepare : bool
        Also compile the kite unit's kernels in this process (:func:`prepare_host`), for
        a caller that loads the FMUs next.

    Returns
    -------
    dict
        ``{name: path}``.

    Raises
    ------
    FmuBuildError
        A requested FMU cannot be built.
    """
    out = Path(out_dir) if out_dir is not None else default_out_dir()
    if names is None:
        wanted = []
        for name, spec in FMU_SPECS.items():
            if spec.on_request:
                continue
            if is_available(spec):
                wanted.append(name)
            else:
                log.warning("%s: sources not available (%s); not built", name, spec.requires)
    else:
        wanted = list(names)
    result = {}
    for name in wanted:
        if name not in FMU_SPECS:
            raise FmuBuildError(name, "unknown FMU (known: " + ", ".join(FMU_SPECS) + ")")
        spec = FMU_SPECS[name]
        path = out / f"{name}.fmu"
        status = "forced" if force else fmu_status(spec, path)
        if status != "fresh":
            fmu_out_dir(out, name)  # (a fresh FMU is used from a read-only folder)
            # one build per cache entry at a time: a second process waits, then finds the
            # FMU fresh and uses it
            with _cache_lock(out, name):
                status = "forced" if force else fmu_status(spec, path)
                if status != "fresh":
                    log.info("building %s (%s)", name, status)
                    build_fmu(spec, out)
        if status == "fresh":
            log.debug("%s is up to date", path)
        result[name] = path
    if prepare and "AWEKite" in result:
        prepare_host()
    return result


__all__ = [
    "FMU_SPECS",
    "FmuBuildError",
    "FmuSpec",
    "build_fmu",
    "builtin_parameters",
    "default_out_dir",
    "ensure_fmus",
    "flatten_parameters",
    "fmu_out_dir",
    "fmu_status",
    "parse_unit",
    "postprocess_model_description",
    "prepare_host",
    "read_build_info",
    "source_hash",
]
