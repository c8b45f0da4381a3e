"""Coupling study on the real kite-platform system (in-process units, short runs).

The coupling error is the difference to the monolithic reference at the same internal
steps; its observed order, the iterative scheme's accuracy, the power-bond energy
residual and the ``convergence`` command are checked. The exact orders on a linear
system with a closed-form solution are in ``test_master_schemes.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from orchestrator.errors import UserError
from orchestrator.runs.coupled import simulate_coupled
from orchestrator.scenario.model import load_scenario
from orchestrator.studies.convergence import (
    StudySettings,
    observed_order,
    parse_steps,
    run_study,
)

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "wave_a_L900.yaml"
STEPS = (0.16, 0.08, 0.04, 0.02)
SCHEMES = ("jacobi_zoh", "jacobi_linear", "gauss_seidel_zoh", "gauss_seidel_linear", "iterative")
QUANTITIES = ("tether_force_N", "sway_m", "exit_point_m")


@pytest.fixture(scope="module")
def study():
    settings = StudySettings(steps=STEPS, schemes=SCHEMES, duration_s=100.0, skip_s=10.0)
    return run_study(load_scenario(SCENARIO), settings)


@pytest.mark.parametrize("scheme", ["jacobi_zoh", "gauss_seidel_zoh"])
def test_zero_order_hold_is_first_order(study, scheme):
    for q in QUANTITIES:
        o = study["schemes"][scheme]["observed_order"][q]
        assert 0.8 < o["order"] < 1.3, (q, o, study["schemes"][scheme]["errors"][q])
        assert len(o["range_s"]) >= 3


@pytest.mark.parametrize("scheme", ["jacobi_linear", "gauss_seidel_linear"])
def test_linear_extrapolation_is_second_order(study, scheme):
    for q in QUANTITIES:
        o = study["schemes"][scheme]["observed_order"][q]
        assert 1.6 < o["order"] < 2.4, (q, o, study["schemes"][scheme]["errors"][q])
        assert len(o["range_s"]) >= 3


def test_iterative_error_no_larger_than_gauss_seidel(study):
    it = study["schemes"]["iterative"]
    assert all(it["ok"]) and sum(it["steps_without_convergence"]) == 0
    for gs in ("gauss_seidel_zoh", "gauss_seidel_linear"):
        for q in QUANTITIES:
            e_it = np.array(it["errors"][q]["rms"])
            e_gs = np.array(study["schemes"][gs]["errors"][q]["rms"])
            assert np.all(e_it <= e_gs), (gs, q, e_it, e_gs)


def test_energy_residual_decreases_monotonically_with_the_step(study):
    for key, entry in study["schemes"].items():
        r = np.array(entry["energy_residual_abs_J"])  # steps in decreasing order
        assert np.all(np.diff(r) < 0), (key, r)
        assert abs(entry["energy_residual_J"][-1]) < abs(entry["energy_residual_J"][0]), key
    # zero-order hold: the residual is first order in H, linear extrapolation second
    for key, lo, hi in (("gauss_seidel_zoh", 0.8, 1.3), ("gauss_seidel_linear", 1.6, 2.4)):
        assert lo < study["schemes"][key]["energy_residual_order"]["order"] < hi


def test_power_bond_balances_in_the_monolithic_reference(study):
    bond = study["reference"]["power_bond"]
    assert bond["energy_kite_side_J"] > 0  # the kite pulls the platform along its motion
    rel = abs(bond["energy_residual_J"]) / bond["interface_work_abs_J"]
    assert rel < 1e-5
    assert bond["duration_s"] == pytest.approx(study["duration_s"])


def test_power_bond_is_in_every_coupled_run():
    s = load_scenario(
        SCENARIO,
        ["coupling.backend=inprocess", "simulation.duration_s=20", "coupling.step_s=0.1"],
    )
    bond = simulate_coupled(s)["power_bond"]
    for key in (
        "energy_kite_side_J",
        "energy_platform_side_J",
        "energy_residual_J",
        "power_kite_side_mean_W",
        "power_platform_side_mean_W",
    ):
        assert np.isfinite(bond[key]), key
    assert bond["energy_residual_J"] == pytest.approx(
        bond["energy_kite_side_J"] - bond["energy_platform_side_J"]
    )


def test_power_bond_is_in_the_summary_of_a_coupled_run(run_cli, tmp_path):
    out = tmp_path / "run"
    code, _, err = run_cli(
        "run",
        SCENARIO,
        "--out",
        out,
        "--no-progress",
        "--set",
        "coupling.backend=inprocess",
        "--set",
        "simulation.duration_s=300",
        "--set",
        "simulation.transient_s=100",
        "--set",
        "simulation.figure_eights=3",
        "--set",
        "output.plots=false",
    )
    assert code == 0, err
    bond = json.loads((out / "summary.json").read_text())["power_bond"]
    assert bond["duration_s"] == pytest.approx(300.0)
    assert abs(bond["energy_residual_J"]) < 1e-2 * bond["interface_work_abs_J"]


def test_observed_order_fit_uses_the_asymptotic_range():
    h = np.array([0.32, 0.16, 0.08, 0.04, 0.02, 0.01])
    e = 3.0 * h**2
    e[0] *= 10  # pre-asymptotic at the largest step
    o = observed_order(h, e, min_step_s=0.02)
    assert o["order"] == pytest.approx(2.0)
    assert o["range_s"] == [0.02, 0.04, 0.08, 0.16]
    assert observed_order(h[:1], e[:1])["order"] is None


def test_parse_steps_checks_multiples():
    assert parse_steps("0.02, 0.1,0.05", 0.01) == (0.1, 0.05, 0.02)
    for bad, msg in (("0.025", "integer multiple"), ("-0.1", "positive"), ("x", "number")):
        with pytest.raises(UserError, match=msg):
            parse_steps(bad, 0.01)


def test_convergence_command_writes_json_and_plot(run_cli, tmp_path):
    out = tmp_path / "conv"
    code, stdout, stderr = run_cli(
        "convergence",
        SCENARIO,
        "--out",
        out,
        "--steps",
        "0.08,0.04",
        "--schemes",
        "jacobi_zoh,gauss_seidel_linear",
        "--duration",
        "40",
        "--workers",
        "1",
        "--stability",
        "--stability-max",
        "0.32",
    )
    assert code == 0, stderr
    data = json.loads((out / "convergence.json").read_text())
    assert set(data["schemes"]) == {"jacobi_zoh", "gauss_seidel_linear"}
    assert data["schemes"]["jacobi_zoh"]["steps_s"] == [0.08, 0.04]
    assert data["stability"]["jacobi_zoh"]["limit_s"] == pytest.approx(0.32)
    assert "gauss_seidel_linear" in data["stability"]
    assert data["command"].startswith("awe-cosim convergence")
    assert (out / "convergence.png").stat().st_size > 10_000
    report = (out / "convergence.md").read_text()
    assert "Produced by `awe-cosim convergence" in report and "| `jacobi_zoh` |" in report
    assert "wall time" in stdout


@pytest.mark.parametrize(
    ("steps", "message"),
    [
        ("0.1,0.025", "0.025 s is not an integer multiple of the internal step 0.01 s"),
        ("0.1,0", "must be positive"),
        ("-0.05", "must be positive"),
        ("abc", "is not a number"),
    ],
)
def test_bad_steps_exit_2_with_one_line(run_cli, tmp_path, steps, message):
    code, _, stderr = run_cli("convergence", SCENARIO, "--out", tmp_path / "x", "--steps", steps)
    assert code == 2
    assert len(stderr.strip().splitlines()) == 1 and message in stderr
    assert not (tmp_path / "x").exists()


def test_unknown_scheme_exits_2(run_cli, tmp_path):
    code, _, stderr = run_cli(
        "convergence", SCENARIO, "--out", tmp_path / "x", "--schemes", "jacobi_cubic"
    )
    assert code == 2 and "unknown" in stderr


def test_fmu_backend_without_the_fmu_layer_exits_2(run_cli, tmp_path):
    import importlib.util

    if importlib.util.find_spec("orchestrator.interop.fmu_build") is not None:
        pytest.skip("the FMU layer is installed")
    code, _, stderr = run_cli("convergence", SCENARIO, "--out", tmp_path / "x", "--backend", "fmu")
    assert code == 2 and "--backend inprocess" in stderr
    assert len(stderr.strip().splitlines()) == 1
