"""The notebook API (orchestrator.api): the README's example runs as written; scenarios
from a file or a dict with overrides; clear errors for unusable output folders; the
comparison's differences agree with the summaries."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import orchestrator.api as awe
from orchestrator.errors import ScenarioError, UserError

ROOT = Path(__file__).resolve().parents[1]
ONSHORE = ROOT / "scenarios" / "onshore_L600.yaml"
SHORT = {"simulation.figure_eights": 3, "simulation.transient_s": 60.0}


def readme_example() -> str:
    """The Python block that follows the ``<!-- api-example -->`` marker in README.md."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- api-example -->\s*```python\n(.*?)\n```", text, re.DOTALL)
    assert m, "README.md has no marked API example"
    return m.group(1)


def test_readme_example_runs(tmp_path):
    """The example as a user runs it: a fresh interpreter in a folder with the scenarios."""
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    result = subprocess.run(
        [sys.executable, "-c", readme_example()],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert "tether_force_mean_kN" in result.stdout
    for d in ("api_L600", "api_L700"):
        summary = json.loads((tmp_path / "runs" / d / "summary.json").read_text())
        assert summary["status"] == "ok"
    assert (tmp_path / "runs" / "api_L600" / "tether_force_spectrum.parquet").is_file()


def test_scenario_from_a_dict_with_overrides_equals_the_file(tmp_path):
    import yaml

    data = yaml.safe_load(ONSHORE.read_text())
    from_dict = awe.load_scenario(data, {"kite.tether_length_m": 700.0})
    from_file = awe.load_scenario(ONSHORE, ["kite.tether_length_m=700"])
    assert from_dict.to_dict() == from_file.to_dict()
    assert from_dict.kite.tether_length_m == 700.0
    with pytest.raises(ScenarioError, match=r"kite\.no_such_key"):
        awe.load_scenario(data, {"kite.no_such_key": 1})
    with pytest.raises(UserError, match="scenario file not found"):
        awe.load_scenario(tmp_path / "missing.yaml")


def test_run_scenario_refuses_unusable_output_folders(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    with pytest.raises(UserError, match="exists and is not a directory"):
        awe.run_scenario(ONSHORE, a_file, overrides=SHORT)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(UserError, match="not an awe-cosim output directory"):
        awe.run_scenario(ONSHORE, foreign, overrides=SHORT, force=True)
    assert (foreign / "notes.txt").read_text() == "mine"
    # the library runner itself: a clear error, not FileNotFoundError
    from orchestrator.runs.registry import run_scenario

    with pytest.raises(UserError, match="does not exist"):
        run_scenario(awe.load_scenario(ONSHORE), tmp_path / "missing")
    with pytest.raises(UserError, match="not a directory"):
        awe.load_run(tmp_path / "missing")


def test_run_missing_folder_created_and_earlier_result_kept(tmp_path):
    out = tmp_path / "deep" / "run"
    overrides = {**SHORT, "output.plots": False, "output.timeseries": "none"}
    run = awe.run_scenario(ONSHORE, out, overrides=overrides)
    assert run.summary["status"] == "ok" and run.data.empty
    with pytest.raises(UserError, match=r"force=True"):
        awe.run_scenario(ONSHORE, out, overrides=overrides)


def test_compare_differences_agree_with_the_summaries():
    a = {
        "status": "ok",
        "x_kN": 2.0,
        "motion_statistics": {"heave_m": {"std": 0.5}},
        "zero_m": 0.0,
        "scenario": {"kite": {"tether_length_m": 600.0}},
    }
    b = {
        "status": "ok",
        "x_kN": 3.0,
        "motion_statistics": {"heave_m": {"std": 0.25}},
        "zero_m": 1.0,
        "scenario": {"kite": {"tether_length_m": 900.0}},
    }
    table = awe.compare([a, b], labels=["A", "B"])
    assert table.loc["x_kN", "unit"] == "kN"
    assert table.loc["x_kN", "B - A"] == 1.0
    assert table.loc["x_kN", "(B - A)/abs(A)"] == 0.5
    assert table.loc["motion_statistics.heave_m.std", "unit"] == "m"
    assert table.loc["motion_statistics.heave_m.std", "(B - A)/abs(A)"] == -0.5
    assert math.isnan(table.loc["zero_m", "(B - A)/abs(A)"])  # no relative change from 0
    assert table.loc["scenario.kite.tether_length_m", "B"] == 900.0
    with pytest.raises(UserError, match="at least two"):
        awe.compare([a])
    with pytest.raises(UserError, match="nope"):
        awe.compare([a, b], keys=["nope"])


def test_spectra_and_folder_of_a_returned_run(tmp_path):
    """spectra() takes the run run_scenario or load_run returned, as its folder."""
    run = awe.run_scenario(ONSHORE, tmp_path / "r", overrides=SHORT)
    assert run.folder == tmp_path / "r"
    loaded = awe.load_run(tmp_path / "r")
    assert loaded.folder == tmp_path / "r"
    by_folder = awe.spectra(tmp_path / "r")
    assert set(by_folder) == {"tether_force_spectrum"}
    for source in (run, loaded):
        got = awe.spectra(source)
        assert set(got) == set(by_folder)
        assert got["tether_force_spectrum"].equals(by_folder["tether_force_spectrum"])
