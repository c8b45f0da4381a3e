"""``platform.mooring: linear | moordyn``: the MoorDyn lines under the hood of coupled and
system runs (orchestrator.runs.coupled, orchestrator.scenario.system)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("moordyn")

from orchestrator.errors import ScenarioError
from orchestrator.runs.coupled import build_system, check_coupled, simulate_coupled
from orchestrator.scenario.model import load_scenario, scenario_from_data
from platform_unit.parameters import PlatformParameters

ROOT = Path(__file__).resolve().parents[1] / "scenarios"


def _wave_a(duration_s: float, **platform) -> dict:
    data = yaml.safe_load((ROOT / "wave_a_L900.yaml").read_text(encoding="utf-8"))
    data["simulation"]["duration_s"] = duration_s
    data["coupling"]["backend"] = "inprocess"
    data["platform"].update(platform)
    return data


def _mooring_problems(data: dict) -> list:
    """The problems of ``check_coupled`` at ``platform.mooring`` (a 10 s run has its own,
    at simulation.duration_s)."""
    return [p for p in check_coupled(scenario_from_data(data)) if p.path == "platform.mooring"]


def _columns(res: dict) -> dict[str, np.ndarray]:
    return {c: res["data"][:, i] for i, c in enumerate(res["columns"])}


def test_linear_is_the_default_and_builds_the_two_units():
    assert PlatformParameters().mooring == "linear"
    system = build_system(scenario_from_data(_wave_a(10.0)), 10.0)
    try:
        assert sorted(system["slaves"]) == ["kite", "platform"]
        assert not system["slaves"]["platform"].model.external_mooring
        assert system["mooring_columns"] == {}
    finally:
        for slave in system["slaves"].values():
            slave.terminate()


def test_coupled_moordyn_run_tracks_the_linear_mooring_at_small_offset():
    """The first 3.5 s of wave A at L = 900 m: the kite's pull (130-150 kN) takes the
    platform from rest to about 0.6 m of surge, where MoorDyn's static surge force is
    within 1 % of K_m (0.5 m; 7 % at 1 m, 44 % at 2 m: the chains lift off the seabed).
    The linear reference is the physical mooring set (K_m with the lines' own mass and
    linearised drag as M_m and B_m, not the identified response of the paper's model).
    What is left is how the two represent the lines' inertia and drag during the
    start-up: 6 % of the surge at 2 s (MoorDyn moves less: the chains' added mass is not
    in the physical M_m); 10 % of the peak bounds it. Heave and pitch, set by the hull's
    hydrostatics and the kite's moment, agree closer."""
    linear = _columns(simulate_coupled(scenario_from_data(_wave_a(3.5, mooring_set="physical"))))
    res = simulate_coupled(scenario_from_data(_wave_a(3.5, mooring="moordyn")))
    lines = _columns(res)
    assert res["columns"][-4:] == [f"mooring_tension_{i}_N" for i in range(1, 5)]
    peak = np.max(np.abs(linear["surge_m"]))
    assert 0.3 < peak < 0.8  # a small offset, but a clear one
    assert np.max(np.abs(lines["surge_m"] - linear["surge_m"])) < 0.1 * peak
    for dof in ("heave_m", "pitch_rad"):
        scale = np.max(np.abs(linear[dof]))
        assert np.max(np.abs(lines[dof] - linear[dof])) < 0.1 * scale, dof
    # the force columns are the lines': they hold the platform back (the platform's own
    # mooring force is zero without K_m)
    assert lines["mooring_force_x_N"][-1] < -5e3
    tensions = np.column_stack([lines[f"mooring_tension_{i}_N"] for i in range(1, 5)])
    assert np.all(tensions > 0)
    # downwind (+x) surge: the upwind lines (headings 135 and 225 deg, lines 2 and 3)
    # tighten, the downwind ones slacken
    assert tensions[-1, 1] > tensions[0, 1] and tensions[-1, 0] < tensions[0, 0]


def test_moordyn_needs_the_extra_and_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "moordyn", None)
    problems = _mooring_problems(_wave_a(10.0, mooring="moordyn"))
    assert len(problems) == 1
    assert "pip install -e '.[mooring]'" in problems[0].message


def test_moordyn_needs_a_database_with_the_line_design(tmp_path):
    from platform_unit.database import load_database

    db = load_database()
    design = {k: v for k, v in db.settings["design"].items() if k != "line_length_m"}
    path = tmp_path / "no_lines.nc"
    dataclasses.replace(db, settings={**db.settings, "design": design}).save(path)
    problems = _mooring_problems(_wave_a(10.0, mooring="moordyn", database=str(path)))
    assert len(problems) == 1
    assert "line_length_m" in problems[0].message


def test_moordyn_needs_the_builtin_platform(tmp_path):
    data = _wave_a(10.0, mooring="moordyn")
    data["units"] = {"platform": {"fmu": str(tmp_path / "other.fmu")}}
    problems = _mooring_problems(data)
    assert len(problems) == 1
    assert "builtin" in problems[0].message


def test_platform_kind_refuses_moordyn():
    data = yaml.safe_load((ROOT / "platform_wave_a.yaml").read_text(encoding="utf-8"))
    data.setdefault("platform", {})["mooring"] = "moordyn"
    with pytest.raises(ScenarioError, match="kind: coupled or system"):
        scenario_from_data(data)


def test_pumping_system_with_moordyn_is_the_example_with_the_lines():
    """``mooring: moordyn`` on the pumping system adds the unit and the 18 connections the
    hand-written example has, records the tensions, and a resolved scenario loads again
    to the same system (the lines are not added twice)."""
    data = yaml.safe_load((ROOT / "pumping_wave_a.yaml").read_text(encoding="utf-8"))
    data["platform"]["mooring"] = "moordyn"
    switched = scenario_from_data(data)
    example = load_scenario(ROOT / "examples" / "pumping_moordyn_wave_a.yaml")
    platform = next(u.name for u in switched.units if u.builtin == "platform")
    assert [u.builtin for u in switched.units][-1] == "mooring"
    lines = switched.units[-1].name

    def wiring(scenario, lines_name):
        name = {lines_name: "L", platform: "P"}
        return {
            (
                name.get(c.source[0], c.source[0]) + "." + c.source[1],
                name.get(c.target[0], c.target[0]) + "." + c.target[1],
                c.mode,
            )
            for c in scenario.connections
            if lines_name in (c.source[0], c.target[0])
        }

    example_lines = next(u.name for u in example.units if u.builtin == "mooring")
    assert len(wiring(switched, lines)) == 18
    assert wiring(switched, lines) == wiring(example, example_lines)
    seq = list(switched.coupling.sequence)
    assert seq.index(lines) == seq.index(platform) + 1
    if switched.output.record is not None:
        assert f"{lines}.mooring.tension.1" in switched.output.record
    resolved = switched.to_dict()
    resolved["coupling"].pop("backend")  # (a resolved record has every field)
    again = scenario_from_data(resolved)
    assert again.units == switched.units and again.connections == switched.connections


def test_figure_and_envelope_columns_are_the_units_tension_columns():
    from orchestrator.runs.figures import TENSION_COLUMNS
    from orchestrator.runs.onshore import OVERVIEW_COLUMNS
    from platform_unit.moordyn_mooring import LINE_HEADINGS_DEG, tension_outputs

    columns = tuple(p.column for p in tension_outputs(len(LINE_HEADINGS_DEG)))
    assert TENSION_COLUMNS == columns
    assert OVERVIEW_COLUMNS[-len(columns) :] == columns


def test_a_coupled_moordyn_scenario_is_not_exported_as_ssp(tmp_path):
    from orchestrator.runs.export import export_scenario

    with pytest.raises(ScenarioError, match=r"platform\.mooring: moordyn"):
        export_scenario(scenario_from_data(_wave_a(10.0, mooring="moordyn")), tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()


def test_coupled_lines_take_the_scenarios_mooring_settings():
    data = _wave_a(10.0, mooring="moordyn")
    data["mooring"] = {"segments": 16, "dt_s": 0.002}
    system = build_system(scenario_from_data(data), 10.0)
    try:
        lines = system["slaves"]["mooring"]
        assert (lines.settings.segments, lines.settings.dt_s) == (16, 0.002)
    finally:
        for slave in system["slaves"].values():
            slave.terminate()
    data["mooring"]["dt_s"] = 0.005  # above half the crossing time of 16 segments
    problems = [p for p in check_coupled(scenario_from_data(data)) if p.path == "mooring.dt_s"]
    assert len(problems) == 1 and "(segments = 16)" in problems[0].message
