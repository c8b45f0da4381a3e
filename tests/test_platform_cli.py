"""CLI of the platform unit: frf, fit-report, build-db, platform runs, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from orchestrator.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
WAVE_A = str(ROOT / "scenarios" / "platform_wave_a.yaml")
WAVE_B = str(ROOT / "scenarios" / "platform_wave_b.yaml")


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    return lines[0]


def test_frf_command_writes_json_and_plots(tmp_path, capsys):
    out = tmp_path / "frf"
    assert main(["frf", "--out", str(out)]) == 0
    data = json.loads((out / "frf.json").read_text())
    for key in (
        "surge_hz",
        "sway_hz",
        "heave_hz",
        "roll_hz",
        "pitch_hz",
        "natural_frequencies_hz",
        "undamped_natural_frequencies_hz",
        "damping_ratios",
    ):
        assert key in data
    assert abs(data["surge_hz"] / 0.0185 - 1) < 0.05
    for name in ("bode_surge.png", "bode_sway.png", "bode_heave.png", "bode.csv"):
        assert (out / name).stat().st_size > 1000
    assert "surge_hz" in capsys.readouterr().out


def test_fit_report_prints_table(capsys):
    assert main(["platform", "fit-report"]) == 0
    text = capsys.readouterr().out
    assert "| 33 | heave-heave |" in text
    assert "passive" in text and "ERA" in text


def test_frf_missing_database(tmp_path, capsys):
    assert main(["frf", "--db", str(tmp_path / "missing.nc"), "--out", str(tmp_path / "o")]) == 2
    assert "not found" in _one_line_error(capsys)


def test_frf_corrupt_database(tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    bad.write_text("garbage, not NetCDF\n")
    assert main(["platform", "fit-report", "--db", str(bad)]) == 2
    assert "NetCDF" in _one_line_error(capsys)


def test_build_db_refuses_to_overwrite(tmp_path, capsys):
    existing = tmp_path / "db.nc"
    existing.write_text("x")
    assert main(["platform", "build-db", "--out", str(existing)]) == 2
    assert "--force" in _one_line_error(capsys)


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ("waves.significant_height_m=0", "waves.significant_height_m"),
        ("waves.significant_height_m=-1", "waves.significant_height_m"),
        ("waves.peak_period_s=0", "waves.peak_period_s"),
        ("waves.peak_period_s=-3", "waves.peak_period_s"),
        ("waves.gamma=0.9", "waves.gamma"),
        ("waves.heading_unit=grad", "waves.heading_unit"),
        ("platform.internal_step_s=0", "platform.internal_step_s"),
    ],
)
def test_bad_wave_input_exit_2(tmp_path, capsys, override, needle):
    code = main(["run", WAVE_A, "--set", override, "--out", str(tmp_path / "o")])
    assert code == 2
    assert needle in _one_line_error(capsys)


def test_run_with_missing_database(tmp_path, capsys):
    code = main(
        [
            "run",
            WAVE_A,
            "--set",
            f"platform.database={tmp_path / 'no.nc'}",
            "--out",
            str(tmp_path / "o"),
            "--no-progress",
        ]
    )
    assert code == 2
    assert "not found" in _one_line_error(capsys)


@pytest.mark.parametrize("scenario", [WAVE_A, WAVE_B])
def test_platform_run_outputs(tmp_path, capsys, scenario):
    out = tmp_path / "run"
    code = main(
        [
            "run",
            scenario,
            "--set",
            "simulation.duration_s=300",
            "--set",
            "simulation.transient_s=60",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["kind"] == "platform"
    # flat statistics <dof>_<stat>_<unit>, as in coupled runs (docs/results.md)
    for dof in ("surge_m", "sway_m", "heave_m", "roll_rad", "pitch_rad", "yaw_rad"):
        name, unit = dof.rsplit("_", 1)
        for stat in ("mean", "std", "min", "max", "max_abs"):
            assert f"{name}_{stat}_{unit}" in summary
        assert summary[f"{name}_min_{unit}"] <= summary[f"{name}_mean_{unit}"]
        assert summary[f"{name}_mean_{unit}"] <= summary[f"{name}_max_{unit}"]
    assert "motion_statistics" not in summary and "duration_s" not in summary
    assert summary["realtime_factor"] > 0 and summary["wall_time_s"] > 0
    assert 0.5 < summary["wave_hs_measured_m"] / summary["wave_hs_target_m"] < 1.5
    assert summary["scenario"]["kind"] == "platform"
    from orchestrator.analysis.results import read_timeseries, timeseries_file

    header = list(read_timeseries(timeseries_file(out)))
    # the column names of a coupled run for the same quantities
    assert header[:4] == ["t_s", "surge_m", "sway_m", "heave_m"]
    assert "wave_elevation_m" in header and "tether_force_x_N" in header
    assert "exit_point_x_m" in header and "exit_point_vz_m_s" in header
    columns = json.loads((out / "columns.json").read_text())
    assert list(columns) == header
    assert columns["exit_point_vx_m_s"]["unit"] == "m/s"
    for name in ("motions.png", "motion_spectra.png", "wave_spectrum.png"):
        assert (out / name).stat().st_size > 1000
    # constant tether force along +x: mean surge offset downwind, positive
    assert summary["surge_mean_m"] > 0
