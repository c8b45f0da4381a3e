"""Scenario validation and the CLI: errors name the problem, exit code 2, no traceback."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from orchestrator.analysis.results import read_timeseries, timeseries_file
from orchestrator.errors import ScenarioError, UserError
from orchestrator.scenario.model import load_scenario, parse_override, scenario_from_data

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_shipped_scenarios_validate():
    for name in ("onshore_L600.yaml", "onshore_L900.yaml"):
        s = load_scenario(SCENARIOS / name)
        assert s.kind == "onshore"
    assert load_scenario(SCENARIOS / "onshore_L600.yaml").kite.tether_length_m == 600.0


def test_every_problem_is_reported_with_its_path():
    with pytest.raises(ScenarioError) as info:
        scenario_from_data(
            {
                "kite": {"tether_lenght_m": 900, "area_m2": "big"},
                "planner": {"name": "fast"},
                "controler": {},
            }
        )
    text = str(info.value)
    assert "kite.tether_lenght_m: unknown key" in text
    assert "kite.area_m2: got 'big', expected a number" in text
    assert "planner.name: got 'fast', expected one of 'baseline', 'frequency_targeting'" in text
    assert "controler: unknown key" in text
    assert len(info.value.problems) == 4


def test_a_number_yaml_reads_as_text_gets_the_literal_to_write(tmp_path):
    """YAML 1.1 reads 1.8e5 (no dot, unsigned exponent) as a string: the message says so
    and gives a literal that loads as a number; that literal then validates."""
    import yaml

    path = tmp_path / "s.yaml"
    path.write_text("kind: onshore\nkite:\n  area_m2: 3.6e2\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    text = str(info.value)
    expected = "(YAML read '3.6e2' as text; write 360.0)"
    assert f"kite.area_m2: got '3.6e2', expected a number {expected}" in text
    for literal, value in (("360.0", 360.0), ("1.0e-20", 1e-20), ("2.5e+5", 2.5e5)):
        assert yaml.safe_load(f"x: {literal}")["x"] == value
    path.write_text("kind: onshore\nkite:\n  area_m2: 360.0\n", encoding="utf-8")
    assert load_scenario(path).kite.area_m2 == 360.0


def test_range_and_cross_field_checks():
    with pytest.raises(ScenarioError, match=r"kite.tether_length_m: got -5.0, expected a value >"):
        scenario_from_data({"kite": {"tether_length_m": -5}})
    with pytest.raises(ScenarioError, match="integer multiple"):
        scenario_from_data({"controller": {"sample_time_s": 0.015}})
    with pytest.raises(ScenarioError, match=re.escape("phi- < phi+")):
        scenario_from_data({"planner": {"target_minus": [0.6, 0.4], "target_plus": [0.6, -0.4]}})
    with pytest.raises(ScenarioError, match=r"planner.target_plus: got 3 items, expected 2"):
        scenario_from_data({"planner": {"target_plus": [0.6, 0.4, 1.0]}})


def test_overrides_are_yaml_and_validated(tmp_path):
    p = write(tmp_path, "kind: onshore\n")
    s = load_scenario(p, ["kite.tether_length_m=1100", "planner.target_plus=[0.6, 0.3]"])
    assert s.kite.tether_length_m == 1100.0
    assert s.planner.target_plus == (0.6, 0.3)
    assert parse_override("a.b=null") == ("a.b", None)
    with pytest.raises(UserError, match="cannot parse value"):
        parse_override("kite.tether_length_m=[1,")
    with pytest.raises(UserError, match=re.escape("expected dotted.key=value")):
        parse_override("kite.tether_length_m")


@pytest.mark.parametrize(
    ("yaml_text", "args", "message"),
    [
        ("kite:\n  tether_lenght_m: 900\n", [], "kite.tether_lenght_m: unknown key"),
        ("kite:\n  tether_length_m: -900\n", [], "kite.tether_length_m: got -900.0"),
        ("kind: onshore\n", ["--set", "kite.tether_length_m=[1,"], "cannot parse value"),
        ("kind: onshore\n", ["--set", "kite.tether_length_m=abc"], "expected a number"),
        ("kite: [1, 2\n", [], "invalid YAML"),
    ],
)
def test_bad_input_exits_2_with_one_line_message(run_cli, tmp_path, yaml_text, args, message):
    p = write(tmp_path, yaml_text)
    code, _out, err = run_cli("run", p, "--out", tmp_path / "out", "--no-progress", *args)
    assert code == 2
    assert message in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_missing_scenario_file(run_cli, tmp_path):
    code, _, err = run_cli("run", tmp_path / "nope.yaml", "--out", tmp_path / "o")
    assert code == 2
    assert "nope.yaml: scenario file not found" in err
    assert len(err.strip().splitlines()) == 1


def test_run_writes_results_and_refuses_to_overwrite(run_cli, tmp_path):
    out = tmp_path / "run"
    args = (
        "run",
        SCENARIOS / "onshore_L900.yaml",
        "--out",
        out,
        "--no-progress",
        "--set",
        "simulation.figure_eights=5",
        "--set",
        "simulation.transient_s=200",
    )
    code, _stdout, err = run_cli(*args)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "f_traj_hz",
        "tether_force_mean_kN",
        "tether_force_peaks_mean_kN",
        "tether_force_delta_kN",
        "tether_force_peaks_std_kN",
        "tether_force_y_peak_kN",
        "n_figure_eights",
        "sim_time_s",
        "wall_time_s",
        "realtime_factor",
        "scenario",
    ):
        assert key in summary
    assert summary["n_figure_eights"] == 5
    assert summary["scenario"]["kite"]["tether_length_m"] == 900.0
    for png in ("kite_path.png", "tether_force.png", "tether_force_spectrum.png"):
        assert (out / png).stat().st_size > 10_000
    ts = read_timeseries(timeseries_file(out))
    assert ts["t_s"][-1] == pytest.approx(summary["sim_time_s"])
    columns = json.loads((out / "columns.json").read_text())
    assert set(columns) == set(ts)
    # force magnitude equals the norm of its components
    f = np.sqrt(
        ts["tether_force_x_N"] ** 2 + ts["tether_force_y_N"] ** 2 + ts["tether_force_z_N"] ** 2
    )
    assert np.allclose(f, ts["tether_force_N"], rtol=1e-6)
    before = (out / "summary.json").read_text()
    code, _, err = run_cli(*args)
    assert code == 2 and "not empty (use --force" in err
    assert (out / "summary.json").read_text() == before
    code, _, _ = run_cli(*args, "--force")
    assert code == 0


def test_failing_run_keeps_partial_results(run_cli, tmp_path):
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
    )
    assert code == 3  # a run that failed (2 is bad input)
    assert "run stopped at t =" in err and "crash" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert timeseries_file(out) is not None
    # the plots of the run up to the crash
    for name in ("tether_force.png", "kite_path.png"):
        assert (out / name).stat().st_size > 1000, name


def test_validate_and_params(run_cli):
    code, out, _ = run_cli("validate", SCENARIOS / "onshore_L600.yaml")
    assert code == 0 and "ok" in out
    code, out, _ = run_cli("params", "--markdown")
    assert code == 0
    assert "`kite.tether_length_m` | m | `900.0` | a number > 1 |" in out


def test_parameter_docs_are_in_sync(run_cli):
    code, out, _ = run_cli("params", "--markdown")
    assert code == 0
    assert (ROOT / "docs" / "parameters.md").read_text() == out, (
        "docs/parameters.md is stale: regenerate with "
        "`awe-cosim params --markdown > docs/parameters.md`"
    )
