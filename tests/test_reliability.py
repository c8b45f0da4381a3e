"""Reliability: no data lost, no unbounded work, every failure named, interruptions kept.

The rules of docs/reliability.md, each tried the way a careless or hostile user would:
output directories (marker, working directory, lock, --force after the checks), the size
of a run estimated at validation, bounded messages, physically impossible inputs, the
sweep cache, FMU states without pickle, and signals during runs and sweeps.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator.analysis.results import load_run

ROOT = Path(__file__).resolve().parents[1]
ONSHORE = ROOT / "scenarios" / "onshore_L900.yaml"
PLATFORM = ROOT / "scenarios" / "platform_wave_a.yaml"
COUPLED = ROOT / "scenarios" / "wave_a_L900.yaml"
QUICK = ["--set", "simulation.figure_eights=3", "--set", "simulation.transient_s=150"]


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")  # the user's environment


def _cli(*args: str | Path, cwd: Path | None = None, group: bool = False) -> subprocess.Popen:
    """The command in a new process; with ``group`` in a process group of its own (as a
    terminal starts a command, so that a signal can reach it and its workers together)."""
    return subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli.main", *map(str, args)],
        cwd=cwd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=group,
    )


# ---------------------------------------------------------------- (a) output directories
@pytest.mark.parametrize("command", ["run", "sweep"])
@pytest.mark.parametrize("out", ["", ".", ".."])
def test_working_directory_and_its_parents_are_never_output(
    run_cli, tmp_path, monkeypatch, out, command
):
    work = tmp_path / "work"
    work.mkdir()
    (work / "precious.txt").write_text("user data")
    monkeypatch.chdir(work)
    if command == "run":
        code, _, err = run_cli("run", ONSHORE, "--out", out, "--force", *QUICK)
    else:
        sweep = _sweep(tmp_path)
        code, _, err = run_cli("sweep", sweep, "--out", out, "--force", "--no-progress")
    assert code == 2
    assert "working directory" in err or "empty path" in err
    assert "Traceback" not in err
    assert (work / "precious.txt").read_text() == "user data"


def test_force_deletes_only_marked_directories_and_only_after_the_checks(run_cli, tmp_path):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("years of work")
    code, _, err = run_cli("run", ONSHORE, "--out", foreign, "--force", *QUICK)
    assert code == 2 and "not an awe-cosim output directory" in err
    assert (foreign / "thesis.tex").exists()
    # a directory of ours: --force with a bad input keeps the old results
    out = tmp_path / "run"
    out.mkdir()
    (out / ".awe-cosim").write_text('{"kind": "run"}')
    (out / "summary.json").write_text('{"status": "ok"}')
    code, _, err = run_cli(
        "run",
        ONSHORE,
        "--out",
        out,
        "--force",
        "--set",
        "platform.database=missing.nc",
        "--set",
        "kind=platform",
        "--set",
        "simulation.duration_s=10",
    )
    assert code == 2 and "platform.database" in err
    assert (out / "summary.json").read_text() == '{"status": "ok"}'


def test_output_path_that_is_a_file_or_read_only_is_one_line(run_cli, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = run_cli("run", ONSHORE, "--out", f, *QUICK)
    assert code == 2 and "not a directory" in err
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        code, _, err = run_cli("run", ONSHORE, "--out", ro / "x", *QUICK)
        assert code == 2 and "cannot create" in err and "Traceback" not in err


def test_one_process_per_output_directory(run_cli, tmp_path):
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time\n"
            "from orchestrator.runs.outdir import output_dir\n"
            "with output_dir(sys.argv[1], kind='run'):\n"
            "    print('locked', flush=True); time.sleep(60)\n",
            str(out),
        ],
        env=_env(),
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        code, _, err = run_cli("run", ONSHORE, "--out", out, "--force", *QUICK)
        assert code == 2 and "another awe-cosim process" in err
    finally:
        holder.kill()
        holder.wait()


# ---------------------------------------------------------------- (b) atomic writes
def test_writers_leave_no_partial_file(tmp_path):
    from orchestrator.analysis.results import atomic_path, write_summary

    target = tmp_path / "summary.json"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed while writing")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]
    write_summary(tmp_path, {"status": "ok", "x": float("nan")})
    assert json.loads(target.read_text())["x"] is None  # strict JSON


def test_streamed_csv_appears_whole_when_the_writer_closes(tmp_path):
    """The CSV grows under a hidden temporary name; closing the writer (here after a
    failure) renames it, with every block appended so far."""
    from orchestrator.analysis.results import TimeSeriesWriter, read_timeseries

    writer = TimeSeriesWriter(tmp_path, ["t_s", "x_m"], {}, fmt="csv", block_rows=4)
    data = np.column_stack([np.arange(10) * 0.5, np.arange(10) ** 2])
    writer.append(data[:9])
    assert not (tmp_path / "timeseries.csv").exists()
    assert len(list(tmp_path.glob(".timeseries.*.partial.csv"))) == 1
    path = writer.close(failed=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["columns.json", "timeseries.csv"]
    np.testing.assert_array_equal(read_timeseries(path)["x_m"], data[:9, 1])


def test_finite_sink_keeps_the_samples_before_the_first_non_finite_one():
    from orchestrator.errors import RunError
    from orchestrator.runs.checks import finite_sink

    got: list[np.ndarray] = []
    sink = finite_sink(lambda b: got.append(b.copy()), ["t_s", "x_m", "y_N"], "the test")
    block = np.column_stack([np.arange(6.0), np.ones(6), np.ones(6)])
    sink(block)
    bad = block + 6.0
    bad[2, 2] = np.inf
    with pytest.raises(RunError, match=r"t = 8\.000 s.*the test returned non-finite.*y_N"):
        sink(bad)
    sink(bad)  # the recorder's last flush as the run unwinds: nothing more is kept
    kept = np.vstack(got)
    np.testing.assert_array_equal(kept[:, 0], np.arange(8.0))
    assert np.all(np.isfinite(kept))


# ---------------------------------------------------------------- (e) size of a run
@pytest.mark.parametrize(
    ("scenario", "overrides", "path"),
    [
        # an npz run holds its whole record in memory (a streamed one: see below)
        (
            ONSHORE,
            ["simulation.duration_s=1000000000000", "output.timeseries=npz"],
            "simulation.duration_s",
        ),
        (
            ONSHORE,
            ["simulation.max_duration_s=1.0e+13", "output.timeseries=none"],
            "simulation.max_duration_s",
        ),
        (PLATFORM, ["simulation.duration_s=1.0e+12"], "simulation.duration_s"),
        (PLATFORM, ["waves.record_length_s=1.0e+12"], "waves.record_length_s"),
    ],
)
def test_run_size_is_refused_at_validation(run_cli, scenario, overrides, path):
    sets = [a for o in overrides for a in ("--set", o)]
    t0 = time.perf_counter()
    code, _, err = run_cli("validate", scenario, *sets)
    assert code == 2
    assert f"{path}: the run would need about" in err and "simulation.max_memory_mb" in err
    assert time.perf_counter() - t0 < 30


def test_streamed_run_needs_a_block_not_its_record(run_cli):
    """A kite run streamed to its file holds a block and its steady window, whatever its
    length: a run whose whole record would need about 1.9 GB (3 million rows of 28 values,
    three copies) fits a 100 MB limit when streamed (a block of 65,536 rows, three copies,
    and 10,500 s of steady window: about 64 MB),
    not as npz (held in memory until the end)."""
    sets = ["--set", "simulation.duration_s=300000", "--set", "simulation.max_memory_mb=100"]
    for fmt, expected in (("parquet", 0), ("csv", 0), ("npz", 2)):
        code, _, err = run_cli("validate", ONSHORE, *sets, "--set", f"output.timeseries={fmt}")
        assert code == expected, (fmt, err)


def test_memory_limit_can_be_raised_and_lowered(run_cli):
    code, _, _ = run_cli("validate", PLATFORM, "--set", "simulation.max_memory_mb=1")
    assert code == 2  # a 30-minute platform run needs more than 1 MB
    code, _, _ = run_cli("validate", PLATFORM, "--set", "simulation.max_memory_mb=100000")
    assert code == 0


PUMPING = ROOT / "scenarios" / "pumping_onshore.yaml"
SYSTEM_WAVES = ROOT / "scenarios" / "examples" / "system_wave_a.yaml"


@pytest.mark.parametrize(
    ("scenario", "overrides", "path", "limits"),
    [
        # a system's wave record is refused before its platform is built
        (SYSTEM_WAVES, ["waves.record_length_s=1.0e+11"], "waves.record_length_s", ["memory"]),
        (
            PUMPING,
            ["simulation.duration_s=1.0e+10"],
            "simulation.duration_s",
            ["memory", "output", "wall_time"],
        ),
        # streamed: the memory is bounded, the file and the time are not
        (
            ONSHORE,
            ["simulation.duration_s=1.0e+12"],
            "simulation.duration_s",
            ["output", "wall_time"],
        ),
        (
            COUPLED,
            ["simulation.duration_s=1.0e+12", "coupling.backend=inprocess"],
            "simulation.duration_s",
            ["output", "wall_time"],
        ),
        (
            PLATFORM,
            ["simulation.duration_s=1.0e+9", "simulation.max_memory_mb=1.0e+9"],
            "simulation.duration_s",
            ["output", "wall_time"],
        ),
    ],
)
@pytest.mark.parametrize("command", ["validate", "run"])
def test_every_kind_is_sized_before_it_starts(
    run_cli, tmp_path, scenario, overrides, path, limits, command
):
    """Memory, time-series file and wall time of every kind of run are estimated before
    anything is built or written: one line per exceeded limit naming the field and the
    limit, exit 2, the output folder never created."""
    sets = [a for o in overrides for a in ("--set", o)]
    out = tmp_path / "out"
    extra = ["--out", out] if command == "run" else []
    t0 = time.perf_counter()
    code, _, err = run_cli(command, scenario, *sets, *extra)
    assert time.perf_counter() - t0 < 30
    assert code == 2, err
    assert "Traceback" not in err and not out.exists()
    lines = err.strip().splitlines()
    assert len(lines) == len(limits), err
    for line, limit in zip(lines, limits, strict=True):
        assert line.startswith(f"error: {scenario}: {path}: the run would "), line
        assert f"simulation.max_{limit}" in line and f"raise simulation.max_{limit}" in line


def test_output_and_wall_time_limits_can_be_raised_and_lowered(run_cli):
    """An onshore run of 10^7 s (10^8 rows of 28 values: 21 GB as Parquet, 10^9 kite
    steps) exceeds the default output limit (10 GB) only; raised, it passes (its memory
    is a block); a wall-time limit of an hour refuses it, a CSV file is twice as large; unwritten
    (none) it is held in memory."""
    long = ["--set", "simulation.duration_s=10000000"]
    code, _, err = run_cli("validate", ONSHORE, *long)
    assert code == 2 and "simulation.max_output_mb = 10,000 MB" in err
    assert "max_wall_time_h" not in err
    raised = [*long, "--set", "simulation.max_output_mb=30000"]
    code, _, err = run_cli("validate", ONSHORE, *raised)
    assert code == 0, err
    code, _, err = run_cli("validate", ONSHORE, *raised, "--set", "output.timeseries=csv")
    assert code == 2 and "as csv" in err
    code, _, err = run_cli("validate", ONSHORE, *raised, "--set", "simulation.max_wall_time_h=1")
    assert code == 2 and "simulation.max_wall_time_h = 1 h" in err, err
    code, _, err = run_cli("validate", ONSHORE, *long, "--set", "output.timeseries=none")
    # nothing written: no output limit, but the record is held in memory
    assert code == 2 and "max_output_mb" not in err and "simulation.max_memory_mb" in err


def test_output_larger_than_the_free_disk_is_refused(run_cli, tmp_path, monkeypatch):
    """The time series must fit the free space of the output folder's file system (its
    nearest existing parent): `run` and `validate --out` check it, nothing is written."""
    import collections
    import shutil as shutil_mod

    from orchestrator.runs import checks

    real = shutil_mod.disk_usage
    seen = []

    def small_disk(path):
        seen.append(Path(path))
        usage = collections.namedtuple("usage", "total used free")
        return usage(real(path).total, 0, 2 * 2**20)  # 2 MB free

    monkeypatch.setattr(checks.shutil, "disk_usage", small_disk)
    out = tmp_path / "new" / "out"
    sets = ["--set", "simulation.duration_s=2000"]  # 20,001 rows of 28 values: 4.3 MB
    code, _, err = run_cli("run", ONSHORE, *sets, "--out", out)
    assert code == 2 and "MB free on the file system of" in err, err
    assert not out.exists() and seen[-1] == tmp_path
    code, _, err = run_cli("validate", ONSHORE, *sets, "--out", out)
    assert code == 2 and str(out) in err
    code, _, err = run_cli("validate", ONSHORE, *sets)  # no output folder named
    assert code == 0, err
    code, _, err = run_cli("validate", ONSHORE, "--set", "simulation.duration_s=450", "--out", out)
    assert code == 0, err  # 4,501 rows: 1.0 MB fits


@pytest.mark.parametrize(
    ("scenario", "overrides", "slow"),
    [
        (
            ONSHORE,
            ["simulation.duration_s=300", "simulation.transient_s=100"],
            "kite_unit.unit.KiteUnit.reset",
        ),
        (
            PLATFORM,
            ["simulation.duration_s=120", "simulation.transient_s=10"],
            "platform_unit.cummins.CumminsModel.__init__",
        ),
        (
            COUPLED,
            [
                "simulation.duration_s=200",
                "simulation.transient_s=100",
                "coupling.backend=inprocess",
            ],
            "orchestrator.master.execution.Execution.initialize",
        ),
        (
            PUMPING,
            ["simulation.duration_s=60"],
            "orchestrator.master.execution.Execution.initialize",
        ),
    ],
)
def test_realtime_factor_is_the_steppings_not_the_set_up(
    run_cli, tmp_path, monkeypatch, scenario, overrides, slow
):
    """A set-up that takes 1.5 s (the units built and initialised) is reported as
    set-up, not as stepping: realtime_factor = simulated time / stepping time, and the
    set-up, the stepping and the rest add up to the wall time."""
    import importlib

    module, cls, name = slow.rsplit(".", 2)
    owner = getattr(importlib.import_module(module), cls)
    original = getattr(owner, name)
    calls = []

    def slowed(self, *args, **kwargs):  # (the checks before the run may set up too)
        time.sleep(1.5)
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(owner, name, slowed)
    sets = [a for o in overrides for a in ("--set", o)]
    out = tmp_path / "out"
    if scenario != PUMPING:  # (a system run has no plots but its cycles')
        sets += ["--set", "output.plots=false"]
    code, _, err = run_cli("run", scenario, *sets, "--out", out)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert calls
    assert s["setup_time_s"] >= 1.5
    assert s["realtime_factor"] == pytest.approx(s["sim_time_s"] / s["stepping_time_s"])
    assert s["setup_time_s"] + s["stepping_time_s"] <= s["wall_time_s"]
    assert s["stepping_time_s"] < s["wall_time_s"] - 1.5


# ---------------------------------------------------------------- bounded messages
def test_alias_chain_gives_a_short_message(run_cli, tmp_path):
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    text = "x-aliases:\n" + "\n".join("  " + line for line in lines)
    text += "\nkite:\n  tether_length_m: *a8\n"
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    assert len(text) < 1000
    t0 = time.perf_counter()
    code, _, err = run_cli("validate", path)
    assert code == 2
    assert len(err) < 4000
    assert "kite.tether_length_m: got" in err
    assert time.perf_counter() - t0 < 10


def test_duplicate_keys_and_deep_nesting_are_refused(run_cli, tmp_path):
    dup = tmp_path / "dup.yaml"
    dup.write_text("simulation: {duration_s: 500}\nkite: {}\nsimulation: {transient_s: 1}\n")
    code, _, err = run_cli("validate", dup)
    assert code == 2 and "duplicate key 'simulation'" in err
    deep = tmp_path / "deep.yaml"
    deep.write_text("kite: " + "[" * 20000 + "]" * 20000 + "\n")
    code, _, err = run_cli("validate", deep)
    assert code == 2 and "Traceback" not in err and len(err) < 1000


def test_many_problems_are_counted_not_all_printed(run_cli, tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text(yaml.safe_dump({"kite": {f"k{i}": i for i in range(5000)}}))
    code, _, err = run_cli("validate", path)
    assert code == 2 and "more problems" in err and len(err) < 20000


# ---------------------------------------------------------------- (h) impossible inputs
@pytest.mark.parametrize(
    ("scenario", "override", "path", "words"),
    [
        (
            PLATFORM,
            "waves.peak_period_s=0.2;waves.significant_height_m=0.001",
            "waves.peak_period_s",
            "highest represented",
        ),
        (
            COUPLED,
            "waves.peak_period_s=0.2;waves.significant_height_m=0.001",
            "waves.peak_period_s",
            "highest represented",
        ),
        (PLATFORM, "waves.record_length_s=2", "waves.record_length_s", "resolves no frequency"),
        (PLATFORM, "waves.significant_height_m=30", "waves", "breaking limit"),
        (PLATFORM, "waves.seed=2147483648", "waves.seed", "<= 2147483647"),
        (ONSHORE, "planner.target_plus=[2.0,0.4]", "planner", "elevation theta"),
        (ONSHORE, "planner.target_minus=[0.6,-4]", "planner", "azimuth phi"),
        # runs that end before the statistics they report can start
        (ONSHORE, "simulation.duration_s=100", "simulation.duration_s", "transient"),
        (COUPLED, "simulation.duration_s=300", "simulation.duration_s", "transient"),
        (PLATFORM, "simulation.duration_s=200", "simulation.duration_s", "after the transient"),
        (
            COUPLED,
            "simulation.duration_s=0.01;simulation.transient_s=0",
            "simulation.duration_s",
            "one communication step",
        ),
    ],
)
def test_physically_impossible_inputs_are_refused(
    run_cli, tmp_path, scenario, override, path, words
):
    """Refused by ``validate`` and by ``run`` alike (the same check), before anything
    is written."""
    sets = [a for o in override.split(";") for a in ("--set", o)]
    code, _, err = run_cli("validate", scenario, *sets)
    assert code == 2
    assert f": {path}" in err and words in err
    code, _, err_run = run_cli("run", scenario, "--out", tmp_path / "o", *sets)
    assert code == 2 and err_run == err
    assert not (tmp_path / "o").exists()


def test_relative_database_is_relative_to_the_scenario(run_cli, tmp_path):
    data = yaml.safe_load(PLATFORM.read_text())
    data["platform"] = {"database": "db.nc"}
    path = tmp_path / "sc.yaml"
    path.write_text(yaml.safe_dump(data))
    code, _, err = run_cli("validate", path)
    assert code == 2 and f"{tmp_path / 'db.nc'}" in err and "platform.database" in err


# ---------------------------------------------------------------- (g) FMU states
def _support():
    import importlib.util

    spec = importlib.util.spec_from_file_location("rel_fmi_support", ROOT / "fmus/fmi_support.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["rel_fmi_support"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_fmu_state_is_data_with_version_and_size_checks(tmp_path):
    import pickle

    support = _support()
    state = {
        "real": [1.0, float("nan")],
        "other": {"7": "baseline"},
        "unit": {"x": np.arange(5.0), "mblock": (3, 4, np.eye(2)), "flag": True},
        "failed": None,
    }
    data = support.state_to_bytes(state)
    back = support.state_from_bytes(data)
    assert np.array_equal(back["unit"]["x"], state["unit"]["x"])
    assert back["unit"]["mblock"][0] == 3 and np.array_equal(back["unit"]["mblock"][2], np.eye(2))
    assert np.isnan(back["real"][1]) and back["other"] == {"7": "baseline"}
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    for bad in (pickle.dumps(Evil()), data[:-1], data + b"x", b"AWEFMUST" + data[8:12] * 3):
        with pytest.raises(ValueError):
            support.state_from_bytes(bad)
    wrong_version = data[:8] + (99).to_bytes(4, "little") + data[12:]
    with pytest.raises(ValueError, match="version"):
        support.state_from_bytes(wrong_version)
    assert not marker.exists()


# ---------------------------------------------------------------- (6) sweep cache
SWEEP = "base: base.yaml\ngrid:\n  kite.tether_length_m: [600, 900]\n"


def _sweep(tmp_path: Path) -> Path:
    (tmp_path / "base.yaml").write_text(
        "kind: onshore\nsimulation: {figure_eights: 3, transient_s: 150}\n"
    )
    path = tmp_path / "sweep.yaml"
    path.write_text(SWEEP)
    return path


def test_sweep_cache_is_validated(run_cli, tmp_path):
    sweep, out = _sweep(tmp_path), tmp_path / "out"
    code, _, _ = run_cli("sweep", sweep, "--out", out, "--workers", "1", "--no-progress")
    assert code == 0
    good = {
        s["scenario"]["kite"]["tether_length_m"]: s
        for s in (json.loads(p.read_text()) for p in out.glob("cases/*/summary.json"))
    }
    dirs = sorted(out.glob("cases/*"))
    a, b = (json.loads((d / "summary.json").read_text()) for d in dirs)
    (dirs[0] / "summary.json").write_text(json.dumps(b))  # swapped
    (dirs[1] / "summary.json").write_text('{"status": "ok"}')  # gutted
    code, _, _ = run_cli("sweep", sweep, "--out", out, "--workers", "1", "--no-progress")
    assert code == 0
    rows = list(__import__("csv").DictReader((out / "table.csv").open(encoding="utf-8")))
    for row in rows:
        length = float(row["kite.tether_length_m"])
        assert float(row["f_traj_hz"]) == pytest.approx(good[length]["f_traj_hz"])
    assert {a["case_key"], b["case_key"]} == {d.name for d in dirs}


def test_a_huge_sweep_is_refused_before_its_grid_is_expanded(run_cli, tmp_path):
    """10^9 cases are counted from the grid's axes and refused in one line (the grid
    is never expanded: the answer comes at once); a lowered max_cases and the total
    simulated time of the cases are checked the same way; nothing is written."""
    (tmp_path / "base.yaml").write_text("kind: onshore\n")
    sweep = tmp_path / "sweep.yaml"
    axes = ["kite.tether_length_m", "kite.mass_kg", "kite.area_m2"]
    values = ", ".join(str(600 + i) for i in range(1000))
    sweep.write_text("base: base.yaml\ngrid:\n" + "".join(f"  {k}: [{values}]\n" for k in axes))
    out = tmp_path / "out"
    t0 = time.monotonic()
    code, _, err = run_cli("sweep", sweep, "--out", out, "--no-progress")
    assert time.monotonic() - t0 < 10.0
    _one_line(code, err)
    assert "1,000,000,000 cases" in err and "max_cases = 10,000" in err and "grid" in err
    assert not out.exists()
    sweep.write_text(
        "base: base.yaml\nmax_cases: 2\ngrid:\n  kite.tether_length_m: [600, 700, 800]\n"
    )
    code, _, err = run_cli("sweep", sweep, "--out", out, "--no-progress")
    _one_line(code, err)
    assert "3 cases" in err and "max_cases = 2" in err
    sweep.write_text(
        "base: base.yaml\nmax_simulated_s: 1500\nset: {simulation.duration_s: 1000}\n"
        "grid:\n  kite.tether_length_m: [600, 700]\n"
    )
    code, _, err = run_cli("sweep", sweep, "--out", out, "--no-progress")
    _one_line(code, err)
    assert "max_simulated_s" in err and "2,000 s" in err
    sweep.write_text("base: base.yaml\nmax_cases: many\n")
    code, _, err = run_cli("sweep", sweep, "--out", out, "--no-progress")
    _one_line(code, err)
    assert "max_cases" in err and not out.exists()


def test_sweep_scheduler_address_is_checked(run_cli, tmp_path):
    """A malformed --scheduler is one line before anything is written; an address where
    no scheduler listens (loopback) is one line after a short wait."""
    pytest.importorskip("distributed")
    import socket

    sweep, out = _sweep(tmp_path), tmp_path / "out"
    for bad in ("not an address", "tcp://127.0.0.1:99999", "ftp://127.0.0.1:80"):
        code, _, err = run_cli("sweep", sweep, "--out", out, "--scheduler", bad, "--no-progress")
        _one_line(code, err)
        assert "--scheduler" in err and "tcp://" in err
        assert not out.exists()
    with socket.socket() as s:  # a free port on the loopback, closed again
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    code, _, err = run_cli(
        "sweep", sweep, "--out", out, "--scheduler", f"tcp://127.0.0.1:{port}", "--no-progress"
    )
    assert time.monotonic() - t0 < 30.0
    _one_line(code, err)
    assert "no Dask scheduler answered" in err


def test_a_case_folder_in_the_way_is_one_line_and_kept(run_cli, tmp_path):
    """Cached case folders replaced by a file and by a folder of someone else's files:
    one line each, both left as they are, nothing run; a case folder of this project's
    with a damaged summary.json is run again (the other case comes from the cache)."""
    sweep, out = _sweep(tmp_path), tmp_path / "out"
    args = ("sweep", sweep, "--out", out, "--workers", "1", "--no-progress")
    code, _, err = run_cli(*args)
    assert code == 0, err
    first, second = sorted(out.glob("cases/*"))
    good = {d.name: json.loads((d / "summary.json").read_text()) for d in (first, second)}
    first.rename(tmp_path / "first")
    second.rename(tmp_path / "second")
    first.write_text("my notes")
    second.mkdir()
    (second / "notes.txt").write_text("user data")
    code, _, err = run_cli(*args)
    assert code == 2 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith("error: ") for line in lines), err
    assert f"{first}: is a file" in lines[0] or f"{first}: is a file" in lines[1]
    assert f"{second}: is not a case folder" in err
    assert first.read_text() == "my notes"
    assert [p.name for p in second.iterdir()] == ["notes.txt"]
    first.unlink()
    shutil.rmtree(second)
    (tmp_path / "first").rename(first)
    (tmp_path / "second").rename(second)
    (second / "summary.json").write_text('{"status": "ok", ')  # damaged
    code, _, err = run_cli(*args)
    assert code == 0 and "Traceback" not in err, err
    assert json.loads((first / "summary.json").read_text()) == good[first.name]  # cached
    again = json.loads((second / "summary.json").read_text())
    assert again["status"] == "ok" and again["wall_time_s"] != good[second.name]["wall_time_s"]
    assert again["f_traj_hz"] == pytest.approx(good[second.name]["f_traj_hz"])


# ---------------------------------------------------------------- (d) signals
def _wait_for(path: Path, timeout: float = 120.0) -> None:
    t_end = time.monotonic() + timeout
    while not path.exists():
        assert time.monotonic() < t_end, f"{path} did not appear"
        time.sleep(0.2)


def _wait_for_blocks(out: Path, fmt: str, n: int, timeout: float = 180.0) -> None:
    """Until the streamed time series holds ``n`` blocks of 1000 rows (Parquet part files,
    or the hidden CSV growing beyond n - 1 blocks of lines)."""
    t_end = time.monotonic() + timeout
    while True:
        if fmt == "parquet":
            done = len(list((out / "timeseries.parquet").glob("[!.]*.parquet"))) >= n
        else:
            parts = list(out.glob(".timeseries*"))
            done = bool(parts) and parts[0].read_bytes().count(b"\n") > 1000 * (n - 1) + 1
        if done:
            return
        assert time.monotonic() < t_end, f"{n} blocks did not appear in {out}"
        time.sleep(0.2)


@pytest.mark.parametrize(
    ("sig", "fmt"), [(signal.SIGINT, "parquet"), (signal.SIGTERM, "csv")], ids=["INT", "TERM"]
)
def test_signal_ends_a_run_with_partial_results(tmp_path, sig, fmt):
    """The streamed time series up to the signal, then the summary, both complete."""
    out = tmp_path / "out"
    proc = _cli(
        "run",
        PLATFORM,
        "--out",
        out,
        "--no-progress",
        "--set",
        "simulation.duration_s=100000",
        "--set",
        "simulation.max_memory_mb=100000",
        "--set",
        "output.plots=false",
        "--set",
        f"output.timeseries={fmt}",
        "--set",
        "output.block_rows=1000",
    )
    _wait_for(out / ".awe-cosim")
    _wait_for_blocks(out, fmt, 2)  # (the set-up's length depends on the machine)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    assert f"interrupted by {signal.Signals(sig).name}" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["sim_time_s"] > 0
    run = load_run(out)
    assert run.path.name == f"timeseries.{fmt}"
    t = run.data["t_s"].to_numpy()
    assert len(t) > 1000  # more than one block
    assert t[-1] == pytest.approx(summary["sim_time_s"], abs=1.0)
    assert np.all(np.isfinite(run.data["surge_m"].to_numpy()))
    assert not list(out.rglob("*.partial*")) and not list(out.rglob(".*.tmp"))


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.split(")")[-1].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_sweep_workers_die_with_the_sweep(tmp_path, sig):
    (tmp_path / "base.yaml").write_text(
        "kind: platform\nsimulation: {duration_s: 200000, max_memory_mb: 100000}\n"
        "output: {plots: false}\n"
    )
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("base: base.yaml\ngrid:\n  waves.seed: [1, 2, 3]\n")
    out = tmp_path / "out"
    proc = _cli("sweep", sweep, "--out", out, "--workers", "2", "--no-progress")
    t_end = time.monotonic() + 120
    while len(_children(proc.pid)) < 2:
        assert time.monotonic() < t_end and proc.poll() is None
        time.sleep(0.2)
    time.sleep(6.0)
    everyone = _children(proc.pid)
    proc.send_signal(sig)
    proc.communicate(timeout=120)
    t_end = time.monotonic() + 60
    while any(_alive(p) for p in everyone):
        assert time.monotonic() < t_end, "sweep workers outlived the sweep"
        time.sleep(0.5)
    if sig == signal.SIGTERM:
        assert proc.returncode == 128 + sig
        statuses = [json.loads(p.read_text())["status"] for p in out.glob("cases/*/summary.json")]
        assert statuses and set(statuses) == {"interrupted"}


@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_of_a_sweep_ends_its_cases_and_writes_the_tables(tmp_path, workers):
    """SIGINT to the whole process group (Ctrl-C: the workers get it too, then the
    sweep's forwarded stop): each running case ends as an interrupted run with its
    summary, the others are reported not started, the tables are written, exit 130."""
    (tmp_path / "base.yaml").write_text(
        "kind: onshore\nsimulation: {duration_s: 200000, max_memory_mb: 100000}\n"
        "output: {plots: false}\n"
    )
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("base: base.yaml\ngrid:\n  kite.tether_length_m: [600, 700, 800]\n")
    out = tmp_path / "out"
    proc = _cli("sweep", sweep, "--out", out, "--workers", workers, "--no-progress", group=True)
    t_end = time.monotonic() + 120
    while len(list(out.glob("cases/*/.started"))) < workers:
        assert time.monotonic() < t_end and proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert f"{workers} stopped, {3 - workers} not started" in err
    summaries = [json.loads(p.read_text()) for p in out.glob("cases/*/summary.json")]
    assert len(summaries) == workers
    for summary in summaries:
        assert summary["status"] == "interrupted" and summary["signal"] == "SIGINT"
        assert 0 < summary["sim_time_s"] < 200000
    rows = list(__import__("csv").DictReader((out / "table.csv").open(encoding="utf-8")))
    assert [r["status"] for r in rows] == ["interrupted"] * 3
    assert not list(out.rglob(".started")) and not list(out.rglob("*.partial*"))


@pytest.fixture
def stop_state(monkeypatch):
    """The stop request of this process, cleared again after the test."""
    from orchestrator.runs import interrupt

    monkeypatch.setitem(interrupt._state, "signum", None)
    return interrupt


def test_sigterm_of_reproduce_writes_its_report_and_exits_143(
    run_cli, tmp_path, monkeypatch, stop_state
):
    """SIGTERM while the study's first case runs: that case is an interrupted run with
    its summary, the others not started, the report lists them; exit 143 (not 3)."""
    from orchestrator.runs import registry
    from orchestrator.studies import reproduce

    # (the platform's frequency analysis of the report takes long and is not under test)
    monkeypatch.setattr(reproduce, "_resonances", lambda out: {"surge_hz": 0.01})
    real = registry.run_scenario

    def run_scenario(*args, **kwargs):
        # the signal as the first case's run starts (a watcher of its folder could come
        # after a short case has already completed)
        os.kill(os.getpid(), signal.SIGTERM)
        return real(*args, **kwargs)

    monkeypatch.setattr(registry, "run_scenario", run_scenario)
    out = tmp_path / "study"
    code, _, err = run_cli("reproduce", "--quick", "--out", out, "--workers", "1", "--no-progress")
    assert code == 143, err
    assert "Traceback" not in err and "1 stopped, 19 not started" in err
    (summary,) = [json.loads(p.read_text()) for p in out.glob("cases/*/summary.json")]
    assert summary["status"] == "interrupted" and summary["signal"] == "SIGTERM"
    report = (out / "report.md").read_text()
    assert report.count("not run: the sweep was interrupted") == 19
    assert "interrupted by SIGTERM" in report


def test_interrupted_kite_table_keeps_its_rows_and_resumes(
    run_cli, tmp_path, monkeypatch, stop_state
):
    """SIGINT during the second length: the first row is kept, the second is
    interrupted, the third not run, the table written, exit 130; the same command
    again computes only the missing lengths."""
    from orchestrator.studies import calibration

    real, calls = calibration.onshore_metrics, []

    def metrics(scenario, stop_at=(2,)):
        calls.append(scenario.kite.tether_length_m)
        if len(calls) in stop_at:
            os.kill(os.getpid(), signal.SIGINT)  # arrives as the run starts
        return real(scenario)

    monkeypatch.setattr(calibration, "onshore_metrics", metrics)
    out = tmp_path / "table"
    command = ("kite-table", "--out", out, "--lengths", "600,900,1200", "--no-progress", *QUICK)
    code, _, err = run_cli(*command)
    assert code == 130 and "Traceback" not in err, err
    rows = list(__import__("csv").DictReader((out / "table.csv").open(encoding="utf-8")))
    assert [r["status"] for r in rows] == ["ok", "interrupted", "interrupted"]
    assert float(rows[0]["tether_force_mean_kN"]) > 0 and rows[2]["error"] == "not run"
    first = json.loads((out / "table.json").read_text())["rows"][0]
    calls.clear()
    monkeypatch.setattr(calibration, "onshore_metrics", lambda sc: metrics(sc, stop_at=()))
    code, _, err = run_cli(*command)
    assert code == 0, err
    assert calls == [900.0, 1200.0]  # 600 m resumed from the table, not run again
    table = json.loads((out / "table.json").read_text())
    assert table["rows"][0] == first and not table["interrupted"]
    assert [r["status"] for r in table["rows"]] == ["ok"] * 3


def test_interrupted_calibration_writes_its_record(run_cli, tmp_path, monkeypatch, stop_state):
    """SIGINT during the first evaluation: calibration.json says interrupted (no
    evaluation counted), exit 130, no traceback."""
    from orchestrator.studies import calibration

    real, calls = calibration.onshore_metrics, []

    def metrics(scenario):
        calls.append(scenario)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)
        return real(scenario)

    monkeypatch.setattr(calibration, "onshore_metrics", metrics)
    out = tmp_path / "cal"
    code, _, err = run_cli(
        "calibrate-kite", "--out", out, "--workers", "1", "--max-evaluations", "2", "--no-progress"
    )
    assert code == 130 and "Traceback" not in err, err
    record = json.loads((out / "calibration.json").read_text())
    assert record["interrupted"] and record["signal"] == "SIGINT"
    assert record["evaluations"] == 0


def test_interrupted_convergence_study_reports_its_runs(run_cli, tmp_path, monkeypatch, stop_state):
    """SIGINT as the second run starts: the reference is kept, the second run is
    interrupted, the third not run; convergence.json and .md say so, exit 130; the same
    command again is accepted without --force and makes the whole study."""
    from orchestrator.runs import coupled

    real, calls = coupled.simulate_coupled, []

    def simulate(scenario, *args, **kwargs):
        calls.append(scenario.coupling.scheme)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)  # the run stops at its first check
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(coupled, "simulate_coupled", simulate)
    out = tmp_path / "conv"
    command = (
        "convergence", COUPLED, "--out", out, "--steps", "0.08,0.04", "--schemes",
        "jacobi_zoh", "--duration", "30", "--workers", "1",
    )  # fmt: skip
    code, _, err = run_cli(*command)
    assert code == 130 and "Traceback" not in err, err
    result = json.loads((out / "convergence.json").read_text())
    assert result["interrupted"]
    assert [r["status"] for r in result["runs"]] == ["ok", "interrupted", "not run"]
    assert "interrupted by SIGINT" in (out / "convergence.md").read_text()
    assert calls == ["monolithic", "jacobi"]
    code, _, err = run_cli(*command)
    assert code == 0, err
    result = json.loads((out / "convergence.json").read_text())
    assert "interrupted" not in result and all(result["schemes"]["jacobi_zoh"]["ok"])


# ---------------------------------------------------------------- fault injection (C FMU)
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not available")


@pytest.fixture(scope="module")
def spar_fmu(tmp_path_factory) -> Path:
    sys.path.insert(0, str(ROOT / "tests" / "thirdparty"))
    from build import build_fmu

    return build_fmu(tmp_path_factory.mktemp("spar3dof_faults"))


def _thirdparty(tmp_path: Path, fmu: Path, **parameters: float) -> Path:
    data = yaml.safe_load((ROOT / "scenarios/examples/thirdparty_platform.yaml").read_text())
    shutil.copy(fmu, tmp_path / "Spar3DOF.fmu")
    data["output"]["plots"] = False
    data["units"]["platform"]["parameters"].update(parameters)
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@needs_gcc
@pytest.mark.fmu
def test_fmu_failure_is_named_by_the_unit(run_cli, tmp_path, spar_fmu):
    path = _thirdparty(tmp_path, spar_fmu, fail_at_time=20.0)
    code, _, err = run_cli("run", path, "--out", tmp_path / "o", "--no-progress")
    assert code == 3  # a run that failed
    assert "the unit logged: fmi2DoStep: failing on purpose at t = 20 s" in err


@needs_gcc
@pytest.mark.fmu
def test_fmu_nan_outputs_fail_the_run(run_cli, tmp_path, spar_fmu):
    path = _thirdparty(tmp_path, spar_fmu, nan_at_time=30.0)
    out = tmp_path / "o"
    code, _, err = run_cli("run", path, "--out", out, "--no-progress")
    assert code == 3 and "finite" in err
    summary = json.loads((out / "summary.json").read_text())  # strict JSON
    assert summary["status"] == "failed" and summary["sim_time_s"] == pytest.approx(30.05, abs=0.1)
    run = load_run(out)  # the samples before the first non-finite one, all finite
    assert np.all(np.isfinite(run.data.to_numpy()))
    assert summary["sim_time_s"] - 1.0 < run.data["t_s"].iloc[-1] <= summary["sim_time_s"]


@needs_gcc
@pytest.mark.fmu
def test_fmu_crash_leaves_no_partial_files(tmp_path, spar_fmu):
    path = _thirdparty(tmp_path, spar_fmu, crash_at_time=10.0)
    out = tmp_path / "o"
    proc = _cli("run", path, "--out", out, "--no-progress")
    proc.communicate(timeout=300)
    assert proc.returncode == -signal.SIGABRT
    assert (out / ".awe-cosim").exists()
    assert not list(out.glob("*.partial*"))


@needs_gcc
@pytest.mark.fmu
def test_sigint_of_an_fmu_run_is_an_interruption(tmp_path, spar_fmu):
    path = _thirdparty(tmp_path, spar_fmu)
    out = tmp_path / "o"
    proc = _cli(
        "run",
        path,
        "--out",
        out,
        "--no-progress",
        "--set",
        "simulation.duration_s=200000",
        "--set",
        "simulation.max_memory_mb=100000",
    )
    _wait_for(out / ".awe-cosim")
    time.sleep(5.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted by SIGINT" in err and "fmi2Fatal" not in err
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"


@needs_gcc
@pytest.mark.fmu
def test_a_crashing_case_fails_alone_in_a_parallel_sweep(tmp_path, spar_fmu):
    """One case's FMU aborts its worker process: that case is failed (its process died),
    the cases running beside it and those not started yet complete normally."""
    path = _thirdparty(tmp_path, spar_fmu)
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(
        f"base: {path.name}\n"
        "set: {simulation.duration_s: 420, simulation.figure_eights: 2}\n"
        "grid:\n  units.platform.parameters.crash_at_time: [-1.0, 5.0, -2.0, -3.0]\n"
    )
    out = tmp_path / "out"
    proc = _cli("sweep", sweep, "--out", out, "--workers", "2", "--no-progress")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 3, err  # a case failed (exit code 3: a run that failed)
    assert "Traceback" not in err
    by_crash = {}
    for p in out.glob("cases/*/summary.json"):
        summary = json.loads(p.read_text())
        by_crash[summary["overrides"]["units.platform.parameters.crash_at_time"]] = summary
        assert not (p.parent / ".started").exists()
    assert sorted(by_crash) == [-3.0, -2.0, -1.0, 5.0]
    assert by_crash[5.0]["status"] == "failed"
    # (how it died, "killed by SIGABRT", is added when the pool still knows the process)
    assert "worker process died" in by_crash[5.0]["error"]
    for crash in (-3.0, -2.0, -1.0):
        assert by_crash[crash]["status"] == "ok", by_crash[crash].get("error")


# ---------------------------------------------------------------- item: overload stop
OVERLOAD = ["--set", "kite.tether_breaking_load_n=240000", "--set", "output.plots=false"]


def test_onshore_overload_stop_ends_the_run_at_the_overload(run_cli, tmp_path):
    """``overload_action: stop`` ends the run at the first sample above the breaking load
    (found in the same run with ``warn``), not at the end of the unit's internal batch,
    and names the force of that sample."""
    runs = {}
    for action in ("warn", "stop"):
        out = tmp_path / action
        sets = [*OVERLOAD, "--set", f"kite.overload_action={action}"]
        code, _, err = run_cli("run", ONSHORE, "--out", out, "--no-progress", *QUICK, *sets)
        assert code == (0 if action == "warn" else 3), err  # 3: a run that failed
        runs[action] = (load_run(out), err)
    warn, (stop, err) = runs["warn"][0], runs["stop"]
    force = warn.data["tether_force_N"].to_numpy()
    assert force.max() > 240e3
    first = int(np.argmax(force > 240e3))
    t_over = float(warn.data["t_s"].iloc[first])
    assert stop.summary["status"] == "failed"
    assert stop.summary["sim_time_s"] == pytest.approx(t_over, abs=1e-9)
    assert stop.data["t_s"].iloc[-1] == pytest.approx(t_over, abs=1e-9)
    assert f"tether force {force[first] / 1e3:.1f} kN exceeded the breaking load 240.0 kN" in err


@pytest.mark.fmu
@pytest.mark.parametrize("backend", ["inprocess", "fmu"])
def test_coupled_overload_stop_ends_within_one_communication_step(backend):
    """In process and through the FMUs the stop comes within one communication step of
    the first sample above the breaking load of the same run with ``warn``."""
    from orchestrator.errors import RunError
    from orchestrator.runs.coupled import simulate_coupled
    from orchestrator.scenario.model import load_scenario

    common = [
        "simulation.duration_s=120",
        "kite.tether_breaking_load_n=240000",
        "output.interval_s=0.05",
        "coupling.step_s=0.05",
    ]
    path = ROOT / "scenarios" / "wave_a_L900.yaml"
    ref = simulate_coupled(
        load_scenario(path, [*common, "coupling.backend=inprocess", "kite.overload_action=warn"])
    )
    force = ref["data"][:, ref["columns"].index("tether_force_N")]
    assert force.max() > 240e3
    t_over = float(ref["data"][int(np.argmax(force > 240e3)), 0])
    stop = load_scenario(
        path, [*common, f"coupling.backend={backend}", "kite.overload_action=stop"]
    )
    with pytest.raises(RunError, match="breaking load") as info:
        simulate_coupled(stop)
    assert abs(info.value.time_s - t_over) <= 0.05 + 1e-9, (info.value.time_s, t_over)


# ---------------------------------------------------------------- item: concurrency
_BUILD = (
    "import logging, sys\n"
    "logging.basicConfig(level=logging.INFO, format='%(message)s')\n"
    "from orchestrator.interop import fmu_build as b\n"
    "if sys.argv[2] == 'ensure':\n"
    "    b.ensure_fmus(sys.argv[1], names=['SparPlatform'], prepare=False)\n"
    "else:\n"
    "    b.build_fmu('SparPlatform', sys.argv[1])\n"
)


@pytest.mark.fmu
def test_two_processes_with_an_empty_fmu_cache_build_once(tmp_path):
    """Two processes wanting the same FMU from an empty cache: one builds, the other
    waits for it; two builds forced at once (no lock) each copy under a name of their
    own, so the FMU is whole either way and no partial file is left."""
    from orchestrator.interop.fmu_build import FMU_SPECS, fmu_status

    for mode in ("ensure", "build"):
        cache = tmp_path / mode
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", _BUILD, str(cache), mode],
                env=_env(),
                stderr=subprocess.PIPE,
                text=True,
            )
            for _ in range(2)
        ]
        logs = [p.communicate(timeout=600)[1] for p in procs]
        assert [p.returncode for p in procs] == [0, 0], logs
        builds = sum(log.count("building SparPlatform") for log in logs)
        if mode == "ensure":
            assert builds == 1, logs
        assert fmu_status(FMU_SPECS["SparPlatform"], cache / "SparPlatform.fmu") == "fresh"
        assert not [p.name for p in cache.iterdir() if "partial" in p.name]


def test_two_runs_into_one_directory_never_replace_each_other_silently(tmp_path):
    """Two runs started together into one --out: one runs, the other is refused (the
    lock or the directory it finds not empty); the result left is the one that ran."""
    out = tmp_path / "out"
    lengths = (800.0, 900.0)
    procs = [
        _cli("run", ONSHORE, "--out", out, "--no-progress", *QUICK, "--set",
             f"kite.tether_length_m={length}", "--set", "output.plots=false")
        for length in lengths
    ]  # fmt: skip
    results = [(p.wait(timeout=300), p.communicate()[1]) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    refused = next(err for code, err in results if code == 2)
    assert "another awe-cosim process" in refused or "not empty" in refused, refused
    assert "Traceback" not in refused
    winner = lengths[[code for code, _ in results].index(0)]
    run = load_run(out)
    assert run.summary["status"] == "ok"
    assert run.summary["tether_length_m"] == winner


# ---------------------------------------------------------------- item: FMU copies
def _leftover_fmu_copies(tmp: Path) -> list[Path]:
    return [p.parent for p in tmp.rglob("modelDescription.xml")]


@needs_gcc
@pytest.mark.fmu
@pytest.mark.parametrize("case", ["ok", "unit fails", "validate", "builtin FMUs"])
def test_fmu_loads_leave_no_extracted_copy(tmp_path, spar_fmu, case):
    """Every FMU a command loads is extracted into the temporary directory and removed
    again: after a run, after a unit's failure, after ``validate`` (which loads the FMUs
    to check their interfaces), through the builtin FMUs too."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    if case == "builtin FMUs":
        args = ["run", ROOT / "scenarios" / "wave_a_L900.yaml", "--set",
                "coupling.backend=fmu", "--set", "simulation.duration_s=200", "--set",
                "simulation.transient_s=20", "--set", "simulation.figure_eights=1"]  # fmt: skip
    else:
        fail = {"unit fails": 20.0}.get(case, -1.0)
        path = _thirdparty(tmp_path, spar_fmu, fail_at_time=fail)
        args = ["validate", path] if case == "validate" else ["run", path]
    if args[0] == "run":
        args += ["--out", tmp_path / "o", "--no-progress", "--set", "output.plots=false"]
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli.main", *map(str, args)],
        env=dict(_env(), TMPDIR=str(tmp)),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == (3 if case == "unit fails" else 0), proc.stderr
    assert _leftover_fmu_copies(tmp) == []


# ---------------------------------------------------------------- export --force
@pytest.mark.fmu
def test_export_force_never_writes_into_a_directory_or_through_a_link(run_cli, tmp_path):
    """``export --out X.ssp --force``: a directory of that name is a one-line error and
    kept; a symbolic link of that name is replaced by the package, the file it pointed
    to is untouched."""
    folder = tmp_path / "results.ssp"
    folder.mkdir()
    (folder / "thesis.tex").write_text("years of work")
    code, _, err = run_cli("export", COUPLED, "--out", folder, "--force")
    assert code == 2 and "is a directory" in err and "Traceback" not in err
    assert (folder / "thesis.tex").read_text() == "years of work"
    precious = tmp_path / "precious.txt"
    precious.write_text("user data")
    link = tmp_path / "link.ssp"
    link.symlink_to(precious)
    code, _, err = run_cli("export", COUPLED, "--out", link, "--force")
    assert code == 0, err
    assert precious.read_text() == "user data"
    assert not link.is_symlink()
    import zipfile

    with zipfile.ZipFile(link) as z:
        assert "SystemStructure.ssd" in z.namelist()
    assert not list(tmp_path.glob("*.partial*"))


# ---------------------------------------------------------------- (f) one clean line
def _one_line(code: int, err: str) -> None:
    assert code == 2, err
    assert "Traceback" not in err and err.count("error:") == 1, err


def test_sweep_with_a_corrupt_sweep_json_resumes_and_rewrites_it(run_cli, tmp_path):
    """``sweep.json`` is the sweep's record, not an input: a corrupt one is written anew
    (the directory's marker says it is a sweep) and the cached cases are used."""
    sweep, out = _sweep(tmp_path), tmp_path / "out"
    code, _, _ = run_cli("sweep", sweep, "--out", out, "--workers", "1", "--no-progress")
    assert code == 0
    (out / "sweep.json").write_text('{"kind": "sweep", ')
    code, _, err = run_cli("sweep", sweep, "--out", out, "--workers", "1", "--no-progress")
    assert code == 0 and "Traceback" not in err
    assert json.loads((out / "sweep.json").read_text())["kind"] == "sweep"


def test_out_a_link_to_a_foreign_directory_is_refused_and_kept(run_cli, tmp_path):
    user = tmp_path / "user"
    user.mkdir()
    (user / "notes.txt").write_text("user data")
    link = tmp_path / "link"
    link.symlink_to(user, target_is_directory=True)
    code, _, err = run_cli("run", ONSHORE, "--out", link, "--force", *QUICK)
    _one_line(code, err)
    assert (user / "notes.txt").read_text() == "user data" and link.is_symlink()


@pytest.mark.parametrize(
    ("override", "path"),
    [
        ("platform.database={bad}", "platform.database"),
        ("platform.database=missing.nc", "platform.database"),
        ("platform.mooring_damping=[1, 2]", "mooring_damping"),
    ],
)
def test_platform_inputs_are_named_by_their_yaml_path(run_cli, tmp_path, override, path):
    bad = tmp_path / "bad.nc"
    bad.write_text("not a NetCDF file")
    code, _, err = run_cli("validate", PLATFORM, "--set", override.format(bad=bad))
    _one_line(code, err)
    assert f"platform_wave_a.yaml: {path}" in err or f"platform: {path}" in err


@needs_gcc
@pytest.mark.fmu
def test_fmu_with_an_absolute_path_entry_is_one_line(run_cli, tmp_path, spar_fmu):
    import zipfile

    path = _thirdparty(tmp_path, spar_fmu)
    with zipfile.ZipFile(tmp_path / "Spar3DOF.fmu", "a") as z:
        z.writestr(zipfile.ZipInfo("/tmp/awe_cosim_evil.txt"), "written outside")
    code, _, err = run_cli("run", path, "--out", tmp_path / "o", "--no-progress")
    _one_line(code, err)
    assert "Spar3DOF.fmu" in err
    assert not Path("/tmp/awe_cosim_evil.txt").exists()
