"""The C host (tests/host/host.c, no Python) runs the native FMUs with no environment
variables at all, and their results equal the Python units' (fixed inputs)."""

from __future__ import annotations

import numpy as np
import pytest
from test_c_host import host, pytestmark, run_host  # noqa: F401  (the fixture and marks)

from kite_unit import ports as kp
from kite_unit.unit import KiteUnit
from orchestrator.interop.native_build import build_native_fmu
from platform_unit.cummins import CumminsModel


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("native_host")
    return {n: build_native_fmu(n, d) for n in ("AWEKite", "SparPlatform")}


def test_c_host_runs_the_native_kite_without_environment(fmus, host):  # noqa: F811
    names = ["kite.theta", "kite.phi", "tether_force.magnitude", "kite.figure_eights"]
    rows = run_host(host, fmus["AWEKite"], 0.05, 1200, {}, names, env={})
    unit = KiteUnit()
    e = tuple(p.start for p in kp.INPUTS[:3])
    unit.reset(e)
    want = np.array([unit.step(0.05, e).copy() for _ in range(1200)])
    cols = [kp.OUTPUT_INDEX[n] for n in names]
    np.testing.assert_allclose(rows[1:, 1:], want[:, cols], rtol=1e-9, atol=1e-12)
    assert rows[:, 2].min() < 0.0 < rows[:, 2].max()  # it crossed the wind window


def test_c_host_runs_the_native_platform_without_environment(fmus, host):  # noqa: F811
    force = (1e5, 2e4, 5e4)
    sets = {"tether_force.x": force[0], "tether_force.y": force[1], "tether_force.z": force[2]}
    sets["simulation.duration_s"] = 60.0
    names = ["platform.surge", "platform.pitch", "wave.elevation"]
    rows = run_host(host, fmus["SparPlatform"], 0.1, 300, sets, names, env={})
    model = CumminsModel()
    want = []
    for _ in range(300):
        out = model.step(0.1, force)
        want.append([out.nu[0], out.nu[4], out.wave_elevation])
    want = np.array(want)
    scale = np.abs(want).max(axis=0)
    assert np.all(np.abs(rows[1:, 1:] - want) <= 1e-9 * scale)
    assert want[-1, 0] > 0.0  # pulled downwind
