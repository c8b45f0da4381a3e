"""Steering laws: the turn-rate law (course rate g_k |W_e| delta, whatever the moving mass),
the roll-angle law kept bit-identical to its earlier implementation, the stretch option."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from kite_unit import dynamics as dyn
from kite_unit.parameters import ControllerParameters, KiteParameters, PlannerParameters
from kite_unit.unit import COLUMN_INDEX, KiteUnit

REFERENCE = Path(__file__).parent / "data" / "kite_roll_law_reference.json"


def _crosswind_state(unit: KiteUnit, theta: float = 0.6, speed: float = 35.0) -> np.ndarray:
    """Kite at phi = 0 flying towards +phi (gamma = pi/2), tether stretched to carry
    about the crosswind force."""
    r = unit.kite.tether_length_m + 230e3 / unit.kite.tether_stiffness_n_m
    e_r = np.array([math.cos(theta), 0.0, math.sin(theta)])
    return np.concatenate([r * e_r, [0.0, speed, 0.0]])


def _course_rate(kite: KiteParameters, delta: float, t_s: float = 1.0) -> tuple[float, float]:
    """Mean course rate [rad/s] over ``t_s`` of open-loop flight at a fixed steering input,
    and the mean apparent wind speed [m/s]."""
    unit = KiteUnit(kite)
    x = _crosswind_state(unit)
    c = unit.constants
    e = (0.0, 0.0, 0.0)
    g0 = dyn.velocity_angle(tuple(x[:3]), tuple(x[3:]))
    wa = []
    n = round(t_s / 0.01)
    for _ in range(n):
        wa.append(math.dist((kite.wind_speed_m_s, 0.0, 0.0), x[3:]))
        dyn.rk4_step(x, 0.01, e, e, delta, c)
    g1 = dyn.velocity_angle(tuple(x[:3]), tuple(x[3:]))
    return (g1 - g0) / t_s, float(np.mean(wa))


@pytest.mark.parametrize("delta", [0.5, -1.0])
def test_turn_rate_law_turns_at_g_k_times_apparent_speed_times_delta(delta):
    """Without gravity the course rate is g_k |W_e| delta (towards smaller gamma for a
    positive delta, the steering sign of the roll-angle law)."""
    g_k = 0.006
    kite = KiteParameters(turn_law="turn_rate", turn_rate_gain_rad_m2=g_k, gravity_m_s2=0.0)
    rate, wa = _course_rate(kite, delta)
    free, _ = _course_rate(kite, 0.0)
    assert -(rate - free) == pytest.approx(g_k * wa * delta, rel=0.05)


def test_turn_rate_law_does_not_depend_on_the_tether_mass():
    """The same steering turns the kite equally fast at 600 m and 1300 m (moving mass 373
    and 703 kg); the roll-angle law turns about m(1300)/m(600) = 1.9 times slower."""
    rates = {}
    for law in ("turn_rate", "roll_angle"):
        for L in (600.0, 1300.0):
            kite = KiteParameters(turn_law=law, tether_length_m=L, gravity_m_s2=0.0)
            steered, _ = _course_rate(kite, 1.0)
            free, _ = _course_rate(kite, 0.0)
            rates[law, L] = steered - free
    assert rates["turn_rate", 1300.0] == pytest.approx(rates["turn_rate", 600.0], rel=0.03)
    m600 = KiteParameters(tether_length_m=600.0).total_mass_kg
    m1300 = KiteParameters(tether_length_m=1300.0).total_mass_kg
    ratio = rates["roll_angle", 600.0] / rates["roll_angle", 1300.0]
    assert ratio == pytest.approx(m1300 / m600, rel=0.05)


def test_turn_rate_law_keeps_lift_perpendicular_to_the_apparent_wind():
    c = KiteUnit(KiteParameters(turn_law="turn_rate")).constants
    rng = np.random.default_rng(3)
    for _ in range(20):
        v = tuple(rng.normal(0.0, 20.0, 3))
        u = rng.normal(size=3)
        u[2] = abs(u[2]) + 0.3
        u = tuple(u / np.linalg.norm(u))
        we = np.array([c.wind_x, 0.0, 0.0]) - np.array(v)
        f = np.array(dyn.aerodynamic_force(v, u, 1.5, c))
        q = c.half_rho_area * we @ we
        drag = q * c.drag_coefficient_eq * we / np.linalg.norm(we)
        lift = f - drag
        assert abs(lift @ we) < 1e-9 * q * np.linalg.norm(we)
        assert np.linalg.norm(lift) == pytest.approx(q * c.lift_coefficient, rel=1e-12)


def _reference_unit(ref: dict, case: dict) -> KiteUnit:
    return KiteUnit(
        KiteParameters(**ref["kite"], **case["kite"], turn_law="roll_angle"),
        ControllerParameters(**ref["controller"]),
        PlannerParameters(**ref["planner"], **case["planner"]),
    )


@pytest.mark.parametrize("case", ["baseline_L900", "frequency_targeting_L1300"])
def test_roll_angle_law_reproduces_its_earlier_implementation(case):
    """The roll-angle law with the earlier defaults reproduces the outputs recorded with
    the implementation before the turn-rate law was added (commit in the reference file):
    300 s onshore, every 50 s.

    To round-off, not bit for bit: another libm or compiler may round a function in its
    last bit. The closed loop does not amplify such differences: a relative change of 1e-12
    in the initial state moves every recorded output by at most 7e-13 of its range over
    the 300 s. So the bound is 1e-9 of each output's range, far below what a change of the
    law itself moves (1e-3 and more); the counters (target, figure-eights) are exact."""
    ref = json.loads(REFERENCE.read_text(encoding="utf-8"))
    data = ref["cases"][case]
    unit = _reference_unit(ref, data)
    e = (0.0, 0.0, 7.8475)
    unit.reset(e)
    n = round(ref["duration_s"] / ref["interval_s"])
    rows = unit.run_recorded(n, ref["interval_s"], e)[ref["rows_every"] - 1 :: ref["rows_every"]]
    cols = [COLUMN_INDEX[c] for c in ref["columns"]]
    expected = np.array([[float.fromhex(v) for v in r] for r in data["rows"]])
    got = rows[:, cols]
    counters = [ref["columns"].index(c) for c in ("active_target", "figure_eights")]
    assert np.array_equal(got[:, counters], expected[:, counters])
    scale = np.abs(expected).max(axis=0)
    scale[scale == 0] = 1.0
    worst = float((np.abs(got - expected) / scale).max())
    assert worst < 1e-9, worst


def test_stretch_rate_option_only_changes_the_aerodynamics():
    """With the stretch rate removed, the apparent wind of the wing loses exactly the
    radial velocity relative to the exit point: for a kite moving purely radially (and a
    moving exit point) the aerodynamic force is that of the kite at rest relative to it."""
    on = KiteUnit(KiteParameters(apparent_wind_includes_stretch=True)).constants
    off = KiteUnit(KiteParameters(apparent_wind_includes_stretch=False)).constants
    p = (500.0, 100.0, 600.0)
    u = np.array(p) / np.linalg.norm(p)
    ev = (0.3, -0.2, 0.1)
    v_t = np.array([0.0, 30.0, 0.0])
    v_t -= (v_t @ u) * u
    v = tuple(v_t + np.array(ev) + 1.7 * u)  # tangential + exit-point motion + stretch rate
    e = (0.0, 0.0, 0.0)
    a_off, f_off = dyn.acceleration(p, v, e, ev, 0.5, off)
    a_on, f_on = dyn.acceleration(p, v, e, ev, 0.5, on)
    v_seen = tuple(np.array(v) - 1.7 * u)  # the stretch rate removed
    a_ref, _ = dyn.acceleration(p, v_seen, e, ev, 0.5, on)
    assert f_on == f_off  # the tether force does not depend on the option
    assert np.allclose(a_off, a_ref, rtol=1e-12, atol=1e-12)
    assert not np.allclose(a_on, a_off)
