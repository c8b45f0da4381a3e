"""Property-based test of the scenario schema (Hypothesis).

Random mutations of the shipped scenarios (a value replaced by another of any type or
size, a key added or removed, a section replaced) go through ``awe-cosim validate``. The
property: exit 0, or exit 2 with one line per problem, each naming the file and a YAML
path; never a traceback, never more than a few kilobytes of message, bounded time.
Random SSP packages (member and component names, small archives, the FMUs inside) go
through ``awe-cosim validate`` too: exit 0 or 2 in one line per problem, and nothing
written outside the process's temporary folder.

About a minute in CI (``AWE_HYPOTHESIS_EXAMPLES``, default 60 examples); the longer form
runs on demand: ``AWE_HYPOTHESIS_EXAMPLES=2000 python -m pytest tests/test_schema_properties.py``.
"""

from __future__ import annotations

import copy
import os
import time
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ["onshore_L600.yaml", "onshore_L900.yaml", "platform_wave_a.yaml", "wave_a_L900.yaml"]
EXAMPLES = int(os.environ.get("AWE_HYPOTHESIS_EXAMPLES", "60"))
MAX_MESSAGE_BYTES = 8192
MAX_SECONDS = 60.0  # a first call imports the packages


def _base(name: str) -> dict:
    data = yaml.safe_load((ROOT / "scenarios" / name).read_text(encoding="utf-8"))
    if data.get("kind") == "coupled":  # validate without building FMUs
        data.setdefault("coupling", {})["backend"] = "inprocess"
    return data


def _paths(data: dict, prefix: tuple = ()) -> list[tuple]:
    out = []
    for k, v in data.items():
        out.append((*prefix, k))
        if isinstance(v, dict):
            out += _paths(v, (*prefix, k))
    return out


def _known_paths() -> list[tuple]:
    from orchestrator.scenario.model import Scenario
    from orchestrator.scenario.schema import describe

    return [tuple(r["path"].split(".")) for r in describe(Scenario)]


scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 1e-12, 1e12, 1e300, 2**31, 0.05, 3.7, 900.0]),
    st.text(max_size=40),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


@st.composite
def mutations(draw):
    name = draw(st.sampled_from(SCENARIOS))
    data = _base(name)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(data) + _known_paths()
        path = draw(st.sampled_from(paths))
        action = draw(st.sampled_from(["set", "set", "set", "delete", "new key"]))
        node = data
        for k in path[:-1]:
            nxt = node.get(k)
            if not isinstance(nxt, dict):
                nxt = {}
                node[k] = nxt
            node = nxt
        if action == "delete":
            node.pop(path[-1], None)
        elif action == "new key":
            node[draw(st.text(min_size=1, max_size=10))] = draw(values)
        else:
            node[path[-1]] = draw(values)
    return name, copy.deepcopy(data)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(case=mutations())
def test_validate_of_a_mutated_scenario_is_ok_or_one_line_per_problem(case, run_cli, tmp_path):
    name, data = case
    path = tmp_path / name
    try:
        path.write_text(yaml.safe_dump(data, allow_unicode=True), encoding="utf-8")
    except (yaml.YAMLError, UnicodeEncodeError):
        return
    t0 = time.perf_counter()
    code, _, err = run_cli("validate", path)
    elapsed = time.perf_counter() - t0
    assert "Traceback" not in err
    assert len(err.encode()) <= MAX_MESSAGE_BYTES
    assert elapsed < MAX_SECONDS
    assert code in (0, 2), err
    if code == 2:
        lines = err.strip().splitlines()
        assert lines
        for line in lines:
            assert line.startswith(f"error: {path}: "), line
            rest = line[len(f"error: {path}: ") :]
            assert rest.strip(), line


# ------------------------------------------- extreme values of the units' parameters
#: The sections of each unit's parameters, with the scenario a short run of them uses.
UNIT_SECTIONS = {
    "kite": "onshore_L900.yaml",
    "controller": "onshore_L900.yaml",
    "planner": "onshore_L900.yaml",
    "platform": "platform_wave_a.yaml",
    "waves": "platform_wave_a.yaml",
    "tether_load": "platform_wave_a.yaml",
    "winch": "pumping_onshore.yaml",
}
#: Overrides that make each short run a few seconds of simulated time.
SHORT = {
    "onshore_L900.yaml": {
        "simulation": {"duration_s": 30.0, "transient_s": 10.0},
        "output": {"plots": False},
    },
    "platform_wave_a.yaml": {
        "simulation": {"duration_s": 30.0, "transient_s": 10.0},
        "output": {"plots": False},
    },
    "pumping_onshore.yaml": {"simulation": {"duration_s": 5.0}},
}
#: Values that reach a division, a logarithm, a square or an integer conversion badly.
EXTREMES = [0, 0.0, -1.0, 1e-300, 1e-12, -1e-12, 1e12, 1e300, -1e300, 10**400, 2**63, -(2**70)]


def _numeric_fields() -> list[tuple[str, str, int | None]]:
    """(section, field, list index or None) of every numeric parameter of the units."""
    from orchestrator.scenario.model import Scenario
    from orchestrator.scenario.schema import describe
    from orchestrator.scenario.system import system_scenario_type

    out = []
    for r in [*describe(Scenario), *describe(system_scenario_type())]:
        section, _, name = r["path"].partition(".")
        if section not in UNIT_SECTIONS or "." in name or (section, name, None) in out:
            continue
        allowed, default = r["allowed"], r["default"]
        if isinstance(default, list) and "number" in allowed:
            out += [(section, name, i) for i in range(len(default))]
        elif "number" in allowed or "integer" in allowed:
            out.append((section, name, None))
    return out


@st.composite
def extreme_parameters(draw):
    section, name, index = draw(st.sampled_from(_numeric_fields()))
    return section, name, index, draw(st.sampled_from(EXTREMES))


@settings(
    max_examples=max(10, EXAMPLES // 4),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(case=extreme_parameters())
# values that once reached a division, a square or a step count unchecked
@example(case=("kite", "lift_coefficient", None, 0))
@example(case=("kite", "wind_speed_m_s", None, 1e300))
@example(case=("kite", "tether_length_m", None, 1e-300))
@example(case=("controller", "sample_time_s", None, 1e-300))
@example(case=("waves", "peak_period_s", None, 1e-300))
@example(case=("winch", "drum_radius_m", None, 1e-300))
def test_extreme_unit_parameters_are_refused_or_run_never_a_traceback(case, run_cli, tmp_path):
    """Zero, tiny, huge, negative and out-of-range values of every numeric parameter of
    the kite, controller, planner, platform, waves, tether load and winch: `validate`
    refuses them in one line naming the field, or a short run ends (ok, or failed with
    one line, exit 3); never a traceback (a division by zero, an overflow)."""
    import uuid

    section, name, index, value = case
    scenario = UNIT_SECTIONS[section]
    data = yaml.safe_load((ROOT / "scenarios" / scenario).read_text(encoding="utf-8"))
    for key, sub in SHORT[scenario].items():
        data.setdefault(key, {}).update(sub)
    node = data.setdefault(section, {})
    if index is None:
        node[name] = value
    else:
        from orchestrator.scenario.model import Scenario
        from orchestrator.scenario.schema import to_plain

        default = to_plain(getattr(Scenario(), section))[name]
        items = list(node.get(name, default))
        items[index] = value
        node[name] = items
    path = tmp_path / f"{uuid.uuid4().hex}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, _, err = run_cli("validate", path)
    assert "Traceback" not in err and code in (0, 2), err
    if code == 2:
        for line in err.strip().splitlines():
            assert line.startswith(f"error: {path}: "), line
        assert f"{section}.{name}" in err or section in err, err
        return
    out = tmp_path / f"run-{path.stem}"
    code, _, err = run_cli("run", path, "--out", out, "--no-progress")
    assert "Traceback" not in err and code in (0, 3), (case, err)
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == (1 if code == 3 else 0), err
    assert (out / "summary.json").is_file()


# ------------------------------------------------------------------ SSP packages
#: Pieces of member names and component names: traversal, absolute and drive paths,
#: backslashes, control characters, a user's folder (``@VICTIM@``, an absolute path).
NAME_PARTS = ["..", ".", "", "resources", "a.fmu", "SystemStructure.ssd", "x\\..\\y", "C:",
              "@VICTIM@", "e\x1bvil", "nul\x00x", "ü", "A.FMU", "modelDescription.xml"]  # fmt: skip
#: Names a package may well hold (so that examples reach the FMUs), and the others.
GOOD_NAMES = ["resources/a.fmu", "resources/b.fmu", "kite", "platform", "modelDescription.xml"]
names = st.one_of(
    st.sampled_from(GOOD_NAMES),
    st.sampled_from(GOOD_NAMES),
    st.lists(st.sampled_from(NAME_PARTS), min_size=1, max_size=4).map("/".join),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=16),
    st.sampled_from(["@VICTIM@/a.fmu", "../../a.fmu", "/@VICTIM@", "resources/../a.fmu"]),
)
#: A model description fmpy may read, or not.
MODEL_DESCRIPTIONS = [
    b"",
    b'<fmiModelDescription fmiVersion="2.0"/>',
    b'<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" guid="g">'
    b'<CoSimulation modelIdentifier="m"/><ModelVariables/><ModelStructure/>'
    b"</fmiModelDescription>",
]


def _zip_bytes(members: list[tuple[str, str, bytes]], victim: Path) -> bytes:
    """A zip of ``(name, kind, data)`` members (kind: file, dir, link, zeros)."""
    import io
    import stat
    import warnings
    import zipfile

    buf = io.BytesIO()
    with warnings.catch_warnings(), zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        warnings.simplefilter("ignore")
        for name, kind, data in members:
            name = name.replace("@VICTIM@", str(victim))
            info = zipfile.ZipInfo(name + ("/" if kind == "dir" else ""))
            info.compress_type = zipfile.ZIP_DEFLATED
            if kind == "link":
                info.create_system = 3
                info.external_attr = (stat.S_IFLNK | 0o777) << 16
            zf.writestr(info, bytes(2 << 20) if kind == "zeros" else data)
    return buf.getvalue()


members = st.lists(
    st.tuples(
        names,
        st.sampled_from(["file", "file", "file", "dir", "link", "zeros"]),
        st.one_of(st.binary(max_size=48), st.sampled_from(MODEL_DESCRIPTIONS)),
    ),
    max_size=4,
)


@st.composite
def ssp_packages(draw):
    """(SSD text or None, components' (name, source), package members, FMU members)."""
    from test_ssp_safety import ssd

    components = draw(st.lists(st.tuples(names, names), min_size=1, max_size=3))
    form = draw(st.sampled_from(["ssd", "ssd", "ssd", "doctype", "bytes", "none"]))
    text = None
    if form in ("ssd", "doctype"):
        doctype = "<!DOCTYPE r [<!ENTITY n 'a'>]>" if form == "doctype" else ""
        text = ssd(components, doctype=doctype)
    elif form == "bytes":
        text = draw(st.text(max_size=64))
    return text, components, draw(members), draw(members)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(case=ssp_packages())
def test_validate_of_a_random_ssp_never_writes_outside_the_temporary_folder(
    case, run_cli, tmp_path
):
    """Random member names, component names, sources and small archives (the FMUs inside
    random archives too): ``validate`` exits 0 or 2 with one line per problem, never a
    traceback, and nothing outside the process's temporary folder is created or changed."""
    import tempfile

    from test_ssp_safety import snapshot

    text, components, package_members, fmu_members = case
    root = Path(tempfile.mkdtemp(dir=tmp_path))
    tmp, victim = root / "tmp", root / "victim"
    tmp.mkdir()
    victim.mkdir()
    (victim / "a.fmu").write_text("years of work")
    fmu = _zip_bytes(fmu_members, victim)
    files = [(s, "file", fmu) for _, s in components]
    if text is not None:
        files.append(("SystemStructure.ssd", "file", text.encode()))
    try:
        data = _zip_bytes(files + package_members, victim)
    except (UnicodeEncodeError, ValueError):
        return  # a name zipfile cannot write
    pkg = root / "x.ssp"
    pkg.write_bytes(data)
    before = snapshot(root, tmp)
    saved, tempfile.tempdir = tempfile.tempdir, str(tmp)
    try:
        code, _, err = run_cli("validate", pkg, "--set", "simulation.duration_s=1")
    finally:
        tempfile.tempdir = saved
    assert snapshot(root, tmp) == before
    assert "Traceback" not in err
    assert len(err.encode()) <= MAX_MESSAGE_BYTES
    assert code in (0, 2), err
    if code == 2:
        lines = err.strip().splitlines()
        assert lines and all(line.startswith(f"error: {pkg}: ") for line in lines), err
