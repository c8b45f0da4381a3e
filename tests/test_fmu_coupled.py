"""The builtin FMUs in the master: same results as the in-process units, validation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrator.coupled import simulate_coupled
from orchestrator.scenario import load_scenario

pytestmark = pytest.mark.fmu
SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.mark.parametrize("scheme", ["gauss_seidel", "iterative"])
def test_fmu_backend_equals_in_process_units(scheme):
    common = [
        "simulation.duration_s=60",
        "coupling.step_s=0.1",
        f"coupling.scheme={scheme}",
        "coupling.extrapolation_order=1",
    ]
    runs = {}
    for backend in ("fmu", "inprocess"):
        s = load_scenario(SCENARIOS / "wave_a_L900.yaml", [f"coupling.backend={backend}", *common])
        res = simulate_coupled(s)
        runs[backend] = {c: res["data"][:, i] for i, c in enumerate(res["columns"])}
    a, b = runs["fmu"], runs["inprocess"]
    assert np.array_equal(a["t_s"], b["t_s"])
    for key, scale in (("tether_force_N", 2e5), ("sway_m", 1.0), ("wave_elevation_m", 0.5)):
        assert np.max(np.abs(a[key] - b[key])) < 1e-9 * scale, key


def test_validate_checks_the_fmu_interfaces(run_cli):
    code, out, err = run_cli("validate", SCENARIOS / "wave_a_L1100_ft.yaml")
    assert code == 0, err
    assert "9 connections checked" in out
