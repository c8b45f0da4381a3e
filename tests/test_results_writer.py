"""The results writer (orchestrator.analysis.results) and validate = run's checks.

Every kind of run writes its time series (``timeseries.parquet`` by default) with
``columns.json`` (each column's unit and meaning) and one ``summary.json`` (strict JSON,
status ok or failed); the same quantity has the same column name in every kind of run;
``awe-cosim validate`` refuses exactly what ``awe-cosim run`` refuses, naming the YAML
path, with exit code 2.
"""

from __future__ import annotations

import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from orchestrator.analysis.results import (
    SUMMARY_FILE,
    column_unit,
    failed_summary,
    read_timeseries,
    timeseries_file,
    write_summary,
    write_timeseries,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"

#: Short runs of each kind (no plots).
SHORT_RUNS = {
    "onshore": (
        SCENARIOS / "onshore_L900.yaml",
        ["simulation.figure_eights=3", "simulation.transient_s=150"],
    ),
    "platform": (
        SCENARIOS / "platform_wave_a.yaml",
        ["simulation.duration_s=120", "simulation.transient_s=20"],
    ),
    "coupled": (
        SCENARIOS / "wave_a_L900.yaml",
        [
            "coupling.backend=inprocess",
            "simulation.duration_s=500",
            "simulation.transient_s=200",
            "simulation.figure_eights=4",
        ],
    ),
}


def _strict_json(path: Path) -> dict:
    def refuse(name: str):
        raise ValueError(f"{path.name}: non-standard JSON constant {name}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


@cache
def _short_run(kind: str, tmp_root: str) -> Path:
    from orchestrator.cli.main import main

    scenario, overrides = SHORT_RUNS[kind]
    out = Path(tmp_root) / kind
    sets = [a for o in [*overrides, "output.plots=false"] for a in ("--set", o)]
    code = main(["run", str(scenario), "--out", str(out), "--no-progress", *sets])
    assert code == 0
    return out


def _header(out: Path) -> list[str]:
    """The column names of a run's time-series file, in file order."""
    return list(read_timeseries(timeseries_file(out)))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = str(tmp_path_factory.mktemp("runs"))
    return lambda kind: _short_run(kind, root)


@pytest.mark.parametrize("kind", ["onshore", "platform", "coupled"])
def test_columns_json_describes_exactly_the_file_columns(runs, kind):
    import pyarrow.parquet as pq

    out = runs(kind)
    header = _header(out)
    columns = _strict_json(out / "columns.json")
    assert list(columns) == header
    # the Parquet fields carry the same units and meanings
    schema = pq.read_schema(next((out / "timeseries.parquet").glob("part-*.parquet")))
    for field in schema:
        meta = {k.decode(): v.decode() for k, v in field.metadata.items()}
        assert meta == columns[field.name], field.name
    for name, entry in columns.items():
        assert set(entry) == {"unit", "description"}
        assert entry["description"], name
        # the unit suffix of the name and the declared unit agree
        assert entry["unit"] == column_unit(name), name
    assert columns["t_s"]["unit"] == "s"
    ts = read_timeseries(timeseries_file(out))
    assert np.all(np.diff(ts["t_s"]) > 0)


@pytest.mark.parametrize("kind", ["onshore", "platform", "coupled"])
def test_summary_is_strict_json_with_status_ok(runs, kind):
    summary = _strict_json(runs(kind) / SUMMARY_FILE)
    assert summary["status"] == "ok"
    assert summary["kind"] == kind
    assert summary["scenario"]["kind"] == kind
    ts = read_timeseries(timeseries_file(runs(kind)))
    assert summary["sim_time_s"] == pytest.approx(ts["t_s"][-1])


def test_same_quantity_same_column_name_in_platform_and_coupled_runs(runs):
    from orchestrator.runs.coupled import PLATFORM_COLUMNS
    from orchestrator.runs.platform import COLUMNS

    platform = _header(runs("platform"))
    coupled = _header(runs("coupled"))
    assert platform == list(COLUMNS)
    assert set(platform) <= set(coupled)
    for name in ("t_s", "surge_m", "yaw_rad", "exit_point_x_m", "exit_point_vz_m_s"):
        assert name in platform
    assert {"wave_elevation_m", "tether_force_x_N", "tether_force_z_N"} <= set(platform)
    # every platform-run column is a coupled run's platform column or a kite column
    from kite_unit.unit import OUTPUT_COLUMNS

    assert set(platform) <= set(PLATFORM_COLUMNS) | set(OUTPUT_COLUMNS)
    # the meaning is the same too
    p_docs = _strict_json(runs("platform") / "columns.json")
    c_docs = _strict_json(runs("coupled") / "columns.json")
    for name in platform:
        assert p_docs[name] == c_docs[name], name


def test_failed_run_writes_a_failed_summary_and_keeps_the_time_series(run_cli, tmp_path):
    out = tmp_path / "crash"
    # far too little steering authority for a heavy, long tether: the kite comes down
    code, _, err = run_cli(
        "run",
        SCENARIOS / "onshore_L900.yaml",
        "--out",
        out,
        "--no-progress",
        "--set",
        "kite.tether_length_m=1300",
        "--set",
        "controller.steering_limit_m=0.2",
        "--set",
        "output.plots=false",
    )
    assert code == 3 and "crash" in err
    summary = _strict_json(out / SUMMARY_FILE)
    assert summary["status"] == "failed"
    assert "crash" in summary["error"]
    assert summary["sim_time_s"] > 0
    assert summary["scenario"]["kite"]["tether_length_m"] == 1300.0
    ts = read_timeseries(timeseries_file(out))
    assert len(ts["t_s"]) > 1 and ts["t_s"][-1] <= summary["sim_time_s"] + 1e-9
    columns = _strict_json(out / "columns.json")
    assert list(columns) == list(ts)


def test_sweep_case_summary_comes_from_the_same_writer(tmp_path):
    from orchestrator.studies.sweep import expand_cases, run_case

    base = {"kind": "platform", "simulation": {"duration_s": 30.0, "transient_s": 5.0}}
    (case,) = expand_cases(base, None, None, {}, "<test>")
    summary = run_case(
        {
            "dir": str(tmp_path / "c"),
            "scenario": case.scenario.to_dict(),
            "key": case.key,
            "overrides": {},
        }
    )
    on_disk = _strict_json(tmp_path / "c" / SUMMARY_FILE)
    assert on_disk["status"] == summary["status"] == "ok"
    assert on_disk["case_key"] == case.key and on_disk["overrides"] == {}


def test_write_summary_is_strict_json_and_checks_the_status(tmp_path):
    write_summary(
        tmp_path, {"status": "ok", "x": math.nan, "y": [math.inf, 1.0], "z": np.float64(2)}
    )
    data = _strict_json(tmp_path / SUMMARY_FILE)
    assert data == {"status": "ok", "x": None, "y": [None, 1.0], "z": 2.0}
    write_summary(tmp_path, failed_summary("boom", sim_time_s=1.5, scenario={"kind": "onshore"}))
    data = _strict_json(tmp_path / SUMMARY_FILE)
    assert data == {
        "status": "failed",
        "error": "boom",
        "sim_time_s": 1.5,
        "scenario": {"kind": "onshore"},
    }
    with pytest.raises(ValueError, match="status"):
        write_summary(tmp_path, {"status": "done"})
    with pytest.raises(ValueError, match="error"):
        write_summary(tmp_path, {"status": "failed"})


def test_write_timeseries_units_and_formats(tmp_path):
    data = np.array([[0.0, 1.0, 2.0, 3.0], [0.1, 1.5, 2.5, 3.5]])
    cols = ["t_s", "speed_m_s", "extra_kN", "count"]
    write_timeseries(tmp_path, data, cols, {"t_s": "time"}, units={"count": "1/s"}, fmt="csv")
    columns = _strict_json(tmp_path / "columns.json")
    assert [c["unit"] for c in columns.values()] == ["s", "m/s", "kN", "1/s"]
    assert columns["t_s"]["description"] == "time"
    assert read_timeseries(tmp_path / "timeseries.csv")["speed_m_s"].tolist() == [1.0, 1.5]
    write_timeseries(tmp_path, data, cols, {}, fmt="npz")
    np.testing.assert_allclose(read_timeseries(tmp_path / "timeseries.npz")["count"], [3, 3.5])
    with pytest.raises(ValueError, match="duplicate"):
        write_timeseries(tmp_path, data, ["t_s", "t_s", "a", "b"], {})


# ------------------------------------------------------------- validate = run's checks
BAD_INPUTS = [
    # platform: the output interval must be a multiple of the platform's internal step
    ("platform_wave_a.yaml", ["output.interval_s=0.07"], "output.interval_s"),
    ("platform_wave_a.yaml", ["simulation.duration_s=null"], "simulation.duration_s"),
    ("platform_wave_a.yaml", ["simulation.duration_s=0.05"], "simulation.duration_s"),
    ("platform_wave_a.yaml", ["waves.record_length_s=0.1"], "waves.record_length_s"),
    ("platform_wave_a.yaml", ["platform.database=no_such.nc"], "platform.database"),
    # onshore: the metrics window follows the transient
    ("onshore_L900.yaml", ["simulation.duration_s=300"], "simulation.duration_s"),
    ("onshore_L900.yaml", ["simulation.max_duration_s=100"], "simulation.max_duration_s"),
    # coupled: units, FMU files, port maps, database, steps, run length
    (
        "wave_a_L900.yaml",
        ["coupling.backend=inprocess", "units.kite.fmu=other.fmu"],
        "coupling.backend",
    ),
    ("wave_a_L900.yaml", ["units.platform.fmu=no_such.fmu"], "units.platform.fmu"),
    (
        "wave_a_L900.yaml",
        ["coupling.backend=inprocess", "units.platform.fmu=no_such.fmu"],
        "units.platform.ports.tether_force.x",
    ),
    ("wave_a_L900.yaml", ["platform.database=no_such.nc"], "platform.database"),
    ("wave_a_L900.yaml", ["coupling.step_s=0.055"], "coupling.step_s"),
    ("wave_a_L900.yaml", ["simulation.duration_s=100"], "simulation.duration_s"),
]


@pytest.mark.parametrize(("scenario", "overrides", "path"), BAD_INPUTS)
def test_validate_refuses_what_run_refuses(run_cli, tmp_path, scenario, overrides, path):
    sets = [a for o in overrides for a in ("--set", o)]
    code, out, err = run_cli("validate", SCENARIOS / scenario, *sets)
    assert code == 2, out
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("error: ") for line in lines)
    assert any(path in line for line in lines), err
    run_dir = tmp_path / "run"
    code, _, run_err = run_cli(
        "run", SCENARIOS / scenario, "--out", run_dir, "--no-progress", *sets
    )
    assert code == 2
    assert run_err == err
    # refused before anything ran: no output directory, no summary
    assert not run_dir.exists()


def test_validate_accepts_a_good_platform_interval(run_cli):
    code, out, err = run_cli(
        "validate", SCENARIOS / "platform_wave_a.yaml", "--set", "output.interval_s=0.15"
    )
    assert code == 0, err
    assert "ok" in out
