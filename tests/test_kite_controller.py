"""Flight controller and path planners: conventions, switching, steering sign, Delta_phi*."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kite_unit import dynamics as dyn
from kite_unit.parameters import ControllerParameters, KiteParameters, PlannerParameters
from kite_unit.unit import COLUMN_INDEX, KiteUnit


def kite_state(theta, phi, gamma, speed=30.0, r=900.0):
    """Kite state at (theta, phi) moving with course gamma (0 = up, +pi/2 = +phi)."""
    st, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    e_r = np.array([ct * cp, ct * sp, st])
    e_th = np.array([-st * cp, -st * sp, ct])
    e_ph = np.array([-sp, cp, 0.0])
    return np.concatenate([r * e_r, speed * (math.cos(gamma) * e_th + math.sin(gamma) * e_ph)])


@pytest.mark.parametrize("gamma", [0.0, math.pi / 2, -math.pi / 2, 2.5, -2.5, math.pi])
def test_velocity_angle_convention(gamma):
    x = kite_state(0.6, 0.3, gamma)
    g = dyn.velocity_angle(tuple(x[:3]), tuple(x[3:]))
    assert dyn.wrap_angle(g - gamma) == pytest.approx(0.0, abs=1e-12)


def test_velocity_angle_matches_rate_definition():
    """gamma = atan2(phi_dot cos(theta), theta_dot) with rates from the spherical state."""
    x = kite_state(0.7, -0.2, 2.2)
    _, theta, _, _, th_d, ph_d = dyn.spherical_state(tuple(x[:3]), tuple(x[3:]))
    g = dyn.velocity_angle(tuple(x[:3]), tuple(x[3:]))
    assert g == pytest.approx(math.atan2(ph_d * math.cos(theta), th_d), abs=1e-12)


@pytest.mark.parametrize(
    ("a", "expected"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (1.5 * math.pi, -0.5 * math.pi),
        (-1.5 * math.pi, 0.5 * math.pi),
        (7.0, 7.0 - 2 * math.pi),
    ],
)
def test_wrap_angle_to_half_open_interval(a, expected):
    assert dyn.wrap_angle(a) == pytest.approx(expected, abs=1e-12)
    assert -math.pi < dyn.wrap_angle(a) <= math.pi


def _unit(**planner):
    u = KiteUnit(KiteParameters(), ControllerParameters(), PlannerParameters(**planner))
    u.reset((0.0, 0.0, 0.0))
    return u


def _sample(u, x, t=0.0):
    u.x[:] = x
    dyn.controller_sample(u.x, u.ctrl, t, u.constants)
    return u.ctrl


def test_gamma_ref_points_towards_the_active_target():
    u = _unit()
    # Target P+ = (0.6, 0.4); kite at (0.6, 0.0): target straight towards +phi.
    ctrl = _sample(u, kite_state(0.6, 0.0, 0.0))
    assert ctrl[dyn.C_TARGET] == 1.0
    assert ctrl[dyn.C_GAMMA_REF] == pytest.approx(math.pi / 2)
    # Kite right below P+: target straight up.
    ctrl = _sample(u, kite_state(0.3, 0.4 - 1e-9, 0.0))
    assert ctrl[dyn.C_GAMMA_REF] == pytest.approx(0.0, abs=1e-6)


def test_target_switching_algorithm_1():
    u = _unit()
    u.ctrl[dyn.C_TARGET] = 1.0
    assert _sample(u, kite_state(0.6, 0.1, 1.0))[dyn.C_TARGET] == 1.0  # inside: keep
    assert _sample(u, kite_state(0.6, 0.41, 1.0))[dyn.C_TARGET] == -1.0  # phi > phi+: P-
    assert _sample(u, kite_state(0.6, 0.0, -1.0))[dyn.C_TARGET] == -1.0  # inside: keep
    assert _sample(u, kite_state(0.6, -0.41, -1.0))[dyn.C_TARGET] == 1.0  # phi < phi-: P+


def test_positive_course_error_turns_towards_larger_gamma():
    """Closed check of the steering sign through the dynamics."""
    u = _unit()
    x = kite_state(0.6, 0.0, 1.2, speed=35.0, r=905.0)
    u.ctrl[dyn.C_TARGET] = 1.0
    ctrl = _sample(u, x)  # gamma_ref = pi/2 > gamma = 1.2: positive error
    assert ctrl[dyn.C_GAMMA_REF] - ctrl[dyn.C_GAMMA] > 0
    delta = ctrl[dyn.C_DELTA]
    g0 = dyn.velocity_angle(tuple(u.x[:3]), tuple(u.x[3:]))
    ref = u.x.copy()
    for _ in range(100):
        dyn.rk4_step(u.x, 0.01, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), delta, u.constants)
        dyn.rk4_step(ref, 0.01, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, u.constants)
    g1 = dyn.velocity_angle(tuple(u.x[:3]), tuple(u.x[3:]))
    g_ref = dyn.velocity_angle(tuple(ref[:3]), tuple(ref[3:]))
    assert g1 - g0 > g_ref - g0  # steered turns further towards larger gamma than unsteered


def test_steering_saturates():
    u = _unit()
    ctrl = _sample(u, kite_state(0.6, 0.0, -1.5))  # error of about 3 rad
    assert abs(ctrl[dyn.C_DELTA]) == pytest.approx(ControllerParameters().steering_limit_m)


def test_up_loop_rule_only_when_above_the_target():
    """Switching to P- above it with a 'down' shortest error: the rule turns up."""
    for rule, expected_sign in (("up_loop", -1.0), ("shortest", +1.0)):
        u = KiteUnit(controller=ControllerParameters(turn_direction=rule))
        u.reset((0.0, 0.0, 0.0))
        u.ctrl[dyn.C_TARGET] = 1.0
        # Above P- = (0.6, -0.4), moving towards +phi slightly upwards (gamma = 1.4): the
        # shortest way to gamma_ref (about -1.9) is through +-pi (down), the up-loop way
        # through 0 (a negative error, positive delta by the steering sign).
        ctrl = _sample(u, kite_state(0.75, 0.45, 1.4))
        assert ctrl[dyn.C_TARGET] == -1.0
        error_sign = -np.sign(ctrl[dyn.C_DELTA])  # delta = -K error
        assert error_sign == expected_sign


def test_delta_phi_star_formula():
    pl = PlannerParameters(name="frequency_targeting", span_min_rad=0.01, span_max_rad=3.0)
    u = KiteUnit(planner=pl)
    c = u.constants
    v_bar, L = 30.0, 1100.0
    expected = v_bar / (2 * 0.0305 * L) - math.asin(2 * 120.0 / L + math.sin(0.6)) + 0.6
    assert dyn.frequency_targeting_span(v_bar, L, c) == pytest.approx(expected, rel=1e-12)
    # the derivation: path 2 (Delta_theta + Delta_phi) L equals v_bar / f*
    d_theta = math.asin(2 * 120.0 / L + math.sin(0.6)) - 0.6
    assert 2 * (d_theta + expected) * L == pytest.approx(v_bar / 0.0305, rel=1e-12)
    # clamping
    u2 = KiteUnit(planner=PlannerParameters(name="frequency_targeting"))
    assert dyn.frequency_targeting_span(1e3, L, u2.constants) == 0.8
    assert dyn.frequency_targeting_span(0.1, L, u2.constants) == 0.1


def test_planner_targets_follow_the_span():
    u = _unit(name="frequency_targeting", frequency_feedback_gain=0.0)
    ctrl = _sample(u, kite_state(0.6, 0.0, 1.0))
    span = dyn.frequency_targeting_span(ctrl[dyn.C_V_BAR], 900.0, u.constants)
    assert ctrl[dyn.C_SPAN] == pytest.approx(span)
    assert ctrl[dyn.C_PH_PLUS] == pytest.approx(span / 2)
    assert ctrl[dyn.C_PH_MINUS] == pytest.approx(-span / 2)
    assert ctrl[dyn.C_TH_PLUS] == ctrl[dyn.C_TH_MINUS] == 0.6


def test_online_mean_speed_is_the_mean_over_the_last_figure_eight():
    unit = KiteUnit(
        KiteParameters(tether_length_m=900.0),
        ControllerParameters(),
        PlannerParameters(name="frequency_targeting"),
    )
    e = (0.0, 0.0, 7.8475)
    unit.reset(e)
    rec = unit.run_recorded(round(600 / 0.05), 0.05, e)  # records at the controller rate
    col = {k: rec[:, i] for k, i in COLUMN_INDEX.items()}
    phi, t = col["phi_rad"], col["t_s"]
    # samples are taken at the start of internal steps; the records are at the same instants
    up = np.flatnonzero((phi[:-2] < 0) & (phi[1:-1] >= 0)) + 1
    a, b = up[-2], up[-1]
    # the controller sampled the state *before* the recorded one at the same time stamp
    mean_speed = rec[a - 1 : b - 1, COLUMN_INDEX["speed_m_s"]].mean()
    assert col["mean_speed_m_s"][-1] == pytest.approx(mean_speed, rel=1e-3)
    assert col["figure_eights"][-1] == len(up) - 1
    assert t[-1] == pytest.approx(600.0)
