"""Commands that read a saved run folder: a damaged one is one line, writes only where allowed.

``awe-cosim plot``, ``awe-cosim compare`` and ``orchestrator.api.load_run`` /
``api.spectra`` on folders damaged in every way a file can be (truncated, not of its
format, JSON of the wrong shape or types): exit 2 (a ``RunFolderError`` in the API) with
one line naming the file, never a traceback, nothing written. ``plot --out`` and
``compare --out`` follow the rules of ``run --out``; ``plot`` in place replaces the
run's own figures only; a system (pumping) run is re-plotted like the others. A
property-based test (Hypothesis) corrupts each file of a real run folder at random.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import orchestrator.api as awe
from orchestrator.analysis.results import write_timeseries
from orchestrator.cli.main import main
from orchestrator.errors import RunFolderError, UserError
from orchestrator.runs import figures

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
SHORT = ["--set", "simulation.figure_eights=3", "--set", "simulation.transient_s=60"]
PART = Path("timeseries.parquet") / "part-000000.parquet"


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> dict[str, Path]:
    """A short onshore run (Parquet) and the same run with its time series as CSV and
    as npz (rewritten from the Parquet one)."""
    root = tmp_path_factory.mktemp("run_folders")
    runs = {"parquet": root / "parquet"}
    cmd = ["run", str(SCEN / "onshore_L600.yaml"), "--out", str(runs["parquet"]), *SHORT]
    assert main([*cmd, "--no-progress"]) == 0
    run = awe.load_run(runs["parquet"])
    columns = json.loads((runs["parquet"] / "columns.json").read_text(encoding="utf-8"))
    docs = {c: m["description"] for c, m in columns.items()}
    units = {c: m["unit"] for c, m in columns.items()}
    for fmt in ("csv", "npz"):
        runs[fmt] = root / fmt
        shutil.copytree(runs["parquet"], runs[fmt])
        shutil.rmtree(runs[fmt] / "timeseries.parquet")
        data = run.data[list(columns)].to_numpy()
        write_timeseries(runs[fmt], data, list(columns), docs, fmt=fmt, units=units, digits=17)
    return runs


def _edit_json(name: str, change: Callable[[dict], object]) -> Callable[[Path], None]:
    def damage(run: Path) -> None:
        data = json.loads((run / name).read_text(encoding="utf-8"))
        new = change(data)
        (run / name).write_text(json.dumps(data if new is None else new), encoding="utf-8")

    return damage


def _truncate(name: str | Path, keep: float = 0.5) -> Callable[[Path], None]:
    def damage(run: Path) -> None:
        raw = (run / name).read_bytes()
        (run / name).write_bytes(raw[: int(len(raw) * keep)])

    return damage


def _write(name: str | Path, content: bytes) -> Callable[[Path], None]:
    return lambda run: (run / name).write_bytes(content)


def _csv_header(header: str) -> Callable[[Path], None]:
    def damage(run: Path) -> None:
        lines = (run / "timeseries.csv").read_text(encoding="utf-8").split("\n", 1)
        (run / "timeseries.csv").write_text(header + "\n" + lines[1], encoding="utf-8")

    return damage


def _npz_without_columns(run: Path) -> None:
    with np.load(run / "timeseries.npz") as z:
        data = z["data"]
    with open(run / "timeseries.npz", "wb") as f:
        np.savez(f, data=data)


def _no_time_series(run: Path) -> None:
    shutil.rmtree(run / "timeseries.parquet")


GARBAGE = b"\x00\xffPAR1 not a file of this kind \x89\n{[" * 7
#: name: (run variant, damage, the file the message names; None: the reader does not
#: read it and gives a correct result)
DAMAGES: dict[str, tuple[str, Callable[[Path], None], str | None]] = {
    "summary truncated": ("parquet", _truncate("summary.json"), "summary.json"),
    "summary a JSON list": ("parquet", _write("summary.json", b"[1, 2, 3]\n"), "summary.json"),
    "summary a JSON number": ("parquet", _write("summary.json", b"42"), "summary.json"),
    "summary not UTF-8": ("parquet", _write("summary.json", GARBAGE), "summary.json"),
    "summary status a number": (
        "parquet",
        _edit_json("summary.json", lambda d: d.update(status=7)),
        "summary.json",
    ),
    "summary without status": (
        "parquet",
        _edit_json("summary.json", lambda d: d.pop("status")),
        "summary.json",
    ),
    "summary scenario a list": (
        "parquet",
        _edit_json("summary.json", lambda d: d.update(scenario=[1])),
        "summary.json",
    ),
    "summary window a string": (
        "parquet",
        _edit_json("summary.json", lambda d: d.update(window_start_s="soon")),
        "summary.json",
    ),
    "summary a metric beyond floats": (
        "parquet",
        _edit_json("summary.json", lambda d: d.update(tether_force_mean_kN=10**400)),
        "summary.json",
    ),
    "summary spectra a string": (
        "parquet",
        _edit_json("summary.json", lambda d: d.update(spectra="none")),
        "summary.json",
    ),
    "summary NaN": ("parquet", _write("summary.json", b'{"status": "ok", "x": NaN}'), "summary"),
    "columns garbage": ("parquet", _write("columns.json", GARBAGE), "columns.json"),
    "columns truncated": ("parquet", _truncate("columns.json"), "columns.json"),
    "columns a list": ("parquet", _write("columns.json", b'["t_s"]'), "columns.json"),
    "columns unit a number": (
        "parquet",
        _edit_json("columns.json", lambda d: d["t_s"].update(unit=1)),
        "columns.json",
    ),
    "columns of another file": (
        "parquet",
        _edit_json("columns.json", lambda d: {"x_m": d["t_s"], **d}),
        "columns.json",
    ),
    "parquet part of another table": (
        "parquet",
        lambda run: shutil.copy(run / "tether_force_spectrum.parquet", run / PART),
        "columns.json",
    ),
    "parquet part truncated": ("parquet", _truncate(PART, 0.7), "part-000000.parquet"),
    "parquet part garbage": ("parquet", _write(PART, GARBAGE), "part-000000.parquet"),
    "no time series": ("parquet", _no_time_series, "timeseries"),
    "csv header short": ("csv", _csv_header("t_s,tether_force_N"), "timeseries.csv"),
    "csv header duplicate": ("csv", _csv_header("t_s," * 27 + "t_s"), "timeseries.csv"),
    "csv header empty": ("csv", _csv_header(""), "timeseries.csv"),
    "csv header a name missing": ("csv", _csv_header("t_s" + "," * 27), "timeseries.csv"),
    "csv truncated in a line": ("csv", _truncate("timeseries.csv", 0.61), "timeseries.csv"),
    "csv text in a value": (
        "csv",
        lambda run: (run / "timeseries.csv").write_text(
            (run / "timeseries.csv").read_text(encoding="utf-8").replace("\n1", "\nx1", 1)
        ),
        "timeseries.csv",
    ),
    "npz not an npz": ("npz", _write("timeseries.npz", GARBAGE), "timeseries.npz"),
    "npz truncated": ("npz", _truncate("timeseries.npz"), "timeseries.npz"),
    "npz without columns": ("npz", _npz_without_columns, "timeseries.npz"),
    "spectrum truncated": (
        "parquet",
        _truncate("tether_force_spectrum.parquet"),
        "tether_force_spectrum.parquet",
    ),
    "spectrum garbage": (
        "parquet",
        _write("tether_force_spectrum.parquet", GARBAGE),
        "tether_force_spectrum.parquet",
    ),
}
#: What each reader reads: plot (every file but the spectra, which it writes), compare
#: --out (every file; a run without a time series is compared without its overlay),
#: load_run (summary, columns, time series), api.spectra (the spectrum files).
READS = {
    "plot": lambda name: "spectrum" not in name,
    "compare": lambda name: name != "no time series",
    "load_run": lambda name: "spectrum" not in name,
    "spectra": lambda name: "spectrum" in name,
}


def _damaged(saved: dict[str, Path], tmp_path: Path, name: str) -> Path:
    variant, damage, _ = DAMAGES[name]
    run = tmp_path / "damaged"
    shutil.copytree(saved[variant], run)
    damage(run)
    return run


def _one_line(err: str, named: str) -> None:
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert named in lines[0], err


@pytest.mark.parametrize("name", list(DAMAGES))
def test_plot_of_a_damaged_run_folder_is_one_line(saved, tmp_path, run_cli, name):
    run = _damaged(saved, tmp_path, name)
    out = tmp_path / "figures"
    code, _, err = run_cli("plot", run, "--out", out)
    if not READS["plot"](name):  # the spectrum files are written, not read
        assert code == 0, err
        assert sorted(p.name for p in out.glob("*.png")) == sorted(figures.FIGURES["onshore"])
        return
    assert code == 2
    _one_line(err, DAMAGES[name][2])
    assert not out.exists()  # checked before anything is written


@pytest.mark.parametrize("name", list(DAMAGES))
def test_compare_of_a_damaged_run_folder_is_one_line(saved, tmp_path, run_cli, name):
    run = _damaged(saved, tmp_path, name)
    out = tmp_path / "cmp"
    code, _, err = run_cli("compare", saved["parquet"], run, "--out", out)
    if not READS["compare"](name):
        assert code == 0, err
        # the summaries and spectra are compared; without a time series, no overlay
        assert (out / "compare_tether_force_spectrum.png").is_file()
        assert not (out / "compare_timeseries.png").exists()
        return
    assert code == 2
    _one_line(err, DAMAGES[name][2])
    assert not out.exists()


@pytest.mark.parametrize("name", list(DAMAGES))
def test_load_run_and_spectra_of_a_damaged_run_folder_raise_one_line(saved, tmp_path, name):
    run = _damaged(saved, tmp_path, name)
    for reader, call in (("load_run", awe.load_run), ("spectra", awe.spectra)):
        if not READS[reader](name):
            call(run)  # reads what it reads, unharmed
            continue
        with pytest.raises(RunFolderError) as info:
            call(run)
        _one_line(str(info.value), DAMAGES[name][2])
        assert isinstance(info.value, UserError)


def _digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != ".awe-cosim.lock"
    }


def test_plot_out_onto_another_run_needs_force_and_never_a_folder_it_reads(
    saved, tmp_path, run_cli
):
    other = tmp_path / "other"
    shutil.copytree(saved["csv"], other)
    before = _digest(other)
    code, _, err = run_cli("plot", saved["parquet"], "--out", other)
    assert code == 2 and "not empty (use --force" in err
    assert _digest(other) == before
    # a folder without the project's marker is never replaced, not even with --force
    (other / ".awe-cosim").unlink()
    before = _digest(other)
    code, _, err = run_cli("plot", saved["parquet"], "--out", other, "--force")
    assert code == 2 and "not an awe-cosim output directory" in err
    assert _digest(other) == before
    # nor a folder that holds the run being re-plotted, marked or not
    parent = tmp_path / "sweep"
    parent.mkdir()
    (parent / ".awe-cosim").write_text('{"kind": "sweep"}')
    shutil.copytree(saved["parquet"], parent / "case")
    before = _digest(parent)
    code, _, err = run_cli("plot", parent / "case", "--out", parent, "--force")
    assert code == 2 and "holds the folder" in err
    assert _digest(parent) == before
    # compare --out: the same rules, never one of the runs compared
    code, _, err = run_cli(
        "compare", saved["parquet"], parent / "case", "--out", parent / "case", "--force"
    )
    assert code == 2 and "is the folder" in err
    assert _digest(parent) == before
    # with --force a marked folder is replaced by the figures
    (other / ".awe-cosim").write_text('{"kind": "run"}')
    code, _, err = run_cli("plot", saved["parquet"], "--out", other, "--force")
    assert code == 0, err
    names = {p.name for p in other.iterdir()} - {".awe-cosim", ".awe-cosim.lock"}
    assert names == {*figures.FIGURES["onshore"], "tether_force_spectrum.parquet"}
    assert json.loads((other / ".awe-cosim").read_text())["kind"] == "plot"


def test_plot_in_place_replaces_the_run_s_own_figures_only(saved, tmp_path, run_cli):
    run = tmp_path / "run"
    shutil.copytree(saved["parquet"], run)
    (run / "notes.txt").write_text("mine")
    (run / "kite_path.png").unlink()
    own = {"kite_path.png", "tether_force.png", "tether_force_spectrum.png"}
    own.add("tether_force_spectrum.parquet")
    kept = {k: v for k, v in _digest(run).items() if k not in own}
    code, _, err = run_cli("plot", run)
    assert code == 0, err
    after = _digest(run)
    assert own <= set(after)  # every figure and spectrum file written again
    assert {k: v for k, v in after.items() if k not in own} == kept
    assert not [p for p in run.iterdir() if ".partial" in p.name]
    # never while another process writes into the folder (e.g. run --force into it)
    from filelock import FileLock

    with FileLock(str(run / ".awe-cosim.lock")):
        (run / "tether_force.png").unlink()
        before = _digest(run)
        code, _, err = run_cli("plot", run)
    assert code == 2 and "another awe-cosim process is writing" in err
    assert _digest(run) == before


@pytest.fixture(scope="module")
def pumping_run(tmp_path_factory) -> Path:
    """A short pumping run onshore (``kind: system``): 600 -> 640 m cycles of about
    18 s, 40 s simulated, two complete cycles."""
    out = tmp_path_factory.mktemp("pumping") / "run"
    sets = {
        "simulation.duration_s": 40,
        "winch.max_length_m": 640,
        "winch.transition_time_s": 4,
    }
    args = [a for k, v in sets.items() for a in ("--set", f"{k}={v}")]
    cmd = ["run", str(SCEN / "pumping_onshore.yaml"), "--out", str(out), *args, "--no-progress"]
    assert main(cmd) == 0
    return out


def test_plot_redraws_a_system_run_as_the_run_drew_it(pumping_run, tmp_path, run_cli):
    summary = json.loads((pumping_run / "summary.json").read_text(encoding="utf-8"))
    assert summary["kind"] == "system" and summary["n_cycles"] >= 2
    drawn = summary["plots"]
    assert drawn and set(drawn) <= set(figures.SYSTEM_FIGURES)
    originals = {n: (pumping_run / n).read_bytes() for n in drawn}
    out = tmp_path / "again"
    code, _, err = run_cli("plot", pumping_run, "--out", out)
    assert code == 0, err
    assert sorted(p.name for p in out.glob("*.png")) == sorted(drawn)
    for n in drawn:  # the same figures as the run's, from the saved time series
        assert (out / n).read_bytes() == originals[n], n
    run = tmp_path / "run"
    shutil.copytree(pumping_run, run)
    for n in drawn:
        (run / n).unlink()
    code, _, err = run_cli("plot", run)
    assert code == 0, err
    assert {n: (run / n).read_bytes() for n in drawn} == originals


def _rewritten(run: Path, to: Path, rows: int, drop: str | None = None) -> Path:
    """A copy of ``run`` with its first ``rows`` samples only and without ``drop``."""
    shutil.copytree(run, to)
    shutil.rmtree(to / "timeseries.parquet")
    meta = json.loads((to / "columns.json").read_text(encoding="utf-8"))
    data = awe.load_run(run).data
    keep = [c for c in meta if c != drop]
    docs = {c: meta[c]["description"] for c in keep}
    units = {c: meta[c]["unit"] for c in keep}
    write_timeseries(to, data[keep].to_numpy()[:rows], keep, docs, units=units)
    return to


def test_plot_of_a_system_run_without_cycle_figures_is_one_line(pumping_run, tmp_path, run_cli):
    """A system run without a complete pumping cycle, or without a winch, has no figures:
    one line, nothing written."""
    short = _rewritten(pumping_run, tmp_path / "short", rows=80)  # 8 s: no cycle ends
    phase = next(c for c in awe.load_run(pumping_run).data.columns if c.endswith("winch.phase"))
    bare = _rewritten(pumping_run, tmp_path / "bare", rows=10**6, drop=phase)
    for run, says in ((short, "no complete pumping cycle"), (bare, "without a winch")):
        code, _, err = run_cli("plot", run, "--out", tmp_path / "out")
        assert code == 2 and says in err, err
        _one_line(err, str(run))
        assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ property-based

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

EXAMPLES = int(os.environ.get("AWE_HYPOTHESIS_EXAMPLES", "60"))
FILES = {
    "parquet": ["summary.json", "columns.json", str(PART), "tether_force_spectrum.parquet"],
    "csv": ["summary.json", "columns.json", "timeseries.csv", "tether_force_spectrum.parquet"],
    "npz": ["summary.json", "columns.json", "timeseries.npz", "tether_force_spectrum.parquet"],
}
JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=12), inner),
    max_leaves=30,
)


@st.composite
def corruption(draw):
    variant = draw(st.sampled_from(sorted(FILES)))
    name = draw(st.sampled_from(FILES[variant]))
    how = draw(st.sampled_from(["truncate", "bytes", "json", "field"]))
    if how == "truncate":
        arg = draw(st.floats(0.0, 1.0))
    elif how == "bytes":
        arg = draw(st.binary(max_size=400))
    elif how == "json":
        arg = draw(JSON)
    else:  # a field of a JSON file replaced by any JSON value
        arg = (draw(st.integers(0, 10**9)), draw(JSON))
    return variant, name, how, arg


def _corrupt(run: Path, name: str, how: str, arg) -> None:
    path = run / name
    raw = path.read_bytes()
    if how == "truncate":
        path.write_bytes(raw[: int(len(raw) * arg)])
    elif how == "bytes":
        path.write_bytes(arg)
    elif how == "json":
        path.write_text(json.dumps(arg), encoding="utf-8")
    elif name.endswith(".json"):  # a field at any depth
        data = json.loads(raw)
        i, value = arg
        where = data
        while True:
            key = sorted(where)[i % len(where)]
            i //= len(where)
            if not isinstance(where[key], dict) or not where[key] or i % 3 == 0:
                break
            where = where[key]
        where[key] = value
        path.write_text(json.dumps(data), encoding="utf-8")
    else:  # (a value changed inside a data file is another valid record: not damage)
        path.write_bytes(raw[: (arg[0] % 201) * len(raw) // 201])


def _reads(run: Path, tmp: Path) -> None:
    """Every reader of a run folder (nothing drawn: the checks of plot, all reading of
    compare, load_run, spectra)."""
    run_data = awe.load_run(run)
    assert run_data.data.shape[1] > 0
    figures.saved_run(run)
    figures.read_compared([run])
    awe.spectra(run)
    awe.compare([run, run])


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(case=corruption())
def test_random_corruption_of_a_run_folder_is_one_line_or_a_correct_result(saved, case):
    variant, name, how, arg = case
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        shutil.copytree(saved[variant], run)
        _corrupt(run, name, how, arg)
        try:
            _reads(run, Path(tmp))
        except UserError as exc:
            text = str(exc)
            assert "\n" not in text and len(text) <= 400, text
            assert Path(name).name in text or str(run) in text, text
            return
        # no error: what was read is the run as saved (a time series cut after a whole
        # line is the run up to that line)
        original = awe.load_run(saved[variant]).data
        data = awe.load_run(run).data
        assert list(data.columns) == list(original.columns)
        np.testing.assert_array_equal(data.to_numpy(), original.to_numpy()[: len(data)])


FIGURE_FIELDS = ("window_start_s", "window_end_s", "f_traj_hz", "span_final_rad", "name")
NUMBER = st.none() | st.integers(-(10**6), 10**6) | st.floats(allow_nan=False)


@settings(
    max_examples=int(os.environ.get("AWE_FIGURE_EXAMPLES", "8")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(values=st.dictionaries(st.sampled_from(FIGURE_FIELDS), NUMBER | st.text(max_size=300)))
def test_random_values_of_what_the_figures_use_are_drawn_or_one_line(saved, values):
    """The summary's fields the figures are drawn from, at random values: the figures
    are drawn, or one line names summary.json."""
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        shutil.copytree(saved["parquet"], run)
        _edit_json("summary.json", lambda d: d.update(values))(run)
        try:
            paths = figures.replot(run, Path(tmp) / "out")
        except UserError as exc:
            text = str(exc)
            assert "\n" not in text and "summary.json" in text, text
            assert not (Path(tmp) / "out").exists()
            return
        assert sorted(p.name for p in paths) == sorted(figures.FIGURES["onshore"])
