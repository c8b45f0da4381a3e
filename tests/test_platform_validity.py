"""Validity quantities and warnings of platform runs, the wave kinematics they and the drag
use, and the physical mooring set."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from platform_helpers import default_db

from orchestrator.cli.main import main
from platform_unit.cummins import CumminsModel
from platform_unit.database import DatabaseError, load_database
from platform_unit.parameters import PlatformParameters, WaveParameters
from platform_unit.validity import ANGLE_LIMIT_DEG, incident_elevations, validity
from platform_unit.waves import elevation_at, particle_velocities, realise

ROOT = Path(__file__).resolve().parents[1]
WAVE_B = WaveParameters(significant_height_m=2.0, peak_period_s=7.5, seed=4)


def _record(dt: float = 0.05, duration: float = 600.0):
    return realise(dataclasses.replace(WAVE_B, record_length_s=duration), default_db(), dt=dt)


def test_surface_particle_velocity_is_the_rate_of_the_elevation():
    rec = _record(dt=0.02)
    u, w = particle_velocities(rec, np.array([0.0, -5.0]))
    deta = np.gradient(rec.elevation, rec.dt)
    assert np.abs(w[:, 0] - deta).max() < 0.01 * np.abs(deta).max()
    # deeper: smaller, by e^{kz} per component (at least the peak's decay)
    k_p = (2 * math.pi / 7.5) ** 2 / 9.81
    assert u[:, 1].std() < math.exp(-k_p * 5.0) * 1.05 * u[:, 0].std()


def test_elevation_at_the_origin_is_the_record_and_moves_with_the_wave():
    rec = _record()
    at = elevation_at(rec, 0.0, np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]))
    assert np.allclose(at[:, 0], rec.elevation, atol=1e-12)
    # across the heading (y) a long-crested wave is the same; along it, it is not
    assert np.allclose(at[:, 2], rec.elevation, atol=1e-12)
    assert np.abs(at[:, 1] - rec.elevation).max() > 0.1


def test_validity_flags_angles_heave_wetting_and_exit():
    n = 100
    t = np.linspace(0, 10, n)
    pitch = np.radians(ANGLE_LIMIT_DEG + 2) * np.sin(t)
    eta = np.full((n, 4), 0.0)
    eta[50:60] = 1.5  # 10 % of the time the incident wave is 1.5 m high at the hull
    out = validity(
        heave_m=np.zeros(n),
        roll_rad=np.zeros(n),
        pitch_rad=np.zeros(n),
        freeboard_m=1.0,
        radius_m=5.0,
        eta_waterline_m=eta,
        exit_height_m=np.full(n, 1.85),
        eta_origin_m=np.where(np.arange(n) < 5, 2.0, 0.0),
    )
    assert out["deck_wetting_fraction"] == pytest.approx(0.10)
    assert out["exit_under_water_fraction"] == pytest.approx(0.05)
    assert len(out["validity_warnings"]) == 2
    # a hull that heaves with the wave is not wetted (but heaves beyond the freeboard)
    out = validity(
        heave_m=eta[:, 0],
        roll_rad=np.zeros(n),
        pitch_rad=np.zeros(n),
        freeboard_m=1.0,
        radius_m=5.0,
        eta_waterline_m=eta,
    )
    assert out["deck_wetting_fraction"] == 0.0
    assert [w.split()[0] for w in out["validity_warnings"]] == ["heave"]
    assert out["exit_under_water_fraction"] is None
    # pitch beyond the limit warns
    out = validity(
        heave_m=np.zeros(n),
        roll_rad=np.zeros(n),
        pitch_rad=pitch,
        freeboard_m=1.0,
        radius_m=5.0,
    )
    assert out["pitch_max_abs_deg"] == pytest.approx(ANGLE_LIMIT_DEG + 2, rel=1e-3)
    assert [w.split()[0] for w in out["validity_warnings"]] == ["pitch"]
    assert out["deck_wetting_fraction"] is None


def test_pitch_moves_the_water_line_points():
    # pitching by theta lowers the x = +R point by R theta: a 1 m incident wave there
    # wets the deck once R theta > 0 (relative elevation 1 + R theta > 1 m)
    eta = np.zeros((2, 4))
    eta[:, 0] = 1.0
    out = validity(
        heave_m=np.zeros(2),
        roll_rad=np.zeros(2),
        pitch_rad=np.array([-0.01, 0.01]),
        freeboard_m=1.0,
        radius_m=5.0,
        eta_waterline_m=eta,
    )
    assert out["deck_wetting_fraction"] == 0.5


def test_incident_elevations_match_the_platform_record():
    m = CumminsModel(PlatformParameters(), WAVE_B, db=default_db())
    times = np.arange(0.0, 300.0, 0.1)
    wall, eta0 = incident_elevations(m.waves, 0.0, 5.0, times)
    recorded = []
    for _ in range(times.size):
        recorded.append(m.outputs().wave_elevation)
        m.step(0.1, (0.0, 0.0, 0.0))
    assert np.array_equal(eta0, np.array(recorded))
    assert wall.shape == (times.size, 4)


def _run(tmp_path, scenario, *extra):
    out = tmp_path / "run"
    args = ["run", str(ROOT / "scenarios" / scenario), "--out", str(out), "--no-progress"]
    args += ["--set", "simulation.duration_s=600", "--set", "simulation.transient_s=100"]
    for e in extra:
        args += ["--set", e]
    assert main(args) == 0
    return json.loads((out / "summary.json").read_text())


def test_wave_b_run_reports_and_prints_the_warnings(tmp_path, capsys, caplog):
    s = _run(tmp_path, "platform_wave_b.yaml")
    printed = capsys.readouterr().out
    for key in ("pitch_max_abs_deg", "roll_max_abs_deg", "heave_max_abs_m"):
        assert key in s and key in printed
    assert 0.0 < s["deck_wetting_fraction"] < 1.0
    assert "deck_wetting_fraction" in printed
    assert any(w.startswith("pitch reaches") for w in s["validity_warnings"])
    # the summary table counts them; each is a logged warning (printed once on stderr:
    # tests/test_cli_ux.py, test_each_warning_is_printed_once)
    n = len(s["validity_warnings"])
    assert f"validity warnings: {n} (on stderr)" in printed and "deck awash" not in printed
    for w in s["validity_warnings"]:
        assert any(w in r.getMessage() for r in caplog.records), w


def test_wave_a_run_is_within_validity(tmp_path, capsys):
    s = _run(tmp_path, "platform_wave_a.yaml")
    assert s["validity_warnings"] == [] and s["deck_wetting_fraction"] == 0.0
    assert "validity warnings: none" in capsys.readouterr().out


def test_physical_mooring_set():
    db = default_db()
    m = CumminsModel(PlatformParameters(mooring_set="physical"), db=db)
    design = db.settings["design"]
    assert np.allclose(np.diag(m.db.mooring_mass), design["physical_mooring_mass_diag"])
    assert np.allclose(np.diag(m.db.mooring_damping), design["physical_mooring_damping_diag"])
    # the lines' mass: four lines of the solved length
    assert m.db.mooring_mass[0, 0] == pytest.approx(
        4 * design["line_length_m"] * design["line_mass_kg_m"], rel=1e-12
    )
    assert m.db.mooring_mass[0, 0] < 0.05 * db.mooring_mass[0, 0]
    # an override still wins
    m = CumminsModel(
        PlatformParameters(mooring_set="physical", mooring_mass=(1.0,) * 6),
        db=db,
    )
    assert m.db.mooring_mass[0, 0] == 1.0


def test_physical_mooring_set_needs_its_values():
    old = load_database(ROOT / "tests" / "data" / "spar_lid5_unsymmetrised.nc")
    with pytest.raises(DatabaseError, match="mooring_set: physical"):
        CumminsModel(PlatformParameters(mooring_set="physical"), db=old)
