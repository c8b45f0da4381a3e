"""The native (C) FMUs against the reference implementation, the Python units.

Each native FMU is driven through fmpy with the inputs its Python unit received in a
coupled run of the Python units (kite_unit.KiteUnit and platform_unit.CumminsModel,
Gauss-Seidel at the scenario's step, platform first); every output of the FMU must equal
the unit's within 1e-9 of that output's scale (its largest magnitude over the run, so
that a value crossing zero is compared with the size of its swing). Wave A and wave B,
both planners. The 600 s coupled runs (summary metrics within 1e-6) are slow-marked.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest

from kite_unit import ports as kp
from kite_unit.unit import KiteUnit
from orchestrator.interop.fmu_build import builtin_parameters
from orchestrator.interop.native_build import build_native_fmu
from orchestrator.scenario.model import load_scenario
from platform_unit import ports as pp
from platform_unit.cummins import CumminsModel

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {"wave_a": ROOT / "scenarios/wave_a_L900.yaml", "wave_b": ROOT / "scenarios/wave_b_L900.yaml"}
PLANNERS = ("baseline", "frequency_targeting")
RTOL_60S = 1e-9


def scenario(wave: str, planner: str = "baseline"):
    return load_scenario(SCENARIOS[wave], [f"planner.name={planner}"])


@pytest.fixture(scope="module")
def native_fmus(tmp_path_factory):
    """Native FMUs for each wave scenario (the platform's build-fixed parameters differ
    from the defaults: internal step 0.01 s)."""
    out = {}
    for wave in SCENARIOS:
        d = tmp_path_factory.mktemp(f"native_{wave}")
        sc = scenario(wave)
        out[wave] = {
            "AWEKite": build_native_fmu("AWEKite", d),
            "SparPlatform": build_native_fmu("SparPlatform", d, scenario=sc),
        }
    return out


class Fmu:
    """A native FMU stepped through fmpy's FMU2Slave."""

    def __init__(self, path: Path, parameters: dict, start_inputs: dict | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="native",
        )
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        for name, value in {**parameters, **(start_inputs or {})}.items():
            self.set(name, value)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, name, value):
        t, vr = self.types[name], [self.vr[name]]
        if t == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif t == "Integer":
            self.fmu.setInteger(vr, [int(value)])
        elif t == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        else:
            self.fmu.setString(vr, [str(value)])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def python_coupled_run(sc, duration_s: float):
    """The Python units coupled (Gauss-Seidel, platform first) at the scenario's step:
    the inputs and outputs of each unit at every step."""
    h = sc.coupling.step_s
    kite = KiteUnit(sc.kite, sc.controller, sc.planner)
    plat = CumminsModel(sc.platform, sc.waves, duration_s=duration_s)
    exit_state = plat.exit_state.copy()
    kite.reset(exit_state[:3], exit_state[3:])
    force = np.array(kite.tether_force(exit_state[:3])[1:])
    rec = {"kite_in": [], "kite_out": [], "plat_in": [], "plat_out": []}
    for _ in range(round(duration_s / h)):
        rec["plat_in"].append(force.copy())
        out = plat.step(h, force)
        row = [*plat.exit_state, *out.nu, *out.nu_dot, out.wave_elevation, *out.excitation]
        rec["plat_out"].append(row)
        exit_state = plat.exit_state.copy()
        rec["kite_in"].append(exit_state.copy())
        # the exit point at the step start and its velocity over the step
        e0 = exit_state[:3] - exit_state[3:] * h
        krow = kite.step(h, e0, exit_state[3:]).copy()
        rec["kite_out"].append(krow)
        force = np.array(kite.tether_force(exit_state[:3])[1:])
    return {k: np.array(v) for k, v in rec.items()}, h


def within_scale(got: np.ndarray, want: np.ndarray, rtol: float, names, units) -> None:
    """Every column of ``got`` equals ``want`` within ``rtol`` of that column's scale: its
    largest magnitude, at least 1e-3 of the largest of the columns with its unit (a
    quantity that is zero by symmetry, the yaw excitation of an axisymmetric hull, is
    rounding noise of the size of its siblings' rounding)."""
    scale = np.max(np.abs(want), axis=0)
    for u in set(units):
        cols = [i for i, v in enumerate(units) if v == u]
        scale[cols] = np.maximum(scale[cols], 1e-3 * scale[cols].max())
    scale = np.where(scale > 0, scale, 1.0)
    err = np.abs(got - want) / scale
    worst = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() <= rtol, (
        f"{names[worst[1]]} differs by {err.max():.3g} of its scale at step {worst[0]}"
    )


@pytest.mark.parametrize("wave", list(SCENARIOS))
@pytest.mark.parametrize("planner", PLANNERS)
def test_native_fmus_equal_python_units_60s(native_fmus, wave, planner):
    """60 s: every output of both native FMUs within 1e-9 of the Python units'."""
    sc = scenario(wave, planner)
    duration = 60.0
    rec, h = python_coupled_run(sc, duration)
    n = rec["kite_in"].shape[0]

    plat = Fmu(native_fmus[wave]["SparPlatform"], builtin_parameters("platform", sc, duration))
    vr_force = [plat.vr[p] for p in pp.TETHER_FORCE_PORTS]
    out_names = [p.name for p in pp.FMU_OUTPUTS]
    vr_out = [plat.vr[p] for p in out_names]
    got = np.empty((n, len(vr_out)))
    for k in range(n):
        plat.fmu.setReal(vr_force, list(rec["plat_in"][k]))
        plat.fmu.doStep(k * h, h)
        got[k] = plat.fmu.getReal(vr_out)
    plat.close()
    within_scale(got, rec["plat_out"], RTOL_60S, out_names, [p.unit for p in pp.FMU_OUTPUTS])

    ref0 = CumminsModel(sc.platform, sc.waves, duration_s=duration).exit_state
    e_start = {name: ref0[i] for i, name in enumerate(kp.EXIT_POINT_PORTS)}
    kite = Fmu(native_fmus[wave]["AWEKite"], builtin_parameters("kite", sc, duration), e_start)
    vr_in = [kite.vr[p] for p in kp.EXIT_POINT_PORTS]
    names = [p.name for p in kp.OUTPUTS]
    vr_kout = [kite.vr[p] for p in names]
    got = np.empty((n, len(names)))
    for k in range(n):
        e = rec["kite_in"][k]
        kite.fmu.setReal(vr_in, [*(e[:3] - e[3:] * h), *e[3:]])
        kite.fmu.doStep(k * h, h)
        got[k] = kite.fmu.getReal(vr_kout)
    kite.close()
    # the step's outputs are those at the exit point at the step end, as the unit's row
    within_scale(got, rec["kite_out"], RTOL_60S, names, [p.unit for p in kp.OUTPUTS])
    # the kite flew figure-eights (the comparison covers switching targets)
    assert np.ptp(rec["kite_out"][:, kp.COLUMN_INDEX["active_target"]]) == 2.0
