"""One vocabulary for results (docs/results.md): every column and summary key a run
writes is documented there, every table uses the summary's names, and results saved
under the earlier names load under today's."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from orchestrator.analysis.vocabulary import (
    MOTION_STATISTICS,
    RENAMED_COLUMNS,
    RENAMED_KEYS,
    modern_summary,
    stat_key,
)
from orchestrator.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
DOCUMENTED = set(re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", DOC))
DOFS = ("surge_m", "sway_m", "heave_m", "roll_rad", "pitch_rad", "yaw_rad")
STAT_KEYS = {stat_key(d, s) for d in DOFS for s in (*MOTION_STATISTICS, "peak")}


def _documented(key: str) -> bool:
    return key in DOCUMENTED or key in STAT_KEYS


def test_every_port_column_is_documented():
    from kite_unit import ports as kite_ports
    from platform_unit import ports as platform_ports

    columns = [p.column for p in (*kite_ports.OUTPUTS, *platform_ports.OUTPUTS) if p.column]
    assert columns
    assert [c for c in columns if c not in DOCUMENTED] == []
    # the unit is the end of the name (or the column is dimensionless)
    from orchestrator.analysis.results import column_unit, port_units

    for c, unit in port_units().items():
        assert column_unit(c) == unit, c


def test_stat_key():
    assert stat_key("heave_m", "std") == "heave_std_m"
    assert stat_key("roll_rad", "max_abs") == "roll_max_abs_rad"
    assert stat_key("surge_rate_m_s", "mean") == "surge_rate_mean_m_s"
    assert stat_key("figure_eights", "max") == "figure_eights_max"


def _quick_onshore(out: Path) -> dict:
    code = main(
        [
            "run",
            str(ROOT / "scenarios" / "onshore_L900.yaml"),
            "--out",
            str(out),
            "--no-progress",
            "--set",
            "simulation.transient_s=100",
            "--set",
            "simulation.figure_eights=3",
            "--set",
            "output.plots=false",
        ]
    )
    assert code == 0
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("kind", ["onshore", "platform"])
def test_summary_keys_documented(tmp_path, kind, capsys):
    if kind == "onshore":
        summary = _quick_onshore(tmp_path / "run")
    else:
        code = main(
            [
                "run",
                str(ROOT / "scenarios" / "platform_wave_a.yaml"),
                "--out",
                str(tmp_path / "run"),
                "--no-progress",
                "--set",
                "simulation.duration_s=120",
                "--set",
                "simulation.transient_s=20",
                "--set",
                "output.plots=false",
            ]
        )
        assert code == 0
        summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    missing = [k for k in summary if not _documented(k)]
    assert missing == []
    # no earlier name is written any more
    assert not set(summary) & (set(RENAMED_KEYS) | {"motion_statistics"})


def test_kite_table_uses_summary_names(tmp_path, capsys):
    from orchestrator.studies.calibration import TABLE_COLUMNS

    summary = _quick_onshore(tmp_path / "run")
    for c in TABLE_COLUMNS:
        assert c in summary, c  # the table's header is the summary's key
        assert c in DOCUMENTED


def test_reproduce_headers_documented():
    from orchestrator.studies import reproduce

    text = Path(reproduce.__file__).read_text(encoding="utf-8")
    for old in ("L_m", "F_mean_kN", "yP_peak_m", "Fy_peak_kN"):
        assert f'"{old}"' not in text


def _old_platform_run(path: Path) -> None:
    """A platform run directory as this project wrote it before the vocabulary."""
    path.mkdir()
    cols = ["time_s", "surge_m", "exit_x_m", "tether_fx_N"]
    t = np.arange(5) * 0.1
    lines = [",".join(cols)] + [f"{x},{2 * x},{3 * x},{4 * x}" for x in t]
    (path / "timeseries.csv").write_text("\n".join(lines) + "\n")
    (path / "columns.json").write_text(
        json.dumps({c: {"unit": "-", "description": c} for c in cols})
    )
    summary = {
        "status": "ok",
        "kind": "platform",
        "sim_time_s": 0.4,
        "duration_s": 0.4,
        "measured_hs_m": 1.9,
        "target_hs_m": 2.0,
        "statistics_after_s": 0.0,
        "motion_statistics": {"surge_m": {"mean": 0.4, "std": 0.28}},
    }
    (path / "summary.json").write_text(json.dumps(summary))


def test_load_run_reads_earlier_names(tmp_path):
    from orchestrator.analysis.results import load_run

    _old_platform_run(tmp_path / "old")
    run = load_run(tmp_path / "old")
    assert list(run.data.columns) == ["t_s", "surge_m", "exit_point_x_m", "tether_force_x_N"]
    assert list(run.columns) == list(run.data.columns)
    np.testing.assert_allclose(run.data["tether_force_x_N"], 4 * run.data["t_s"])
    s = run.summary
    assert s["surge_mean_m"] == 0.4 and s["surge_std_m"] == 0.28
    assert s["wave_hs_measured_m"] == 1.9 and s["wave_hs_target_m"] == 2.0
    assert s["window_start_s"] == 0.0
    assert "motion_statistics" not in s and "duration_s" not in s
    # a column asked for by today's name is read from the file's earlier one
    one = load_run(tmp_path / "old", columns=["exit_point_x_m"])
    assert list(one.data.columns) == ["t_s", "exit_point_x_m"]


def test_modern_summary_keeps_todays_names():
    today = {"status": "ok", "kind": "coupled", "sway_peak_m": 1.0, "duration_s": 3.0}
    assert modern_summary(today) == today
    table = {"L_m": 900.0, "F_mean_kN": 230.0}
    assert modern_summary(table) == {"tether_length_m": 900.0, "tether_force_mean_kN": 230.0}
    assert set(RENAMED_COLUMNS.values()) <= DOCUMENTED | {"frequency_hz"}


#: Summary keys whose value is text or a record, not a quantity (no unit to state).
TEXT_KEYS = {"status", "name", "kind", "error", "events", "provenance", "scenario"}
TEXT_KEYS |= {"spectra", "planner", "database", "validity_warnings"}


def test_key_units_are_those_of_the_reference():
    """Every quantity's unit in docs/results.md's summary tables is what key_unit gives
    (the run report and compare show it)."""
    from orchestrator.analysis.vocabulary import key_unit

    section = DOC[DOC.index("## Summary keys") : DOC.index("## Table headers")]
    checked = 0
    for line in section.splitlines():
        m = re.match(r"^\| (.+?) \| (.+?) \| (.+) \|$", line)
        if not m or "..." in m.group(1):
            continue
        keys = [k for k in re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", m.group(1))]
        units = [u.strip() for u in m.group(2).split(",")]
        if len(units) == 1:
            units *= len(keys)
        pairs = [(k, u) for k, u in zip(keys, units, strict=False) if k not in TEXT_KEYS]
        if len(units) != len(keys):  # a row of validity keys: by suffix, checked below
            continue
        for key, unit in pairs:
            assert key_unit(key) == unit, key
            checked += 1
    assert checked > 30


def test_key_unit_of_nested_unknown_and_dimensionless_keys():
    from orchestrator.analysis.vocabulary import DIMENSIONLESS, key_description, key_unit

    assert key_unit("pitch_max_abs_deg") == "deg"
    assert key_unit("deck_wetting_fraction") == DIMENSIONLESS
    assert key_unit("reel_out_energy_MJ") == "MJ"
    assert key_unit("reel_out_wave_band_force_variance_kN2") == "kN^2"
    assert key_unit("power_bond.power_residual_mean_W") == "W"
    assert key_unit("coupling.steps") == DIMENSIONLESS
    assert key_unit("motion_statistics.heave_m.std") == "m"
    band = "spectra.band_variance.tether_force_spectrum.tether_force_y_N.wave"
    assert key_unit(band) == "N^2"
    assert key_unit("eta_m_per_kN") == "m/kN"
    # not known: None, which is not dimensionless
    assert key_unit("mystery_value") is None
    assert key_unit("variables.kite.kite.phi.mean") is None
    assert key_unit("n_per_kN") is None  # a count per force: no unit to derive
    assert key_description("heave_std_m") == "heave: standard deviation over the steady window"
    assert key_description("mystery_value") == ""
