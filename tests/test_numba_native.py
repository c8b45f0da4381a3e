"""The ahead-of-time build of numba kernels (orchestrator.interop.numba_native) and its
gates: the IR of a kernel holds no address of the compiling process and no reference to
numba's runtime or to Python; the FMU's library needs only the C and math libraries; the
build accepts only the numba and llvmlite versions it is tested with and records them;
without a C compiler it says so. Each gate is also shown to fail on a deliberate
violation."""

from __future__ import annotations

import ctypes
import json
import zipfile
from pathlib import Path

import pytest

from orchestrator.interop import numba_native as nn
from orchestrator.interop.fmu_build import FmuBuildError, fmu_source_dir

TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def bad_kernels(tmp_path_factory):
    """The kernels of tests/bad_native_kernels.py compiled (their IR and objects), and
    the error the build raised."""
    import bad_native_kernels

    out = tmp_path_factory.mktemp("bad_kernels")
    spec = nn.KernelSpec(
        "bad_native_kernels", "entry_points", (), bad_native_kernels.SIGNATURES, str(TESTS)
    )
    with pytest.raises(FmuBuildError) as err:
        nn.compile_kernels(spec, out, nn.host_target(), "Bad")
    return out, str(err.value)


@pytest.fixture(scope="module")
def platform_fmu(tmp_path_factory):
    from orchestrator.interop.native_build import build_native_fmu

    return build_native_fmu("SparPlatform", tmp_path_factory.mktemp("platform"))


@pytest.fixture(scope="module")
def kite_fmu(tmp_path_factory):
    from orchestrator.interop.native_build import build_native_fmu

    return build_native_fmu("AWEKite", tmp_path_factory.mktemp("kite"))


def test_the_build_refuses_a_kernel_that_breaks_the_rules(bad_kernels):
    """The first kernel in the list that breaks a rule fails the build, named."""
    _, message = bad_kernels
    assert "kernel kernel_raises breaks the native build rules" in message


@pytest.mark.parametrize(
    ("kernel", "expected"),
    [
        ("kernel_raises", "a reference to numba_do_raise"),  # numba's and Python's runtime
        ("kernel_allocates", "a reference to NRT_"),  # the numba runtime's allocator
        ("kernel_calls_cfunc", "an address of the compiling process"),  # a JIT address
    ],
)
def test_ir_gate_finds_each_violation(bad_kernels, kernel, expected):
    out, _ = bad_kernels
    found = nn.ir_violations((out / f"{kernel}.ll").read_text())
    assert any(f.startswith(expected) for f in found), found


def test_ir_gate_passes_a_clean_kernel_and_its_library_runs(bad_kernels, tmp_path):
    """The rule-abiding kernel passes both gates; linked into a library it computes in
    this process what numba computes (sin)."""
    import math

    out, _ = bad_kernels
    assert nn.ir_violations((out / "kernel_clean.ll").read_text()) == []
    c = tmp_path / "empty.c"
    c.write_text("int awe_empty(void) { return 0; }\n")
    lib = tmp_path / "clean.so"
    nn.link_shared("Clean", [c], [out / "kernel_clean.o"], [], lib)
    assert nn.symbol_violations(lib) == []
    f = ctypes.CDLL(str(lib)).kernel_clean
    f.argtypes, f.restype = [ctypes.c_void_p], ctypes.c_int32
    buf = (ctypes.c_double * 2)(0.7, 0.0)
    assert f(ctypes.cast(buf, ctypes.c_void_p)) == 0 and buf[1] == math.sin(0.7)


def test_ir_gate_on_constructed_modules():
    """The patterns themselves: a constant cast to a pointer (instruction and constant
    expression), the numba environment, NRT and Python C API names; a clean module."""
    assert nn.ir_violations("  %1 = inttoptr i64 140737488355328 to ptr\n")
    assert nn.ir_violations("call void inttoptr (i64 94558 to ptr)(ptr %0)\n")
    assert nn.ir_violations('@"_ZN08NumbaEnv5kite4stepE" = common global ptr null\n')
    assert nn.ir_violations("declare void @NRT_decref(ptr)\n")
    assert nn.ir_violations("declare ptr @PyErr_SetString(ptr, ptr)\n")
    clean = "define i32 @awe_unit_step(ptr %0) {\n  %2 = inttoptr i64 %1 to ptr\n  ret i32 0\n}\n"
    assert nn.ir_violations(clean) == []


def test_symbol_gate_refuses_a_library_needing_python(tmp_path):
    """A library with an undefined symbol outside libc and libm fails the link step."""
    c = tmp_path / "needs_python.c"
    c.write_text("void Py_Initialize(void);\nvoid awe_start(void) { Py_Initialize(); }\n")
    lib = tmp_path / "needs_python.so"
    with pytest.raises(FmuBuildError, match="outside the C and math libraries: Py_Initialize"):
        nn.link_shared("Bad", [c], [], [], lib)
    assert nn.symbol_violations(lib) == ["Py_Initialize"]


def test_kite_fmu_library_needs_only_libc_and_libm(kite_fmu, tmp_path):
    with zipfile.ZipFile(kite_fmu) as z:
        lib = tmp_path / "AWEKite.so"
        lib.write_bytes(z.read("binaries/linux64/AWEKite.so"))
    names = nn.undefined_symbols(lib)
    assert {"sin", "atan2", "calloc"} <= set(names)  # (the list is read, not empty)
    assert nn.symbol_violations(lib) == []


def test_platform_fmu_library_needs_only_libc_and_libm(platform_fmu, tmp_path):
    """The platform's library (its kernels: the wave realisation and the step; the glue
    reading the resource blob) passes the symbol gate."""
    with zipfile.ZipFile(platform_fmu) as z:
        lib = tmp_path / "SparPlatform.so"
        lib.write_bytes(z.read("binaries/linux64/SparPlatform.so"))
        info = json.loads(z.read("resources/build_info.json"))
    names = set(nn.undefined_symbols(lib))
    assert {"cos", "exp", "pow", "fopen", "calloc"} <= names  # (the list is read)
    assert nn.symbol_violations(lib) == []
    assert info["compiled_from"] == "platform_unit.native_fmu"


def test_the_build_refuses_a_platform_kernel_that_breaks_the_rules(tmp_path):
    """The platform's kernels go through the same IR gate: its size kernel passes, a
    set-up that allocates a work array (instead of using its buffer) is refused, named."""
    import bad_native_kernels

    from orchestrator.interop.native_build import platform_variables

    variables = platform_variables()
    spec = nn.KernelSpec(
        "bad_native_kernels",
        "platform_allocating_its_normals",
        ([[v.name, list(v.choices)] for v in variables], len(variables), 48),
        bad_native_kernels.PLATFORM_SIGNATURES,
        str(TESTS),
    )
    with pytest.raises(FmuBuildError) as err:
        nn.compile_kernels(spec, tmp_path, nn.host_target(), "SparPlatform")
    message = str(err.value)
    assert "kernel awe_unit_setup breaks the native build rules" in message
    assert "a reference to NRT_" in message
    assert nn.ir_violations((tmp_path / "awe_unit_size.ll").read_text()) == []


def test_kite_fmu_records_the_toolchain(kite_fmu):
    """modelDescription's generationTool and build_info.json name the numba and llvmlite
    versions and the target that built the kernels."""
    from importlib import metadata

    from fmpy import read_model_description

    md = read_model_description(str(kite_fmu))
    numba, llvmlite = metadata.version("numba"), metadata.version("llvmlite")
    assert f"numba {numba}" in md.generationTool and f"llvmlite {llvmlite}" in md.generationTool
    with zipfile.ZipFile(kite_fmu) as z:
        info = json.loads(z.read("resources/build_info.json"))
    assert info["toolchain"]["numba"] == numba and info["toolchain"]["llvmlite"] == llvmlite
    assert info["toolchain"]["triple"] == nn.host_target().triple
    assert info["compiled_from"] == "kite_unit.native_fmu"


@pytest.mark.parametrize(
    ("versions", "ok"),
    [
        ({"numba": "0.68.1", "llvmlite": "0.50.0"}, True),
        ({"numba": "0.69.0", "llvmlite": "0.50.0"}, False),
        ({"numba": "0.68.1", "llvmlite": "0.49.2"}, False),
        ({"llvmlite": "0.50.0"}, False),
    ],
)
def test_toolchain_range(monkeypatch, versions, ok):
    monkeypatch.setattr(nn, "toolchain_versions", lambda: dict(versions))
    if ok:
        assert nn.check_toolchain("AWEKite") == versions
        return
    with pytest.raises(FmuBuildError) as err:
        nn.check_toolchain("AWEKite")
    text = str(err.value)
    assert "\n" not in text and ("outside the range" in text or "not installed" in text)


def test_cli_build_outside_the_tested_toolchain_is_one_line(monkeypatch, run_cli, tmp_path):
    monkeypatch.setattr(nn, "toolchain_versions", lambda: {"numba": "0.70.0", "llvmlite": "0.50.0"})
    code, _, err = run_cli("build-fmus", "--native", "--out", str(tmp_path), "AWEKite")
    assert code == 2
    line = err.strip()
    assert "\n" not in line and "numba 0.70.0" in line and "Traceback" not in line
    assert not (tmp_path / "AWEKite.fmu").exists()


def test_no_c_compiler_is_said_clearly(monkeypatch, tmp_path):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(FmuBuildError, match=r"no C compiler found .* set CC"):
        nn.find_c_compiler("AWEKite")
    monkeypatch.setenv("CC", "no-such-cc")
    with pytest.raises(FmuBuildError, match="'no-such-cc' \\(from CC\\) not found"):
        nn.find_c_compiler("AWEKite")


def test_host_target_is_the_process_triple_with_a_generic_cpu():
    import llvmlite.binding as llvm

    t = nn.host_target()
    assert t.triple == llvm.get_process_triple()
    assert t.cpu in ("x86-64", "generic") and t.platform == "linux64" and t.suffix == ".so"


def test_no_unit_has_c_physics():
    """Neither unit's physics is written in C: the native sources are the glue and the
    adapter, which names no port and no unit."""
    native = fmu_source_dir() / "native"
    assert sorted(p.name for p in native.glob("*.c")) == ["fmi2_glue.c", "kernel_unit.c"]
    adapter = (native / "kernel_unit.c").read_text()
    assert "VR_" not in adapter and "kite" not in adapter.lower()
    assert "platform" not in adapter.lower() and "wave" not in adapter.lower()


@pytest.mark.slow
def test_two_kite_builds_give_the_same_library(kite_fmu, tmp_path, monkeypatch):
    """The kernels compiled again in a fresh process give the same library, byte for
    byte (no address, time or path of the build in it)."""
    from orchestrator.interop import native_build

    monkeypatch.setattr(native_build, "_KERNEL_LIBRARIES", {})
    again = native_build.build_native_fmu("AWEKite", tmp_path)
    libs = []
    for fmu in (kite_fmu, again):
        with zipfile.ZipFile(fmu) as z:
            libs.append(z.read("binaries/linux64/AWEKite.so"))
    assert libs[0] == libs[1]
