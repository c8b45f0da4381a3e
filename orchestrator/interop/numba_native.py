"""Compile a unit's numba kernels ahead of time into a native object, and the build gates.

A unit publishes its FMU entry points as plain Python functions written to the kernel
coding rules (``docs/architecture.md``: no exceptions, no allocation, no other cfunc
called, ``error_model="numpy"``, math from libm); here each becomes a numba ``cfunc`` in
a fresh Python process (an empty numba cache, so nothing compiled earlier or for another
processor is reused), and its LLVM module is

1. parsed with llvmlite; the cfunc's C wrapper renamed to the entry point's name (the
   only exported symbol); every other function and global made internal;
2. optimized by the O3 pipeline for a generic processor of the host's architecture
   (``x86-64``: no host-specific instructions), position-independent code;
3. checked (:func:`ir_violations`): no address of the compiling process baked in (an
   ``inttoptr`` of a constant: a call of another cfunc or of a JIT symbol), no numba
   environment, numba runtime (``NRT_``) or Python C API reference;
4. emitted as an object file.

The objects are linked with the unit-agnostic C glue into the FMU's shared library, whose
undefined symbols must be those of the C and math libraries
(:func:`symbol_violations`). numba does not offer this as an API (it relies on the LLVM
module a cfunc exposes for inspection), so the build accepts only the numba and llvmlite
versions it was tested with (:data:`TESTED_VERSIONS`).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from orchestrator.interop.fmu_build import FmuBuildError

#: numba and llvmlite versions the native build is tested with: [lowest, first untested).
TESTED_VERSIONS: dict[str, tuple[tuple[int, int], tuple[int, int]]] = {
    "numba": ((0, 68), (0, 69)),
    "llvmlite": ((0, 50), (0, 51)),
}

#: Undefined symbols the FMU's shared library may have: the C and math libraries (and the
#: weak symbols of the C runtime's start-up code).
ALLOWED_SYMBOLS: frozenset[str] = frozenset(
    {
        # libm
        *"acos acosh asin asinh atan atan2 atanh cbrt ceil copysign cos cosh erf erfc exp "
        "exp2 expm1 fabs floor fma fmax fmin fmod frexp hypot ldexp lgamma log log10 log1p "
        "log2 lrint llrint modf nearbyint pow remainder rint round sin sincos sinh sqrt tan "
        "tanh tgamma trunc".split(),
        *(f + "f" for f in "sin cos tan exp log pow sqrt".split()),
        # libc (the glue; the file functions read a unit's resource blob)
        *"fopen fread fclose ferror "
        "calloc free malloc realloc memcpy memmove memset memcmp strcmp strncmp strlen "
        "strncat strtol snprintf vsnprintf __stack_chk_fail __memcpy_chk __memset_chk "
        "__snprintf_chk __vsnprintf_chk __strncat_chk __isoc23_strtol".split(),
        # C runtime (weak)
        "__cxa_finalize",
        "__gmon_start__",
        "_ITM_deregisterTMCloneTable",
        "_ITM_registerTMCloneTable",
    }
)

_FORBIDDEN_NAMES = re.compile(r"@\"?((?:_?Py|NRT_|numba_|NumbaEnv|_ZN08NumbaEnv)[\w.$]*)")
_INTTOPTR_CONST = re.compile(r"inttoptr\s*\(?\s*i\d+\s+-?\d+")


@dataclasses.dataclass(frozen=True)
class Target:
    """Where the native FMU is built for (the host)."""

    triple: str  # LLVM target triple
    cpu: str  # LLVM processor name: generic for the architecture
    platform: str  # FMI 2.0 binaries folder: linux64, darwin64, win64
    suffix: str  # shared-library suffix


def host_target() -> Target:
    """The host's target: its LLVM triple, a generic processor of its architecture and
    the FMI 2.0 platform folder."""
    import llvmlite.binding as llvm

    triple = llvm.get_process_triple()
    machine = platform.machine().lower()
    cpu = "x86-64" if machine in ("x86_64", "amd64") else "generic"
    if sys.platform.startswith("win"):
        return Target(triple, cpu, "win64", ".dll")
    if sys.platform == "darwin":
        return Target(triple, cpu, "darwin64", ".dylib")
    return Target(triple, cpu, "linux64", ".so")


def toolchain_versions() -> dict[str, str]:
    """The installed numba and llvmlite versions (``{}`` entries missing if absent)."""
    from importlib import metadata

    out = {}
    for name in TESTED_VERSIONS:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def _major_minor(version: str) -> tuple[int, int]:
    parts = re.findall(r"\d+", version)
    return int(parts[0]), int(parts[1]) if len(parts) > 1 else 0


def check_toolchain(model: str) -> dict[str, str]:
    """The numba and llvmlite versions, if within :data:`TESTED_VERSIONS`; else
    :class:`FmuBuildError` in one line."""
    versions = toolchain_versions()
    for name, (lo, hi) in TESTED_VERSIONS.items():
        want = f">={lo[0]}.{lo[1]},<{hi[0]}.{hi[1]}"
        if name not in versions:
            raise FmuBuildError(model, f"{name} is not installed (the native build needs {want})")
        if not lo <= _major_minor(versions[name]) < hi:
            raise FmuBuildError(
                model,
                f"{name} {versions[name]} is outside the range the native build is tested "
                f"with ({name}{want}); install that range to build the native FMU",
            )
    return versions


def find_c_compiler(model: str) -> str:
    """The C compiler: ``$CC``, else the first of ``cc``, ``gcc``, ``clang`` on the PATH
    (:class:`FmuBuildError` naming them if there is none)."""
    cc = os.environ.get("CC")
    if cc:
        if shutil.which(cc) is None:
            raise FmuBuildError(model, f"C compiler {cc!r} (from CC) not found")
        return cc
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return name
    raise FmuBuildError(
        model,
        "no C compiler found (looked for $CC, cc, gcc, clang): install gcc or clang "
        "(on Windows MinGW-w64) or set CC",
    )


# ---------------------------------------------------------------------- gates
def ir_violations(ir: str) -> list[str]:
    """What in an optimized LLVM module breaks a native build: constants cast to pointers
    (an address of the compiling process), references of numba's environment or runtime
    or of the Python C API. Empty if none."""
    out = []
    for m in sorted(set(_INTTOPTR_CONST.findall(ir))):
        out.append(f"an address of the compiling process ({m.strip()} ...)")
    for name in sorted(set(_FORBIDDEN_NAMES.findall(ir))):
        out.append(f"a reference to {name}")
    return out


def undefined_symbols(library: str | Path) -> list[str]:
    """The undefined dynamic symbols of a shared library (``nm -u -D``), without their
    version suffix."""
    nm = shutil.which("nm")
    if nm is None:
        raise FmuBuildError("native", "nm (binutils) not found: the build gate needs it")
    res = subprocess.run(
        [nm, "-u", "-D", str(library)], capture_output=True, text=True, check=False
    )
    if res.returncode != 0:
        raise FmuBuildError("native", f"nm failed on {library}: {res.stderr.strip()}")
    names = []
    for line in res.stdout.splitlines():
        parts = line.split()
        if parts:
            names.append(parts[-1].split("@")[0])
    return sorted(set(names))


def symbol_violations(library: str | Path) -> list[str]:
    """Undefined symbols of ``library`` outside :data:`ALLOWED_SYMBOLS` (empty if none)."""
    return [s for s in undefined_symbols(library) if s not in ALLOWED_SYMBOLS]


# ---------------------------------------------------------------------- compiling
@dataclasses.dataclass(frozen=True)
class KernelSpec:
    """The entry points of a unit: ``factory(*args)`` in ``module`` returns their Python
    functions by exported name; ``signatures`` their numba signatures."""

    module: str
    factory: str
    args: tuple[Any, ...]
    signatures: Mapping[str, str]
    path: str | None = None  # a folder to put first on sys.path (tests)


def compile_kernels(spec: KernelSpec, out_dir: Path, target: Target, model: str) -> list[Path]:
    """Compile the entry points of ``spec`` into one object file each in ``out_dir``
    (also writing their optimized LLVM modules, ``<name>.ll``), in a fresh Python process
    with an empty numba cache. Raises :class:`FmuBuildError` if the compilation fails or a
    module breaks a gate (:func:`ir_violations`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    request = {
        "module": spec.module,
        "factory": spec.factory,
        "args": list(spec.args),
        "signatures": dict(spec.signatures),
        "path": spec.path,
        "triple": target.triple,
        "cpu": target.cpu,
        "out": str(out_dir),
    }
    with tempfile.TemporaryDirectory(prefix="awe_numba_cache_") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        env.pop("NUMBA_DISABLE_JIT", None)
        res = subprocess.run(
            [sys.executable, "-m", "orchestrator.interop.numba_native"],
            input=json.dumps(request),
            capture_output=True,
            text=True,
            env=env,
            check=False,
        )
    if res.returncode != 0:
        lines = res.stderr.strip().splitlines()
        raise FmuBuildError(
            model, "compiling the kernels failed: " + (lines[-1] if lines else "no message")
        )
    objects = []
    for name in spec.signatures:
        ir = (out_dir / f"{name}.ll").read_text(encoding="utf-8")
        bad = ir_violations(ir)
        if bad:
            raise FmuBuildError(
                model, f"kernel {name} breaks the native build rules: " + "; ".join(bad)
            )
        objects.append(out_dir / f"{name}.o")
    return objects


def _compile_here(request: Mapping[str, Any]) -> None:
    """In the fresh process: compile, rename, internalize, optimize, emit."""
    import llvmlite.binding as llvm
    from numba import cfunc

    if request.get("path"):
        sys.path.insert(0, request["path"])
    factory = getattr(importlib.import_module(request["module"]), request["factory"])
    functions = factory(*request["args"])
    llvm.initialize_all_targets()
    llvm.initialize_all_asmprinters()
    tm = llvm.Target.from_triple(request["triple"]).create_target_machine(
        cpu=request["cpu"], features="", opt=3, reloc="pic", codemodel="default"
    )
    out = Path(request["out"])
    for name, signature in request["signatures"].items():
        compiled = cfunc(signature, error_model="numpy")(functions[name])
        module = llvm.parse_assembly(compiled.inspect_llvm())
        module.triple = request["triple"]
        module.data_layout = str(tm.target_data)
        found = False
        for f in module.functions:
            if f.name == compiled.native_name:
                f.name = name
                f.linkage = "external"
                found = True
            elif not f.is_declaration:
                f.linkage = "internal"
        if not found:
            raise RuntimeError(f"{name}: the cfunc wrapper is not in its module")
        for g in module.global_variables:
            if not g.is_declaration:
                g.linkage = "internal"
        module.verify()
        pb = llvm.create_pass_builder(tm, llvm.create_pipeline_tuning_options(speed_level=3))
        pb.getModulePassManager().run(module, pb)
        (out / f"{name}.ll").write_text(str(module), encoding="utf-8")
        (out / f"{name}.o").write_bytes(tm.emit_object(module))


def main() -> int:
    """``python -m orchestrator.interop.numba_native`` (the request as JSON on stdin)."""
    _compile_here(json.loads(sys.stdin.read()))
    return 0


def link_shared(
    model: str,
    sources: Sequence[Path],
    objects: Sequence[Path],
    include_dirs: Sequence[Path],
    out: Path,
) -> None:
    """Link the C ``sources`` and the kernel ``objects`` into the shared library ``out``,
    then apply the symbol gate (:func:`symbol_violations`)."""
    cc = find_c_compiler(model)
    cmd = [cc, "-std=c99", "-O2", "-fPIC", "-shared", "-Wall"]
    for d in include_dirs:
        cmd += ["-I", str(d)]
    cmd += [*map(str, sources), *map(str, objects), "-o", str(out), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise FmuBuildError(model, f"linking failed:\n{res.stderr.strip()}")
    if out.suffix == ".so":
        bad = symbol_violations(out)
        if bad:
            raise FmuBuildError(
                model,
                "the library needs symbols outside the C and math libraries: " + ", ".join(bad),
            )


if __name__ == "__main__":
    sys.exit(main())
