"""Archives and XML a user gives are read safely (docs/reliability.md, rule (l)).

SSP packages, FMUs and their XML: nothing is written outside the process's private
temporary folder (zip-slip through member names, component names or FMU sources,
relative and absolute), members that inflate far beyond their compressed size and
oversize documents are refused before they are inflated or held in memory, a DOCTYPE
(billion laughs, external entities) is refused, names an SSD cannot hold are refused by
``export``, and a file that is not an FMU is named as such wherever an FMU is expected.
Every refusal is one line with exit code 2.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import sys
import tempfile
import time
import tracemalloc
import warnings
import zipfile
from pathlib import Path

import pytest
import yaml

from orchestrator.errors import UserError
from orchestrator.master import archives

ROOT = Path(__file__).resolve().parents[1]
THIRDPARTY = ROOT / "scenarios" / "examples" / "thirdparty_platform.yaml"
SYSTEM = ROOT / "scenarios" / "examples" / "system_wave_a.yaml"

SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="{name}"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">"""
SSD_BODY = """
  <ssd:System name="{name}">
    <ssd:Elements>{elements}</ssd:Elements>
    <ssd:Connections/>{bindings}
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="10"/>
</ssd:SystemStructureDescription>"""


def _xml_attr(text: str) -> str:
    return text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")


def ssd(components: list[tuple[str, str]], *, doctype: str = "", bindings: str = "") -> str:
    """An SSD of FMU components ``(name, source)`` (names and sources escaped as given)."""
    elements = "".join(
        f'<ssd:Component name="{_xml_attr(n)}" source="{_xml_attr(s)}">'
        '<ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>'
        "</ssd:Connectors></ssd:Component>"
        for n, s in components
    )
    head = SSD_HEAD.format(name="sys")
    if doctype:
        head = head.replace("<ssd:System", doctype + "\n<ssd:System", 1)
    return head + SSD_BODY.format(name="sys", elements=elements, bindings=bindings)


def write_zip(path: Path, members: list[tuple[str | zipfile.ZipInfo, bytes]], **kw) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # duplicate names are wanted here
        with zipfile.ZipFile(path, "w", kw.pop("compression", zipfile.ZIP_DEFLATED)) as zf:
            for name, data in members:
                zf.writestr(name, data)
    return path


def package(path: Path, components, members=(), **ssd_kw) -> Path:
    files = [("SystemStructure.ssd", ssd(components, **ssd_kw).encode())]
    files += [(f"resources/{n}.fmu", b"not an FMU") for n in ("a", "b")]
    return write_zip(path, files + list(members))


def snapshot(root: Path, *skip: Path) -> dict[str, tuple]:
    """Every path under ``root`` (outside ``skip``) with its kind, size and content hash."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        d = Path(dirpath)
        dirnames[:] = [n for n in dirnames if d / n not in skip]
        for name in dirnames + filenames:
            p = d / name
            if p in skip:
                continue
            st_ = p.lstat()
            digest = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else ""
            out[str(p.relative_to(root))] = (stat.S_IFMT(st_.st_mode), st_.st_size, digest)
    return out


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """``tmp_path`` with the process's temporary directory at ``tmp_path/tmp``, a
    ``victim`` folder holding a user's file and ``pkg`` for the inputs; yields a check
    that nothing outside ``tmp_path/tmp`` and ``pkg`` (and ``allowed``) changed."""
    tmp, pkg = tmp_path / "tmp", tmp_path / "pkg"
    tmp.mkdir()
    pkg.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "a.fmu").write_text("years of work")
    before = snapshot(tmp_path, tmp, pkg)

    def unchanged(*allowed: Path) -> None:
        after = snapshot(tmp_path, tmp, pkg, *allowed)
        assert after == before, sorted(set(after.items()) ^ set(before.items()))

    return tmp_path, unchanged


def _one_line(code: int, err: str) -> str:
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


# ---------------------------------------------------------------------------- zip slip
@pytest.mark.parametrize(
    "name", ["../../somewhere/else", "@ABS@", "a/../../../x", "..", ".", "a\\..\\..\\x", "C:x"]
)
def test_component_names_never_write_outside_the_temporary_folder(sandbox, run_cli, name):
    """A component's name becomes no path: relative and absolute names, ``..``, drive
    letters and backslashes are one line, and nothing outside the temporary folder is
    created or modified (an absolute name used to overwrite the user's file)."""
    root, unchanged = sandbox
    name = name.replace("@ABS@", str(root / "victim"))
    pkg = package(root / "pkg" / "x.ssp", [(name, "resources/a.fmu"), ("ok", "resources/b.fmu")])
    before = pkg.read_bytes()
    code, _, err = run_cli("validate", pkg)
    assert code == 2 and "Traceback" not in err, err
    assert "component's name" in err and "expected a file name" in err, err
    unchanged()
    assert pkg.read_bytes() == before
    assert not (root / "somewhere").exists() and not (root / "x").exists()


@pytest.mark.parametrize(
    "member",
    [
        "../evil.fmu",
        "resources/../../evil.fmu",
        "@ABS@/a.fmu",
        "/evil.fmu",
        "C:/evil.fmu",
        "resources\\..\\..\\evil.fmu",
        "resources/e\x1bvil.fmu",
        "resources//a.fmu",
        "symlink",
        "duplicate",
        "case duplicate",
        "file and folder",
    ],
)
def test_member_names_are_checked_before_anything_is_written(sandbox, run_cli, member):
    """Every member of the package is checked before a byte is extracted: no absolute
    path, ``..``, drive letter, backslash, control character, empty component, symbolic
    link, duplicate (also by letter case), file that is also a folder. One line naming
    the package and the member."""
    root, unchanged = sandbox
    extra: list = []
    if member == "symlink":
        info = zipfile.ZipInfo("resources/link.fmu")
        info.create_system = 3
        info.external_attr = (stat.S_IFLNK | 0o777) << 16
        extra = [(info, str(root / "victim" / "a.fmu").encode())]
    elif member == "duplicate":
        extra = [("resources/a.fmu", b"second")]
    elif member == "case duplicate":
        extra = [("resources/A.fmu", b"second")]
    elif member == "file and folder":
        extra = [("resources/a.fmu/inner", b"x")]
    else:
        extra = [(member.replace("@ABS@", str(root / "victim")), b"written outside")]
    pkg = package(root / "pkg" / "x.ssp", [("a", "resources/a.fmu")], members=extra)
    code, _, err = run_cli("validate", pkg)
    line = _one_line(code, err)
    assert str(pkg) in line and "member" in line, line
    unchanged()
    assert not (root / "evil.fmu").exists()
    assert not any(p.name.startswith("awe-cosim") for p in (root / "tmp").iterdir())


def test_component_source_outside_the_package_is_refused(sandbox):
    from orchestrator.errors import ScenarioError
    from orchestrator.interop.ssp import read_ssp

    root, unchanged = sandbox
    victim = root / "victim" / "a.fmu"
    for source in ("../victim/a.fmu", str(victim), f"file://{victim}", "resources/%2e%2e/a.fmu"):
        pkg = package(root / "pkg" / "x.ssp", [("a", source)])
        with pytest.raises(ScenarioError, match="source"):
            read_ssp(pkg)
    unchanged()


def test_components_sharing_an_fmu_get_one_copy(sandbox):
    """Two components of one FMU member: copied once (references do not multiply the
    disk a package takes), each into the private folder."""
    from orchestrator.interop.ssp import read_ssp

    root, unchanged = sandbox
    pkg = package(root / "pkg" / "x.ssp", [("a", "resources/a.fmu"), ("b", "resources/a.fmu")])
    data = read_ssp(pkg)
    paths = {Path(u["fmu"]) for u in data["units"]}
    assert len(paths) == 1 and (root / "tmp") in next(iter(paths)).parents
    assert [p.read_bytes() for p in (root / "tmp").rglob("*.fmu")] == [b"not an FMU"]
    unchanged()


# ---------------------------------------------------------------------------- sizes
def test_zip_bomb_is_refused_before_it_is_inflated(sandbox):
    """50 MiB of zeros deflated to about 50 kB: refused from the central directory, with
    neither the memory nor the disk it would inflate to (which member, which limit)."""
    from orchestrator.interop.ssp import read_ssp

    root, unchanged = sandbox
    bomb = b"\0" * (50 << 20)
    pkg = package(
        root / "pkg" / "x.ssp", [("a", "resources/big.fmu")], members=[("resources/big.fmu", bomb)]
    )
    del bomb
    assert pkg.stat().st_size < 1 << 20
    tracemalloc.start()
    try:
        with pytest.raises(UserError) as info:
            read_ssp(pkg)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    text = str(info.value)
    assert "\n" not in text and "resources/big.fmu" in text and "MAX_RATIO" in text, text
    assert peak < 8 << 20, peak
    assert all(p.stat().st_size < 1 << 20 for p in (root / "tmp").rglob("*") if p.is_file())
    unchanged()


@pytest.mark.parametrize("limit", ["MAX_MEMBER_BYTES", "MAX_TOTAL_BYTES", "MAX_MEMBERS"])
def test_size_limits_name_the_member_and_the_limit(sandbox, monkeypatch, limit):
    """Stored (uncompressed) members over the per-member size, the total size, the member
    count; the limits are lowered for the test."""
    from orchestrator.interop.ssp import read_ssp

    root, _ = sandbox
    monkeypatch.setattr(archives, limit, {"MAX_MEMBERS": 4}.get(limit, 1 << 20))
    members = [(f"resources/m{i}.bin", os.urandom(700 << 10)) for i in range(4)]
    pkg = write_zip(
        root / "x.ssp",
        [("SystemStructure.ssd", ssd([]).encode()), *members],
        compression=zipfile.ZIP_STORED,
    )
    if limit == "MAX_MEMBER_BYTES":
        pkg = write_zip(
            root / "x.ssp",
            [("SystemStructure.ssd", ssd([]).encode()), ("resources/big.bin", bytes(2 << 20))],
            compression=zipfile.ZIP_STORED,
        )
    with pytest.raises(UserError) as info:
        read_ssp(pkg)
    text = str(info.value)
    expected = {
        "MAX_MEMBER_BYTES": "'resources/big.bin': inflates to 2 MiB, above the limit of 1 MiB "
        "per member",
        "MAX_TOTAL_BYTES": "'resources/m1.bin': the members up to this one inflate to",
        "MAX_MEMBERS": "5 members, above the limit of 4",
    }[limit]
    assert expected in text and f"({limit})" in text and "\n" not in text, text


def test_member_larger_than_declared_is_refused_while_inflating(tmp_path, monkeypatch):
    """The sizes are counted while inflating too, not only read from the headers."""
    pkg = write_zip(tmp_path / "x.zip", [("a.bin", b"x" * 5000)])
    with zipfile.ZipFile(pkg) as zf:
        info = zf.getinfo("a.bin")
        info.file_size = 100  # a header that understates the member
        target = tmp_path / "a.bin"
        with pytest.raises(UserError, match=r"'a.bin'"):
            archives.copy_member(zf, info, pkg, target)
    assert target.stat().st_size <= 100


def test_oversize_ssd_is_refused_without_reading_it_whole(sandbox):
    """A 40 MiB SystemStructure.ssd (stored, above the 16 MiB limit): refused from its
    size, with a few MB of memory."""
    from orchestrator.interop.ssp import read_ssp

    root, _ = sandbox
    text = ssd([("a", "resources/a.fmu")])
    big = text.replace("<ssd:System ", "<!--" + " " * (40 << 20) + "-->\n<ssd:System ", 1)
    pkg = write_zip(
        root / "x.ssp", [("SystemStructure.ssd", big.encode())], compression=zipfile.ZIP_STORED
    )
    del big
    tracemalloc.start()
    try:
        with pytest.raises(UserError) as info:
            read_ssp(pkg)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "SystemStructure.ssd" in str(info.value) and "16 MiB (MAX_XML_BYTES)" in str(info.value)
    assert peak < 8 << 20, peak


def test_ssd_larger_than_its_limit_while_streaming(tmp_path, monkeypatch):
    """The XML limit holds for the bytes read, whatever the header says."""
    monkeypatch.setattr(archives, "MAX_XML_BYTES", 64 << 10)
    doc = ("<a>" + "<b/>" * 40000 + "</a>").encode()
    with pytest.raises(UserError, match=r"larger than the limit of 0\.0625 MiB"):
        archives.parse_xml(_Stream(doc), "x.ssd")
    monkeypatch.setattr(archives, "MAX_XML_ELEMENTS", 1000)
    with pytest.raises(UserError, match="more than 1,000 elements"):
        archives.parse_xml(doc[:30000] + b"</a>", "x.ssd", limit=1 << 20)


class _Stream:
    def __init__(self, data: bytes):
        self.data = data

    def read(self, n: int) -> bytes:
        out, self.data = self.data[:n], self.data[n:]
        return out


# ---------------------------------------------------------------------------- XML
LAUGHS = "<!DOCTYPE r [<!ENTITY a0 'lol'>" + "".join(
    f"<!ENTITY a{i} '{f'&a{i - 1};' * 10}'>" for i in range(1, 10)
)


@pytest.mark.parametrize(
    "doctype",
    [
        LAUGHS + "]>",
        "<!DOCTYPE r [<!ENTITY n 'a'>]>",
        "<!DOCTYPE r [<!ENTITY n SYSTEM 'file:///etc/hostname'>]>",
        "<!DOCTYPE r SYSTEM 'http://example.org/x.dtd'>",
    ],
)
def test_doctype_and_entities_are_refused(sandbox, doctype):
    """Billion laughs, an internal entity used as a component name, an external entity,
    an external DTD: refused at the DOCTYPE, in the SSD, an .ssv and a modelDescription."""
    from orchestrator.errors import ScenarioError
    from orchestrator.interop.ssp import read_ssp

    root, unchanged = sandbox
    name = "&a9;" if "a9" in doctype else "&n;" if "ENTITY n" in doctype else "a"
    t0 = time.perf_counter()
    pkg = package(root / "x.ssp", [(name, "resources/a.fmu")], doctype=doctype)
    pkg.write_bytes(pkg.read_bytes().replace(b"&amp;", b"&"))  # the entity, unescaped
    with pytest.raises(UserError, match=r"SystemStructure\.ssd: refused: a DOCTYPE"):
        read_ssp(pkg)
    ssv = f'<?xml version="1.0"?>{doctype}<ssv:ParameterSet/>'.encode()
    pkg = package(
        root / "y.ssp",
        [("a", "resources/a.fmu")],
        members=[("resources/p.ssv", ssv)],
        bindings='<ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"/>'
        "</ssd:ParameterBindings>",
    )
    with pytest.raises(ScenarioError, match=r"resources/p\.ssv: refused: a DOCTYPE"):
        read_ssp(pkg)
    md = f'<?xml version="1.0"?>{doctype}<fmiModelDescription fmiVersion="2.0"/>'.encode()
    fmu = write_zip(root / "m.fmu", [("modelDescription.xml", md)])
    with pytest.raises(UserError, match=r"modelDescription\.xml: refused: a DOCTYPE"):
        archives.read_model_description(fmu)
    assert time.perf_counter() - t0 < 5.0
    unchanged(root / "x.ssp", root / "y.ssp", root / "m.fmu")


# ---------------------------------------------------------------------------- export
class _Var:
    def __init__(self, name, causality="output", type="Real"):
        self.name, self.causality, self.type = name, causality, type
        self.unit, self.declaredType = None, None


class _MD:
    def __init__(self, *variables):
        self.modelVariables = list(variables)
        self.unitDefinitions = []


@pytest.mark.parametrize(
    "what",
    ["system name", "component name", "component path", "variable", "parameter", "String"],
)
def test_export_refuses_names_an_ssd_cannot_hold(tmp_path, monkeypatch, what):
    """Control characters (and characters XML 1.0 cannot hold) in the system's, a
    component's, a variable's, a parameter's name or a String value, a component name
    that is a path: one line naming the field; what is accepted re-parses."""
    from orchestrator.interop import ssp

    md = [_MD(_Var("y"), _Var("label", "parameter", "String"))]
    monkeypatch.setattr(ssp, "_model_description", lambda fmu: md[0])
    fmu = tmp_path / "a.fmu"
    fmu.write_bytes(b"")
    xml, _ = ssp.system_structure("sys", [ssp.SspComponent("a", fmu, {"label": "ok\tfine"})], [])
    assert archives.parse_xml(xml, "x").get("name") == "sys"
    name, comp, params = "sys", "a", {}
    if what == "system name":
        name = "sys\x01"
    elif what == "component name":
        comp = "a\x1b[31m"
    elif what == "component path":
        comp = "../a"
    elif what == "variable":
        md[0] = _MD(_Var("y\x07"))
    elif what == "parameter":
        md[0] = _MD(_Var("y"), _Var("la\x00bel", "parameter", "String"))
        params = {"la\x00bel": "x"}
    elif what == "String":
        params = {"label": "red \x1b[31m \ufffe"}
    with pytest.raises(ssp.SspNameError) as info:
        ssp.write_ssp(tmp_path / "x.ssp", name, [ssp.SspComponent(comp, fmu, params)], [])
    assert "\n" not in str(info.value)
    assert "expected" in str(info.value)
    assert not (tmp_path / "x.ssp").exists()


@pytest.mark.fmu
@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not available")
@pytest.mark.parametrize("field", ["name", "units.kite.fmu"])
def test_export_cli_refuses_control_characters(tmp_path, tmp_path_factory, run_cli, field):
    sys.path.insert(0, str(ROOT / "tests" / "thirdparty"))
    from build import build_fmu

    fmus = tmp_path_factory.mktemp("c_fmus")
    spar, spring = build_fmu(fmus, "Spar3DOF"), build_fmu(fmus, "TetherSpring")
    data = yaml.safe_load(THIRDPARTY.read_text())
    data["coupling"].update(scheme="jacobi", backend="fmu")
    data["simulation"]["duration_s"] = 10.0
    kite = tmp_path / ("Tether\x01Spring.fmu" if field == "units.kite.fmu" else "T.fmu")
    shutil.copy(spring, kite)
    shutil.copy(spar, tmp_path / "Spar3DOF.fmu")
    data["units"]["kite"] = {"fmu": kite.name}
    if field == "name":
        data["name"] = "wave\x01a"
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("export", path, "--out", tmp_path / "x.ssp")
    line = _one_line(code, err)
    assert line.startswith(f"error: {path}: {field}: ") and "U+0001" in line, line
    assert not (tmp_path / "x.ssp").exists()


# ---------------------------------------------------------------------------- not an FMU
def _not_fmus(d: Path) -> dict[str, Path]:
    d.mkdir(exist_ok=True)
    (d / "notes.txt").write_text("a text file\n")
    out = {"text": d / "notes.txt", "empty file": d / "zero.fmu"}
    out["empty file"].write_bytes(b"")
    out["empty zip"] = write_zip(d / "empty.fmu", [])
    out["no modelDescription"] = write_zip(d / "nomd.fmu", [("binaries/x.so", b"\x7fELF")])
    out["other root"] = write_zip(d / "html.fmu", [("modelDescription.xml", b"<html/>")])
    return out


@pytest.mark.parametrize(
    "kind", ["text", "empty file", "empty zip", "no modelDescription", "other root"]
)
@pytest.mark.parametrize("ports", [True, False])
def test_a_file_that_is_not_an_fmu_is_named_as_such(tmp_path, run_cli, kind, ports):
    """``units.platform.fmu`` (or ``units.kite.fmu``) a text file or an empty zip: one
    line naming the file, the field and what was expected; not a port map problem."""
    bad = _not_fmus(tmp_path / "files")[kind]
    data = yaml.safe_load(THIRDPARTY.read_text())
    data["units"]["platform"]["fmu"] = str(bad)
    if not ports:
        del data["units"]["platform"]["ports"]
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    line = _one_line(code, err)
    assert line.startswith(f"error: {path}: units.platform.fmu: {bad}: not an FMU"), line
    assert "expected an FMI 2.0 co-simulation FMU" in line
    data["units"]["kite"] = {"fmu": str(bad)}
    data["coupling"]["backend"] = "fmu"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    assert code == 2 and "Traceback" not in err
    assert f"units.kite.fmu: {bad}: not an FMU" in err, err
    assert "port" not in err, err


@pytest.mark.parametrize("kind", ["text", "empty zip", "other root"])
def test_not_an_fmu_in_a_system_and_in_an_ssp(tmp_path, run_cli, kind):
    bad = _not_fmus(tmp_path / "files")[kind]
    data = yaml.safe_load(SYSTEM.read_text())
    data["simulation"]["duration_s"] = 10.0
    data["units"][1] = {"name": "platform", "fmu": str(bad)}
    path = tmp_path / "system.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    line = _one_line(code, err)
    assert line.startswith(f"error: {path}: units[1].fmu: ") and "not an FMU" in line, line
    pkg = write_zip(
        tmp_path / "x.ssp",
        [
            ("SystemStructure.ssd", ssd([("a", "resources/a.fmu"), ("b", "resources/b.fmu")])),
            ("resources/a.fmu", bad.read_bytes()),
            ("resources/b.fmu", bad.read_bytes()),
        ],
    )
    code, _, err = run_cli("validate", pkg)
    assert code == 2 and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 2 and all("not an FMU" in x for x in lines), err
    assert lines[0].startswith(f"error: {pkg}: units[0].fmu: "), err


def test_fmu_members_are_checked_when_it_is_loaded(sandbox, run_cli):
    """An FMU given by a user is held to the same rules as a package."""
    root, unchanged = sandbox
    fmu = write_zip(
        root / "Spar3DOF.fmu",
        [
            ("modelDescription.xml", b'<fmiModelDescription fmiVersion="2.0"/>'),
            ("../../evil.txt", b"written outside"),
        ],
    )
    data = yaml.safe_load(THIRDPARTY.read_text())
    data["units"]["platform"]["fmu"] = str(fmu)
    path = root / "scenario.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    line = _one_line(code, err)
    assert "member '../../evil.txt': the name has a '..' component" in line, line
    unchanged(path, fmu)
