"""The MoorDyn mooring unit (platform_unit.moordyn_mooring) against MoorPy and the linear model.

The default tests use the unit's default discretisation (8 segments per line, 2.5 ms); its
error against the converged lines (32 segments) is below 0.5 % in the static force and
1 % in the surge stiffness and period (docs/platform.md, the MoorDyn mooring unit), well
inside the tolerances here.
"""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

pytest.importorskip("moordyn")

from platform_unit.database import load_database
from platform_unit.frf import interpolated_coefficients
from platform_unit.moordyn_mooring import (
    MoorDynMooring,
    MoorDynSettings,
    MooringDesign,
    segment_crossing_time,
    static_force,
    static_offset,
    surge_free_decay,
    upward_crossings,
)
from platform_unit.ports import column_name

#: The steady pull of the checks: about the kite's mean tether force, horizontal [N].
PULL_N = 200e3


@pytest.fixture(scope="module")
def db():
    return load_database()


@pytest.fixture(scope="module")
def design(db):
    return MooringDesign.from_database(db)


@pytest.fixture(scope="module")
def eq_force(design):
    return static_force(design, np.zeros(6))


@pytest.fixture(scope="module")
def moorpy_system(db, design):
    pytest.importorskip("moorpy")
    from platform_unit.build_db import BuildSettings, _mooring_system

    fields = BuildSettings.__dataclass_fields__
    s = BuildSettings(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in db.settings.items() if k in fields}
    )
    ms, body = _mooring_system(s, design.line_length_m)
    return ms, body, s


def _moorpy_force(moorpy_system, q):
    ms, body, s = moorpy_system
    body.setPosition([q[0], q[1], s.cog_z_fs + q[2], *q[3:]])
    ms.solveEquilibrium()
    return np.asarray(body.getForces(lines_only=True), dtype=float)


def test_design_is_moorpys_line_type_and_geometry(moorpy_system, design):
    ms, _body, _s = moorpy_system
    lt = ms.lineTypes["chain"]
    assert design.volume_diameter_m == pytest.approx(lt["d_vol"], rel=1e-12)
    assert design.mass_per_length_kg_m == pytest.approx(lt["m"], rel=1e-12)
    assert design.axial_stiffness_n == pytest.approx(lt["EA"], rel=1e-12)
    # the drag coefficients MoorDyn gets (on the volume diameter) are MoorPy's
    text = design.input_file(MoorDynSettings())
    row = next(ln for ln in text.splitlines() if ln.startswith("chain ")).split()
    assert float(row[6]) == pytest.approx(lt["Cd"], rel=1e-3)
    assert float(row[7]) == pytest.approx(lt["Ca"], rel=1e-12)
    assert float(row[8]) == pytest.approx(lt["CdAx"], rel=1e-3)
    assert float(row[9]) == pytest.approx(lt["CaAx"], rel=1e-12)
    points = np.array([p.r for p in ms.pointList])
    np.testing.assert_allclose(points[0::2], design.anchors(), atol=1e-9)
    cog = np.array([0.0, 0.0, design.cog_z_m])
    np.testing.assert_allclose(points[1::2], design.fairleads() + cog, atol=1e-9)


def test_creating_the_system_survives_any_heap_layout():
    """MoorDyn 2.7 reads past its list of input lines unless a dashed line closes the
    file; with scipy.sparse loaded first that crashed the process (SIGSEGV)."""
    code = textwrap.dedent(
        """
        import scipy.sparse  # noqa: F401
        import numpy as np
        from platform_unit.database import load_database
        from platform_unit.moordyn_mooring import MoorDynMooring, MooringDesign
        with MoorDynMooring(MooringDesign.from_database(load_database())) as u:
            u.start()
            u.step(0.0, 0.05, np.zeros(6), np.zeros(6))
        print("ok")
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "ok"


def test_library_output_never_reaches_stdout_and_stdout_is_restored(capfd, design):
    print("before", flush=True)
    with MoorDynMooring(design) as unit:
        unit.start()
        for k in range(4):
            unit.step(0.05 * k, 0.05, np.zeros(6), np.zeros(6))
        print("between", flush=True)
    print("after", flush=True)
    out, _err = capfd.readouterr()
    assert out == "before\nbetween\nafter\n"


def test_still_water_vertical_load_matches_moorpys(db, eq_force):
    # the lines' static load that the platform's equilibrium mass was solved with
    assert -eq_force[2] == pytest.approx(db.settings["design"]["vertical_line_load_n"], rel=0.01)
    np.testing.assert_allclose(eq_force[[0, 1, 3, 4, 5]], 0.0, atol=1.0)


def test_surge_stiffness_at_small_offset_is_the_linear_models(db, design, eq_force):
    dx = 0.25
    fp = static_force(design, np.array([dx, 0, 0, 0, 0, 0]))
    fm = static_force(design, np.array([-dx, 0, 0, 0, 0, 0]))
    k11 = -(fp[0] - fm[0]) / (2 * dx)
    k51 = -(fp[4] - fm[4]) / (2 * dx)
    assert k11 == pytest.approx(db.mooring_stiffness[0, 0], rel=0.05)
    assert k51 == pytest.approx(db.mooring_stiffness[4, 0], rel=0.05)


@pytest.mark.parametrize(("dof", "coupled"), [(3, 1), (4, 0), (5, None)])
def test_rotations_restore_as_the_linear_models(db, design, eq_force, dof, coupled):
    """Roll, pitch and yaw: MoorDyn's angle convention is the platform's."""
    q = np.zeros(6)
    q[dof] = 0.02
    f = static_force(design, q) - eq_force
    k = db.mooring_stiffness
    assert -f[dof] / q[dof] == pytest.approx(k[dof, dof], rel=0.05)
    if coupled is not None:
        assert -f[coupled] / q[dof] == pytest.approx(k[coupled, dof], rel=0.05)


def test_static_offset_under_a_steady_pull_matches_moorpy(db, design, eq_force, moorpy_system):
    ms, _body, _s = moorpy_system
    exit_point = np.asarray(db.settings["exit_point_m"], dtype=float)
    pull = np.array([PULL_N, 0.0, 0.0])
    kh = db.hydrostatic_stiffness
    f0 = _moorpy_force(moorpy_system, np.zeros(6))
    q_mp = static_offset(
        lambda q: _moorpy_force(moorpy_system, q) - f0, kh, db.mooring_stiffness, pull, exit_point
    )
    # MoorDyn from MoorPy's equilibrium and tangent stiffness (fewer costly evaluations;
    # the converged answer does not depend on the start)
    _moorpy_force(moorpy_system, q_mp)
    k_tangent = np.asarray(ms.getCoupledStiffnessA(lines_only=True), dtype=float)
    q_md = static_offset(
        lambda q: static_force(design, q) - eq_force,
        kh,
        k_tangent,
        pull,
        exit_point,
        start=q_mp,
    )
    assert q_md[0] == pytest.approx(q_mp[0], rel=0.05)
    assert q_md[4] == pytest.approx(q_mp[4], rel=0.05)
    assert q_md[2] == pytest.approx(q_mp[2], rel=0.05)
    # the catenary hardens: the offset is well below the linear model's F / K
    assert q_md[0] < 0.6 * PULL_N / db.mooring_stiffness[0, 0]


def _linear_surge(db):
    """Undamped surge period of the linear model: hull mass plus added mass at the
    natural frequency, K_m[0, 0] (no hydrostatic surge stiffness) [s], and the mass."""
    k, m = db.mooring_stiffness[0, 0], db.mass_matrix[0, 0]
    w = math.sqrt(k / m)
    for _ in range(30):
        a = interpolated_coefficients(db, np.array([w]))[0][0, 0, 0]
        w = math.sqrt(k / (m + a))
    return 2 * math.pi / w, m + a


def test_surge_free_decay_period_is_the_linear_models(db, design):
    """Tolerance 3 %: MoorDyn adds the lines' inertia (at most their 15 t, +0.6 % of the
    period), their drag (a damping ratio near 1 %, which lengthens the period by 0.005 %)
    and the hardening of the catenary over the 0.5 m amplitude (about -0.5 %); the
    discretisation error of 8 segments is +0.4 %."""
    t_lin, mass = _linear_surge(db)
    t, x, tensions = surge_free_decay(design, mass, 0.5, 4.5 * t_lin)
    crossings = upward_crossings(t, x)
    periods = np.diff(crossings)
    assert len(periods) >= 3
    assert periods.mean() == pytest.approx(t_lin, rel=0.03)
    peaks = [x[(t >= a) & (t < b)].max() for a, b in itertools.pairwise(crossings)]
    assert all(p1 < p0 for p0, p1 in itertools.pairwise(peaks))  # the lines' drag damps
    # fairlead tensions: at +x the platform moves away from the anchors at -x (lines 2
    # at 135 deg and 3 at 225 deg), whose lines tighten; the symmetric pairs stay equal
    far, near = np.argmax(x), np.argmin(x)
    assert tensions[far, 1] > tensions[near, 1]
    assert tensions[far, 0] < tensions[near, 0]
    np.testing.assert_allclose(tensions[:, 0], tensions[:, 3], rtol=1e-9)
    np.testing.assert_allclose(tensions[:, 1], tensions[:, 2], rtol=1e-9)


def test_fairlead_tensions_at_rest_are_moorpys(design, moorpy_system):
    ms, _body, _s = moorpy_system
    _moorpy_force(moorpy_system, np.zeros(6))
    with MoorDynMooring(design) as unit:
        unit.start()
        unit.step(0.0, 0.05, np.zeros(6), np.zeros(6))
        names = [p.name for p in unit.outputs]
        values = unit.output_values()
        tensions = unit.tensions.copy()
    assert names[-4:] == [f"mooring.tension.{i}" for i in range(1, 5)]
    np.testing.assert_array_equal(values[-4:], tensions)
    # MoorDyn's fairlead tension is that of the top segment, at its middle: below the
    # fairlead's by the wet weight of half a segment times the sine of the line's angle
    w = ms.lineTypes["chain"]["w"]
    seg = design.line_length_m / MoorDynSettings().segments
    top = np.array([ln.TB - 0.5 * w * seg * abs(ln.fB[2]) / ln.TB for ln in ms.lineList])
    np.testing.assert_allclose(tensions, top, rtol=0.01)
    np.testing.assert_allclose(values[:6], 0.0, atol=0.01 * abs(tensions[0]))


def test_ports_are_named_with_units(design):
    with MoorDynMooring(design) as unit:
        variables = unit.variables
    inputs = [v for v in variables if v[1] == "input"]
    assert [v[0] for v in inputs[:6]] == [
        "platform.surge",
        "platform.sway",
        "platform.heave",
        "platform.roll",
        "platform.pitch",
        "platform.yaw",
    ]
    assert ("mooring.moment.y", "output", "N m") in variables
    for port in unit.outputs:
        assert port.column == column_name(port.name, port.unit)
    assert ("mooring.force.x", "output", "N") in variables


@pytest.mark.parametrize("segments", [8, 16])
def test_too_long_an_internal_step_is_refused_with_the_limit(design, segments):
    """5 ms diverged at 8 segments (with heave and pitch moving the fairleads) and 16."""
    limit = 0.5 * segment_crossing_time(design, segments)
    with pytest.raises(ValueError, match=rf"dt_s = 0.005 s: .*\(segments = {segments}\)"):
        MoorDynMooring(design, MoorDynSettings(segments=segments, dt_s=0.005))
    assert limit < 0.005


def test_stepping_before_start_is_refused(design):
    with MoorDynMooring(design) as unit, pytest.raises(RuntimeError, match="start"):
        unit.step(0.0, 0.05, np.zeros(6), np.zeros(6))


def test_missing_package_is_one_line(monkeypatch, design):
    monkeypatch.setitem(sys.modules, "moordyn", None)
    with pytest.raises(ImportError) as exc:
        MoorDynMooring(design)
    assert "pip install -e '.[mooring]'" in str(exc.value)
    assert "\n" not in str(exc.value)


def test_close_removes_the_private_directory(design):
    import os

    unit = MoorDynMooring(design)
    path = unit.path
    assert os.path.exists(path)
    unit.close()
    unit.close()
    assert not os.path.exists(os.path.dirname(path))


def test_a_restored_state_steps_as_the_original(design):
    pose, vel = np.array([0.3, 0, 0, 0, 0.01, 0]), np.array([0.1, 0, 0, 0, 0.001, 0])
    with MoorDynMooring(design) as unit:
        unit.start()
        unit.step(0.0, 0.05, pose, vel)
        saved = unit.get_state()
        first = [unit.step(0.05 * k, 0.05, pose, vel).copy() for k in (1, 2)]
        tensions = unit.tensions.copy()
        unit.set_state(saved)
        np.testing.assert_array_equal(unit.force, saved[2] - unit.equilibrium_force)
        again = [unit.step(0.05 * k, 0.05, pose, vel).copy() for k in (1, 2)]
        np.testing.assert_array_equal(unit.tensions, tensions)
    np.testing.assert_array_equal(np.array(first), np.array(again))
    assert np.abs(first[1] - first[0]).max() > 0  # the steps did move the lines
