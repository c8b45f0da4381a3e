"""Compiled kernel of the kite unit: forces, RK4 integration, flight controller, planners.

This is the one implementation of the kite physics of docs/model.md, kite unit (compiled with
numba; set ``NUMBA_DISABLE_JIT=1`` to run it as plain Python for debugging):

* Newton's law in inertial Cartesian coordinates, ``m p_ddot = F_grav + F_aer + F_tether``
  (docs/model.md, equations of motion; no apparent forces, no singularity at theta = 90 deg),
  with m = m_K + rho_t pi d_t^2 L / 8.
* Elastic tether ``F_t = max(0, k(L) (|p - P_WK| - L))``, ``k(L) = F_break / (eps L)``.
* Vector-form aerodynamics (docs/model.md, aerodynamics), tether drag lumped on the kite,
  with one of two steering laws: the roll-angle law ``psi = arcsin(delta / d_s)`` (a fixed
  side force per metre of steering, so the turn slows as the lumped tether mass grows), or the
  turn-rate law of the cited soft-kite controller literature, in which the steering
  turns the kite's course at ``g_k |W_e| delta`` whatever mass it pulls (the roll angle is
  the one that produces that turn; gravity and the other forces act through Newton's law
  as before).
* The discrete-time hierarchical controller (docs/model.md, flight controller) and the
  ``baseline`` and ``frequency_targeting`` planners (docs/model.md, path planners), sampled
  every ``T_s``.

Vectors are passed as 3-tuples of floats so that the compiled code allocates nothing in
the inner loop. Time is an integer count of nanoseconds (``clock``), never accumulated
from floats. The mutable state lives in three small arrays (``x``, ``ctrl``, ``clock``)
owned by :class:`kite_unit.unit.KiteUnit`, which makes saving and restoring the full
state a copy of three arrays.
"""

from __future__ import annotations

import math
from collections import namedtuple

from kite_unit._jit import njit

#: Packed constants of the kernel (all floats; built by ``KiteUnit`` from the parameters).
KiteConstants = namedtuple(
    "KiteConstants",
    [
        "mass",  # total moving mass m [kg]
        "gravity",  # g [m/s^2]
        "half_rho_area",  # 0.5 rho A [kg/m]
        "lift_coefficient",  # C_L [-]
        "drag_coefficient_eq",  # C_D,eq [-]
        "wind_x",  # W [m/s] (inertial)
        "wind_y",
        "wind_z",
        "stiffness",  # k(L) [N/m]
        "length",  # L [m]
        "steering_span",  # d_s [m]
        "breaking_load",  # F_break [N]
        "gain",  # K_gamma [m/rad]
        "steering_limit",  # delta_max [m]
        "frequency_targeting",  # 0.0 baseline, 1.0 frequency targeting
        "theta_minus",  # baseline P- [rad]
        "phi_minus",
        "theta_plus",  # baseline P+ [rad]
        "phi_plus",
        "target_frequency",  # f* [Hz]
        "turning_radius",  # R [m]
        "span_min",  # clamp of Delta_phi* [rad]
        "span_max",
        "up_loop_turns",  # 1.0: enforce up-loop turns after a target switch; 0.0: shortest
        "frequency_feedback_gain",  # per-cycle correction gain of the span [-] (0 = paper law)
        "turn_rate_law",  # 0.0: roll angle psi = arcsin(delta/d_s); 1.0: turn-rate law
        "turn_rate_gain",  # g_k of the turn-rate law, course rate = g_k |v_a| delta [rad/m^2]
        "stretch_in_apparent_wind",  # 1.0: the wing sees the tether stretch rate; 0.0: not
    ],
)

# Steering sign. With the transversal axis e_t (docs/model.md), a positive roll angle psi
# tilts the lift towards e_r x e_v, i.e. towards the course gamma - 90 deg: a positive
# delta turns the kite towards *smaller* gamma. A positive course error (gamma_ref > gamma)
# must therefore give a negative delta (tested in tests/test_kite_controller.py).
STEERING_SIGN = -1.0

# Indices of the controller/planner state array ``ctrl``.
C_DELTA = 0  # steering input delta [m], held between samples
C_TARGET = 1  # active target: +1.0 = P+, -1.0 = P-
C_GAMMA = 2  # last measured velocity angle gamma [rad]
C_GAMMA_REF = 3  # last reference gamma_ref [rad]
C_PHI_PREV = 4  # azimuth at the previous sample [rad] (NaN before the first)
C_T_CROSS = 5  # time of the last azimuth zero up-crossing [s] (-1: none yet)
C_SPEED_SUM = 6  # sum of sampled speeds since the last up-crossing [m/s]
C_SPEED_COUNT = 7  # number of those samples
C_V_BAR = 8  # mean kite speed over the last completed figure-eight [m/s]
C_SPAN = 9  # current azimuth span Delta_phi between the targets [rad]
C_N_EIGHTS = 10  # completed figure-eights (up-crossing to up-crossing)
C_TH_MINUS = 11  # current target P- (theta, phi) [rad]
C_PH_MINUS = 12
C_TH_PLUS = 13  # current target P+ (theta, phi) [rad]
C_PH_PLUS = 14
C_F_LAST = 15  # frequency of the last completed figure-eight [Hz]
C_F_MAX = 16  # largest tether force seen [N]
C_OVERLOAD = 17  # 1.0 once the tether force exceeded the breaking load
C_TURN = 18  # turn in progress after a target switch: -1/+1 = required sign of the error, 0 none
C_SPAN_CORR = 19  # frequency_targeting: learned span correction [rad]
N_CTRL = 20

# Clock array: [time, next controller sample], integer nanoseconds.
K_TIME = 0
K_NEXT_SAMPLE = 1

# Return codes of ``advance``.
STATUS_OK = 0
STATUS_NOT_FINITE = 1
STATUS_CRASH = 2

# Columns of an output row (see OUTPUT_COLUMNS in kite_unit.unit for names and units).
N_OUT = 28


@njit(cache=True, error_model="numpy", inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, error_model="numpy", inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model="numpy", inline="always")
def _scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, error_model="numpy", inline="always")
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True, error_model="numpy", inline="always")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, error_model="numpy", inline="always")
def _norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit(cache=True, error_model="numpy", inline="always")
def _clip(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True, error_model="numpy")
def wrap_angle(a):
    """Wrap an angle to (-pi, pi] [rad]."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit(cache=True, error_model="numpy")
def tether_force(p, e, c):
    """Tether force magnitude and unit vector from the exit point to the kite.

    Parameters
    ----------
    p, e : 3-tuples
        Kite and exit-point positions [m] (inertial).
    c : KiteConstants

    Returns
    -------
    force : float
        ``max(0, k(L) (|p - e| - L))`` [N] (zero when slack).
    u : 3-tuple
        Unit vector from the exit point to the kite [-].
    """
    d = _sub(p, e)
    dist = _norm(d)
    u = _scale(1.0 / dist, d)
    stretch = dist - c.length
    force = c.stiffness * stretch if stretch > 0.0 else 0.0
    return force, u


@njit(cache=True, error_model="numpy")
def turn_rate_roll_sine(v, u, we_norm, delta, c):
    """sin(psi) of the turn-rate law: the roll angle whose side force turns the kite's
    course at ``g_k |W_e| delta`` [-] (not clipped).

    A roll angle psi tilts the lift sideways by ``0.5 rho A C_L |W_e|^2 sin(psi)``; divided
    by the moving mass m and the tangential speed ``|v_t|`` (velocity across the tether)
    it is the course rate. Setting that rate to ``g_k |W_e| delta`` gives
    ``sin(psi) = m g_k |v_t| delta / (0.5 rho A C_L |W_e|)``.
    """
    vr = _dot(v, u)
    vt = _norm(_sub(v, _scale(vr, u)))
    return c.mass * c.turn_rate_gain * vt * delta / (c.half_rho_area * c.lift_coefficient * we_norm)


@njit(cache=True, error_model="numpy")
def aerodynamic_force(v, u, delta, c):
    """Aerodynamic force on the kite, vector form of docs/model.md, aerodynamics [N].

    Parameters
    ----------
    v : 3-tuple
        Kite velocity [m/s] (inertial).
    u : 3-tuple
        Tether direction e_r (exit point -> kite) [-].
    delta : float
        Steering input [m].
    c : KiteConstants

    Returns
    -------
    force : 3-tuple
        ``0.5 rho A |W_e|^2 (C_L e_L + C_D,eq e_D)`` [N].
    """
    we = (c.wind_x - v[0], c.wind_y - v[1], c.wind_z - v[2])
    we_norm = _norm(we)
    if we_norm < 1e-9:
        return (0.0, 0.0, 0.0)
    a = _dot(we, u)
    wt = _sub(we, _scale(a, u))
    wt_norm = _norm(wt)
    if wt_norm < 1e-9:
        # Apparent wind along the tether: no tangential direction, no lift; drag only.
        return _scale(c.half_rho_area * we_norm * c.drag_coefficient_eq, we)
    e_w = _scale(1.0 / wt_norm, wt)
    e_o = _cross(u, e_w)
    if c.turn_rate_law > 0.5:
        psi = math.asin(_clip(turn_rate_roll_sine(v, u, we_norm, delta, c), -1.0, 1.0))
    else:
        psi = math.asin(_clip(delta / c.steering_span, -1.0, 1.0))
    eta = math.asin(_clip(a * math.tan(psi) / wt_norm, -1.0, 1.0))
    cp = math.cos(psi)
    e_t = _add(
        _add(_scale(-cp * math.sin(eta), e_w), _scale(cp * math.cos(eta), e_o)),
        _scale(math.sin(psi), u),
    )
    e_d = _scale(1.0 / we_norm, we)
    e_l = _cross(e_d, e_t)
    q = c.half_rho_area * we_norm * we_norm
    return _add(_scale(q * c.lift_coefficient, e_l), _scale(q * c.drag_coefficient_eq, e_d))


@njit(cache=True, error_model="numpy")
def acceleration(p, v, e, ev, delta, c):
    """Kite acceleration ``(F_grav + F_aer - F_t u) / m`` [m/s^2] and the tether force [N].

    ``ev`` is the exit-point velocity [m/s]: with ``stretch_in_apparent_wind`` off, the
    tether stretch rate ``(v - ev) . u`` is removed from the velocity the wing sees.
    """
    ft, u = tether_force(p, e, c)
    if c.stretch_in_apparent_wind > 0.5:
        fa = aerodynamic_force(v, u, delta, c)
    else:
        sr = (v[0] - ev[0]) * u[0] + (v[1] - ev[1]) * u[1] + (v[2] - ev[2]) * u[2]
        fa = aerodynamic_force(_sub(v, _scale(sr, u)), u, delta, c)
    inv_m = 1.0 / c.mass
    acc = (
        (fa[0] - ft * u[0]) * inv_m,
        (fa[1] - ft * u[1]) * inv_m,
        (fa[2] - ft * u[2]) * inv_m - c.gravity,
    )
    return acc, ft


@njit(cache=True, error_model="numpy")
def spherical_state(p, v):
    """Elevation, azimuth, distance and their rates about the inertial origin O_W.

    Returns ``(r, theta, phi, r_dot, theta_dot, phi_dot)`` [m, rad, rad, m/s, rad/s, rad/s]
    with p = r [cos(theta) cos(phi), cos(theta) sin(phi), sin(theta)] (docs/model.md, frames).
    """
    r = _norm(p)
    theta = math.asin(_clip(p[2] / r, -1.0, 1.0))
    phi = math.atan2(p[1], p[0])
    st, ct = math.sin(theta), math.cos(theta)
    sp, cph = math.sin(phi), math.cos(phi)
    e_theta = (-st * cph, -st * sp, ct)
    e_phi = (-sp, cph, 0.0)
    r_dot = _dot(v, p) / r
    theta_dot = _dot(v, e_theta) / r
    ct_safe = ct if ct > 1e-9 else 1e-9
    phi_dot = _dot(v, e_phi) / (r * ct_safe)
    return r, theta, phi, r_dot, theta_dot, phi_dot


@njit(cache=True, error_model="numpy")
def velocity_angle(p, v):
    """gamma = atan2(phi_dot cos(theta), theta_dot) = atan2(v.e_phi, v.e_theta) [rad].

    0 = moving up (increasing elevation), +pi/2 = moving towards +phi.
    """
    r = _norm(p)
    theta = math.asin(_clip(p[2] / r, -1.0, 1.0))
    phi = math.atan2(p[1], p[0])
    st, ct = math.sin(theta), math.cos(theta)
    sp, cph = math.sin(phi), math.cos(phi)
    return math.atan2(-sp * v[0] + cph * v[1], -st * cph * v[0] - st * sp * v[1] + ct * v[2])


@njit(cache=True, error_model="numpy")
def frequency_targeting_span(v_bar, length, c, correction=0.0):
    """Azimuth span Delta_phi* of the frequency-targeting planner [rad] (docs/model.md).

    ``Delta_phi* = v_bar / (2 f* L) - arcsin(2 R / L + sin(theta-)) + theta-`` (the paper's
    law) plus the learned ``correction`` [rad], clamped to ``[span_min, span_max]``.
    """
    turn = math.asin(_clip(2.0 * c.turning_radius / length + math.sin(c.theta_minus), -1.0, 1.0))
    span = v_bar / (2.0 * c.target_frequency * length) - turn + c.theta_minus + correction
    return _clip(span, c.span_min, c.span_max)


@njit(cache=True, error_model="numpy")
def controller_sample(x, ctrl, t, c):
    """One sample of planner and flight controller at time ``t`` [s]; updates ``ctrl``.

    Order: cycle bookkeeping (azimuth zero up-crossings, mean speed of the last
    figure-eight), planner (targets), target switching (Algorithm 1), course reference,
    proportional steering with saturation.
    """
    p = (x[0], x[1], x[2])
    v = (x[3], x[4], x[5])
    r = _norm(p)
    theta = math.asin(_clip(p[2] / r, -1.0, 1.0))
    phi = math.atan2(p[1], p[0])
    speed = _norm(v)

    # --- figure-eight bookkeeping: one azimuth zero up-crossing per figure-eight
    phi_prev = ctrl[C_PHI_PREV]
    if phi_prev == phi_prev and phi_prev < 0.0 <= phi:  # (NaN check: first sample)
        if ctrl[C_T_CROSS] >= 0.0 and ctrl[C_SPEED_COUNT] > 0.0:
            ctrl[C_V_BAR] = ctrl[C_SPEED_SUM] / ctrl[C_SPEED_COUNT]
            ctrl[C_F_LAST] = 1.0 / (t - ctrl[C_T_CROSS])
            ctrl[C_N_EIGHTS] += 1.0
            if c.frequency_targeting > 0.5 and c.frequency_feedback_gain > 0.0:
                # Path-length error of the last figure-eight, v_bar / f* - v_bar / f, spread
                # over the two azimuth legs (d L_traj / d Delta_phi = 2 L).
                path_error = ctrl[C_V_BAR] * (1.0 / c.target_frequency - 1.0 / ctrl[C_F_LAST])
                ctrl[C_SPAN_CORR] += c.frequency_feedback_gain * path_error / (2.0 * c.length)
                ctrl[C_SPAN_CORR] = _clip(ctrl[C_SPAN_CORR], -c.span_max, c.span_max)
        ctrl[C_T_CROSS] = t
        ctrl[C_SPEED_SUM] = 0.0
        ctrl[C_SPEED_COUNT] = 0.0
    ctrl[C_PHI_PREV] = phi
    ctrl[C_SPEED_SUM] += speed
    ctrl[C_SPEED_COUNT] += 1.0

    # --- planner
    if c.frequency_targeting > 0.5:
        span = frequency_targeting_span(ctrl[C_V_BAR], c.length, c, ctrl[C_SPAN_CORR])
        ctrl[C_SPAN] = span
        ctrl[C_TH_MINUS] = c.theta_minus
        ctrl[C_PH_MINUS] = -0.5 * span
        ctrl[C_TH_PLUS] = c.theta_minus
        ctrl[C_PH_PLUS] = 0.5 * span

    # --- Algorithm 1: active target
    previous = ctrl[C_TARGET]
    if phi < ctrl[C_PH_MINUS]:
        ctrl[C_TARGET] = 1.0
    elif phi > ctrl[C_PH_PLUS]:
        ctrl[C_TARGET] = -1.0
    if ctrl[C_TARGET] > 0.0:
        theta_a, phi_a = ctrl[C_TH_PLUS], ctrl[C_PH_PLUS]
    else:
        theta_a, phi_a = ctrl[C_TH_MINUS], ctrl[C_PH_MINUS]
    if ctrl[C_TARGET] != previous and theta > theta_a:
        # Switched while above the new target: the shortest turn would go down through
        # gamma = +-pi (a down-loop). An up-loop turn towards P- decreases gamma through 0,
        # towards P+ it increases it. Remembered until the turn is nearly complete.
        ctrl[C_TURN] = -1.0 if ctrl[C_TARGET] < 0.0 else 1.0

    # --- course reference and proportional steering
    gamma = velocity_angle(p, v)
    gamma_ref = math.atan2((phi_a - phi) * math.cos(theta), theta_a - theta)
    error = wrap_angle(gamma_ref - gamma)
    turn = ctrl[C_TURN]
    if turn != 0.0:
        if abs(error) < 0.5 * math.pi:
            ctrl[C_TURN] = 0.0  # turn complete: back to the shortest-way error
        elif c.up_loop_turns > 0.5 and error * turn < 0.0:
            # The shortest way would turn down through gamma = +-pi (a down-loop, when the
            # kite passes the switching azimuth above the target): go the long way, up.
            error += turn * 2.0 * math.pi
    ctrl[C_GAMMA] = gamma
    ctrl[C_GAMMA_REF] = gamma_ref
    ctrl[C_DELTA] = _clip(STEERING_SIGN * c.gain * error, -c.steering_limit, c.steering_limit)


@njit(cache=True, error_model="numpy")
def rk4_step(x, dt, e_start, e_vel, delta, c):
    """Advance ``x`` (position, velocity) in place by one RK4 step of ``dt`` [s].

    The exit point moves linearly over the step: e(tau) = e_start + e_vel tau.
    Returns the tether force at the start of the step [N].
    """
    p0 = (x[0], x[1], x[2])
    v0 = (x[3], x[4], x[5])
    e_mid = _add(e_start, _scale(0.5 * dt, e_vel))
    e_end = _add(e_start, _scale(dt, e_vel))
    a1, ft = acceleration(p0, v0, e_start, e_vel, delta, c)
    p2 = _add(p0, _scale(0.5 * dt, v0))
    v2 = _add(v0, _scale(0.5 * dt, a1))
    a2, _ = acceleration(p2, v2, e_mid, e_vel, delta, c)
    p3 = _add(p0, _scale(0.5 * dt, v2))
    v3 = _add(v0, _scale(0.5 * dt, a2))
    a3, _ = acceleration(p3, v3, e_mid, e_vel, delta, c)
    p4 = _add(p0, _scale(dt, v3))
    v4 = _add(v0, _scale(dt, a3))
    a4, _ = acceleration(p4, v4, e_end, e_vel, delta, c)
    w = dt / 6.0
    x[0] = p0[0] + w * (v0[0] + 2.0 * v2[0] + 2.0 * v3[0] + v4[0])
    x[1] = p0[1] + w * (v0[1] + 2.0 * v2[1] + 2.0 * v3[1] + v4[1])
    x[2] = p0[2] + w * (v0[2] + 2.0 * v2[2] + 2.0 * v3[2] + v4[2])
    x[3] = v0[0] + w * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
    x[4] = v0[1] + w * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1])
    x[5] = v0[2] + w * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2])
    return ft


@njit(cache=True, error_model="numpy")
def advance(x, ctrl, clock, c, h_ns, dt_ns, ts_ns, e0, ev):
    """Advance the unit by ``h_ns`` nanoseconds with the exit point e0 + ev tau.

    The step is split into ``ceil(h_ns / dt_ns)`` equal internal RK4 steps (exactly
    ``dt_ns`` when ``h_ns`` is a multiple of it). The controller samples at every
    multiple of ``ts_ns`` reached at the start of an internal step, and holds delta.
    Returns STATUS_OK, STATUS_NOT_FINITE or STATUS_CRASH (kite below the exit point).
    """
    n = (h_ns + dt_ns - 1) // dt_ns
    t_start = clock[K_TIME]
    for i in range(n):
        t_i = t_start + (i * h_ns) // n
        t_next = t_start + ((i + 1) * h_ns) // n
        while t_i >= clock[K_NEXT_SAMPLE]:
            controller_sample(x, ctrl, t_i * 1e-9, c)
            clock[K_NEXT_SAMPLE] += ts_ns
        tau = (t_i - t_start) * 1e-9
        e_i = (e0[0] + ev[0] * tau, e0[1] + ev[1] * tau, e0[2] + ev[2] * tau)
        ft = rk4_step(x, (t_next - t_i) * 1e-9, e_i, ev, ctrl[C_DELTA], c)
        if ft > ctrl[C_F_MAX]:
            ctrl[C_F_MAX] = ft
            if ft > c.breaking_load:
                ctrl[C_OVERLOAD] = 1.0
    clock[K_TIME] = t_start + h_ns
    return end_of_step_status(x, e0, ev, h_ns * 1e-9)


@njit(cache=True, error_model="numpy", inline="always")
def end_of_step_status(x, e0, ev, tau):
    """The status of a step that ended ``tau`` [s] after it started with the state ``x``:
    not finite, crashed (the kite below the exit point, which moved from ``e0`` at ``ev``)
    or OK."""
    if not (math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5])):
        return STATUS_NOT_FINITE
    if x[2] < e0[2] + ev[2] * tau:
        return STATUS_CRASH
    return STATUS_OK


@njit(cache=True, error_model="numpy")
def write_outputs(x, ctrl, clock, c, e, row):
    """Fill ``row`` (length N_OUT) with the unit outputs for exit point ``e`` (docs/model.md)."""
    p = (x[0], x[1], x[2])
    v = (x[3], x[4], x[5])
    r, theta, phi, r_dot, theta_dot, phi_dot = spherical_state(p, v)
    ft, u = tether_force(p, e, c)
    we = (c.wind_x - v[0], c.wind_y - v[1], c.wind_z - v[2])
    if ctrl[C_TARGET] > 0.0:
        theta_a, phi_a = ctrl[C_TH_PLUS], ctrl[C_PH_PLUS]
    else:
        theta_a, phi_a = ctrl[C_TH_MINUS], ctrl[C_PH_MINUS]
    row[0] = clock[K_TIME] * 1e-9
    row[1] = p[0]
    row[2] = p[1]
    row[3] = p[2]
    row[4] = v[0]
    row[5] = v[1]
    row[6] = v[2]
    row[7] = r
    row[8] = theta
    row[9] = phi
    row[10] = r_dot
    row[11] = theta_dot
    row[12] = phi_dot
    row[13] = _norm(v)
    row[14] = ctrl[C_GAMMA]
    row[15] = ctrl[C_GAMMA_REF]
    row[16] = ctrl[C_DELTA]
    row[17] = ctrl[C_TARGET]
    row[18] = theta_a
    row[19] = phi_a
    row[20] = ctrl[C_SPAN]
    row[21] = ft
    row[22] = ft * u[0]
    row[23] = ft * u[1]
    row[24] = ft * u[2]
    row[25] = _norm(we)
    row[26] = ctrl[C_N_EIGHTS]
    row[27] = ctrl[C_V_BAR]


@njit(cache=True, error_model="numpy")
def advance_recorded(x, ctrl, clock, c, n_records, record_ns, dt_ns, ts_ns, e0, ev, out):
    """Advance ``n_records`` times by ``record_ns`` and write an output row after each.

    The exit point moves as e0 + ev (t - t_call_start). Stops early (returning the
    number of rows written) if the state stops being finite or the kite comes down
    below the exit point.
    """
    for k in range(n_records):
        tau0 = k * record_ns * 1e-9
        e_k = (e0[0] + ev[0] * tau0, e0[1] + ev[1] * tau0, e0[2] + ev[2] * tau0)
        status = advance(x, ctrl, clock, c, record_ns, dt_ns, ts_ns, e_k, ev)
        tau1 = (k + 1) * record_ns * 1e-9
        e_end = (e0[0] + ev[0] * tau1, e0[1] + ev[1] * tau1, e0[2] + ev[2] * tau1)
        write_outputs(x, ctrl, clock, c, e_end, out[k])
        if status != STATUS_OK:
            return k + 1
    return n_records


# ---------------------------------------------------------------------------------------
# Entry points taking the constants as a float array. Passing a 28-field namedtuple from
# Python costs several microseconds of type resolution per call; an array costs almost
# nothing, and the namedtuple is rebuilt inside compiled code (free after inlining).


if len(KiteConstants._fields) != 28:  # constants_from_array lists every field by index
    raise ImportError("KiteConstants changed: update constants_from_array")


@njit(cache=True, error_model="numpy", inline="always")
def constants_from_array(a):
    """The KiteConstants packed in ``a`` (order of KiteConstants._fields)."""
    return KiteConstants(
        a[0],
        a[1],
        a[2],
        a[3],
        a[4],
        a[5],
        a[6],
        a[7],
        a[8],
        a[9],
        a[10],
        a[11],
        a[12],
        a[13],
        a[14],
        a[15],
        a[16],
        a[17],
        a[18],
        a[19],
        a[20],
        a[21],
        a[22],
        a[23],
        a[24],
        a[25],
        a[26],
        a[27],
    )


@njit(cache=True, error_model="numpy")
def write_outputs_packed(x, ctrl, clock, a, e, row):
    """:func:`write_outputs` with packed constants."""
    write_outputs(x, ctrl, clock, constants_from_array(a), e, row)


@njit(cache=True, error_model="numpy")
def step_packed(x, ctrl, clock, a, h_ns, dt_ns, ts_ns, e0, ev, row):
    """:func:`advance` then :func:`write_outputs` at the exit point at the step end
    (e0 + ev h), with packed constants: one call per caller step. Returns the status."""
    c = constants_from_array(a)
    status = advance(x, ctrl, clock, c, h_ns, dt_ns, ts_ns, e0, ev)
    tau = h_ns * 1e-9
    write_outputs(
        x, ctrl, clock, c, (e0[0] + ev[0] * tau, e0[1] + ev[1] * tau, e0[2] + ev[2] * tau), row
    )
    return status


@njit(cache=True, error_model="numpy")
def tether_force_packed(x, a, e):
    """Tether force for the exit point ``e``: (magnitude, force on the platform x, y, z)
    [N], the output-row entries 21-24 (the only outputs that depend on the exit point)."""
    ft, u = tether_force((x[0], x[1], x[2]), e, constants_from_array(a))
    return ft, ft * u[0], ft * u[1], ft * u[2]


@njit(cache=True, error_model="numpy")
def advance_recorded_packed(x, ctrl, clock, a, n_records, record_ns, dt_ns, ts_ns, e0, ev, out):
    """:func:`advance_recorded` with packed constants."""
    return advance_recorded(
        x, ctrl, clock, constants_from_array(a), n_records, record_ns, dt_ns, ts_ns, e0, ev, out
    )


# ---------------------------------------------------------------------------------------
# A varying tether length (reeling) and the depowered kite. The fixed-length entry points
# above are untouched: with the reel speed and the depower at 0 the unit calls them.

#: Layout of the reeling constants (float array, built by KiteUnit.reeling_constants).
R_KITE_MASS = 0  # m_K [kg]
R_TETHER_MASS = 1  # rho_t pi d_t^2 / 8 [kg/m]: half the tether mass per metre
R_STIFFNESS_LENGTH = 2  # F_break / eps_break [N]: k(L) = this / L
R_KITE_DRAG = 3  # C_D of the powered kite [-]
R_TETHER_DRAG = 4  # C_D,t d_t / (4 A) [1/m]: lumped tether drag per metre
R_LIFT = 5  # C_L powered [-]
R_LIFT_DEPOWERED = 6  # C_L depowered [-]
R_DRAG_DEPOWERED = 7  # C_D depowered [-]
R_TH_MINUS = 8  # the planner's targets P-, P+ (theta, phi) [rad] when powered
R_PH_MINUS = 9
R_TH_PLUS = 10
R_PH_PLUS = 11
R_TH_RETRACT = 12  # elevation of the targets when depowered [rad]
R_SPAN_RETRACT = 13  # azimuth factor of the targets when depowered [-]
N_REEL = 14

STATUS_TETHER_LENGTH = 3  # the tether length left its valid range (reeled in to 0)

# Positions of the length-dependent fields in the packed constants.
_A_MASS = 0
_A_LIFT = 3
_A_DRAG = 4
_A_STIFFNESS = 8
_A_LENGTH = 9
_A_FREQUENCY_TARGETING = 14
_A_TARGETS = 15  # theta-, phi-, theta+, phi+


@njit(cache=True, error_model="numpy")
def set_length(a, r, length, depower):
    """Write L, m(L), k(L), C_D,eq(L) and the depowered C_L, C_D into the packed constants."""
    a[_A_LENGTH] = length
    a[_A_MASS] = r[R_KITE_MASS] + r[R_TETHER_MASS] * length
    a[_A_STIFFNESS] = r[R_STIFFNESS_LENGTH] / length
    cd = r[R_KITE_DRAG] + depower * (r[R_DRAG_DEPOWERED] - r[R_KITE_DRAG])
    a[_A_DRAG] = cd + r[R_TETHER_DRAG] * length
    a[_A_LIFT] = r[R_LIFT] + depower * (r[R_LIFT_DEPOWERED] - r[R_LIFT])
    for j in (0, 2):
        a[_A_TARGETS + j] = r[R_TH_MINUS + j] + depower * (r[R_TH_RETRACT] - r[R_TH_MINUS + j])
        a[_A_TARGETS + j + 1] = r[R_PH_MINUS + j] * (1.0 - depower * (1.0 - r[R_SPAN_RETRACT]))


@njit(cache=True, error_model="numpy")
def set_baseline_targets(ctrl, a):
    """The baseline planner's targets in ``ctrl`` from the packed constants (they move
    with the depower; the frequency-targeting planner sets its own at every sample)."""
    if a[_A_FREQUENCY_TARGETING] < 0.5:
        ctrl[C_TH_MINUS] = a[_A_TARGETS]
        ctrl[C_PH_MINUS] = a[_A_TARGETS + 1]
        ctrl[C_TH_PLUS] = a[_A_TARGETS + 2]
        ctrl[C_PH_PLUS] = a[_A_TARGETS + 3]


@njit(cache=True, error_model="numpy")
def needs_reeling(a, r, reel_speed, depower):
    """Whether a step must take the reeling path (reeling, depowered, or not yet powered
    again after a depowered step)."""
    return reel_speed != 0.0 or depower != 0.0 or a[_A_LIFT] != r[R_LIFT]


@njit(cache=True, error_model="numpy")
def advance_reeling(x, ctrl, clock, a, r, h_ns, dt_ns, ts_ns, e0, ev, reel_speed, depower):
    """:func:`advance` with the unstretched length growing at ``reel_speed`` [m/s] and the
    depower command ``depower`` [-] held over the step.

    Each internal step uses the constants at the length of its midpoint (mass, stiffness
    and tether drag follow L(t); the momentum the paid-out tether carries away is not
    modelled, as in the fixed-length model); the controller and the planner see the
    length at their sample. The depower also moves the planner's targets up to the
    retraction elevation and together (the retraction path). ``a`` ends with the
    constants of the length at the step end.
    """
    n = (h_ns + dt_ns - 1) // dt_ns
    t_start = clock[K_TIME]
    length = a[_A_LENGTH]
    for i in range(n):
        t_i = t_start + (i * h_ns) // n
        t_next = t_start + ((i + 1) * h_ns) // n
        dt = (t_next - t_i) * 1e-9
        set_length(a, r, length, depower)
        while t_i >= clock[K_NEXT_SAMPLE]:
            set_baseline_targets(ctrl, a)
            controller_sample(x, ctrl, t_i * 1e-9, constants_from_array(a))
            clock[K_NEXT_SAMPLE] += ts_ns
        set_length(a, r, length + 0.5 * dt * reel_speed, depower)
        c = constants_from_array(a)
        tau = (t_i - t_start) * 1e-9
        e_i = (e0[0] + ev[0] * tau, e0[1] + ev[1] * tau, e0[2] + ev[2] * tau)
        ft = rk4_step(x, dt, e_i, ev, ctrl[C_DELTA], c)
        if ft > ctrl[C_F_MAX]:
            ctrl[C_F_MAX] = ft
            if ft > c.breaking_load:
                ctrl[C_OVERLOAD] = 1.0
        length += dt * reel_speed
        if not length > 1.0:
            set_length(a, r, 1.0, depower)
            clock[K_TIME] = t_next
            return STATUS_TETHER_LENGTH
    set_length(a, r, length, depower)
    clock[K_TIME] = t_start + h_ns
    return end_of_step_status(x, e0, ev, h_ns * 1e-9)


@njit(cache=True, error_model="numpy")
def step_reeling_packed(x, ctrl, clock, a, r, h_ns, dt_ns, ts_ns, e0, ev, reel_speed, depower, row):
    """:func:`step_packed` with a reel speed [m/s] and a depower command [-] (see
    :func:`advance_reeling`); with both 0 (and the kite powered) it is :func:`step_packed`."""
    if not needs_reeling(a, r, reel_speed, depower):
        return step_packed(x, ctrl, clock, a, h_ns, dt_ns, ts_ns, e0, ev, row)
    status = advance_reeling(x, ctrl, clock, a, r, h_ns, dt_ns, ts_ns, e0, ev, reel_speed, depower)
    tau = h_ns * 1e-9
    write_outputs(
        x,
        ctrl,
        clock,
        constants_from_array(a),
        (e0[0] + ev[0] * tau, e0[1] + ev[1] * tau, e0[2] + ev[2] * tau),
        row,
    )
    return status


# ---------------------------------------------------------------------------------------
# Set-up: the packed and the reeling constants, and the initial state, from the parameters.
# KiteUnit and the native AWEKite FMU both call these kernels (one implementation).

#: The parameter vector of :func:`set_up` and :func:`initial_state` (a float array): the
#: fields of the parameter records they read, by their flattened names (those of the FMU
#: variables); an optional field that is None is -1.0, a boolean 0.0 or 1.0, and each
#: field of :data:`PARAMETER_FLAGS` is 1.0 if it has that value, else 0.0.
PARAMETER_VECTOR: tuple[str, ...] = (
    "kite.area_m2",
    "kite.mass_kg",
    "kite.tether_length_m",
    "kite.tether_diameter_m",
    "kite.tether_density_kg_m3",
    "kite.tether_breaking_load_n",
    "kite.tether_breaking_strain",
    "kite.wind_speed_m_s",
    "kite.air_density_kg_m3",
    "kite.lift_coefficient",
    "kite.drag_coefficient",
    "kite.tether_drag_coefficient",
    "kite.steering_span_m",
    "kite.turn_law",
    "kite.turn_rate_gain_rad_m2",
    "kite.apparent_wind_includes_stretch",
    "kite.depowered_lift_coefficient",
    "kite.depowered_drag_coefficient",
    "kite.gravity_m_s2",
    "kite.initial_elevation_rad",
    "kite.initial_azimuth_rad",
    "kite.initial_course_rad",
    "kite.initial_speed_m_s",
    "controller.gain_m_per_rad",
    "controller.turn_direction",
    "controller.steering_limit_m",
    "planner.name",
    "planner.target_minus[0]",
    "planner.target_minus[1]",
    "planner.target_plus[0]",
    "planner.target_plus[1]",
    "planner.target_frequency_hz",
    "planner.turning_radius_m",
    "planner.span_min_rad",
    "planner.span_max_rad",
    "planner.frequency_feedback_gain",
    "planner.retraction_elevation_rad",
    "planner.retraction_span_factor",
    "planner.initial_mean_speed_m_s",
)
#: String parameters entering the vector as a flag: 1.0 if the parameter has this value.
PARAMETER_FLAGS: dict[str, str] = {
    "kite.turn_law": "turn_rate",
    "controller.turn_direction": "up_loop",
    "planner.name": "frequency_targeting",
}
N_PARAMETERS = len(PARAMETER_VECTOR)
_P = {name: i for i, name in enumerate(PARAMETER_VECTOR)}
P_AREA = _P["kite.area_m2"]
P_MASS = _P["kite.mass_kg"]
P_LENGTH = _P["kite.tether_length_m"]
P_DIAMETER = _P["kite.tether_diameter_m"]
P_DENSITY = _P["kite.tether_density_kg_m3"]
P_BREAKING_LOAD = _P["kite.tether_breaking_load_n"]
P_BREAKING_STRAIN = _P["kite.tether_breaking_strain"]
P_WIND = _P["kite.wind_speed_m_s"]
P_AIR_DENSITY = _P["kite.air_density_kg_m3"]
P_LIFT = _P["kite.lift_coefficient"]
P_DRAG = _P["kite.drag_coefficient"]
P_TETHER_DRAG = _P["kite.tether_drag_coefficient"]
P_STEERING_SPAN = _P["kite.steering_span_m"]
P_TURN_RATE_LAW = _P["kite.turn_law"]
P_TURN_RATE_GAIN = _P["kite.turn_rate_gain_rad_m2"]
P_STRETCH = _P["kite.apparent_wind_includes_stretch"]
P_LIFT_DEPOWERED = _P["kite.depowered_lift_coefficient"]
P_DRAG_DEPOWERED = _P["kite.depowered_drag_coefficient"]
P_GRAVITY = _P["kite.gravity_m_s2"]
P_ELEVATION0 = _P["kite.initial_elevation_rad"]
P_AZIMUTH0 = _P["kite.initial_azimuth_rad"]
P_COURSE0 = _P["kite.initial_course_rad"]
P_SPEED0 = _P["kite.initial_speed_m_s"]
P_GAIN = _P["controller.gain_m_per_rad"]
P_UP_LOOP = _P["controller.turn_direction"]
P_STEERING_LIMIT = _P["controller.steering_limit_m"]
P_FREQUENCY_TARGETING = _P["planner.name"]
P_TARGETS = _P["planner.target_minus[0]"]  # theta-, phi-, theta+, phi+
P_TARGET_FREQUENCY = _P["planner.target_frequency_hz"]
P_TURNING_RADIUS = _P["planner.turning_radius_m"]
P_SPAN_MIN = _P["planner.span_min_rad"]
P_SPAN_MAX = _P["planner.span_max_rad"]
P_FEEDBACK_GAIN = _P["planner.frequency_feedback_gain"]
P_RETRACTION_ELEVATION = _P["planner.retraction_elevation_rad"]
P_RETRACTION_SPAN = _P["planner.retraction_span_factor"]
P_MEAN_SPEED0 = _P["planner.initial_mean_speed_m_s"]
if PARAMETER_VECTOR[P_TARGETS : P_TARGETS + 4] != (
    "planner.target_minus[0]",
    "planner.target_minus[1]",
    "planner.target_plus[0]",
    "planner.target_plus[1]",
):
    raise ImportError("PARAMETER_VECTOR: the planner targets must follow each other")


@njit(cache=True, error_model="numpy")
def set_up(p, a, r):
    """The packed constants ``a`` (KiteConstants order) and the reeling constants ``r``
    (layout ``R_*``) of the parameter vector ``p`` (:data:`PARAMETER_VECTOR`)."""
    length = p[P_LENGTH]
    area = p[P_AREA]
    d = p[P_DIAMETER]
    tether_mass = p[P_DENSITY] * math.pi * d**2 / 8.0  # rho_t pi d_t^2 / 8 [kg/m]
    tether_drag = p[P_TETHER_DRAG] * d / (4.0 * area)  # C_D,t d_t / (4 A) [1/m]
    a[0] = p[P_MASS] + p[P_DENSITY] * math.pi * d**2 * length / 8.0  # m_K + rho_t pi d_t^2 L / 8
    a[1] = p[P_GRAVITY]
    a[2] = 0.5 * p[P_AIR_DENSITY] * area
    a[3] = p[P_LIFT]
    a[4] = p[P_DRAG] + p[P_TETHER_DRAG] * d * (length / (4.0 * area))  # C_D,eq
    a[5] = p[P_WIND]
    a[6] = 0.0
    a[7] = 0.0
    a[8] = p[P_BREAKING_LOAD] / (p[P_BREAKING_STRAIN] * length)  # k(L) = F_break / (eps L)
    a[9] = length
    a[10] = p[P_STEERING_SPAN]
    a[11] = p[P_BREAKING_LOAD]
    a[12] = p[P_GAIN]
    a[13] = p[P_STEERING_LIMIT]
    a[14] = p[P_FREQUENCY_TARGETING]
    for j in range(4):
        a[15 + j] = p[P_TARGETS + j]
    a[19] = p[P_TARGET_FREQUENCY]
    a[20] = p[P_TURNING_RADIUS]
    a[21] = p[P_SPAN_MIN]
    a[22] = p[P_SPAN_MAX]
    a[23] = p[P_UP_LOOP]
    a[24] = p[P_FEEDBACK_GAIN]
    a[25] = p[P_TURN_RATE_LAW]
    a[26] = p[P_TURN_RATE_GAIN]
    a[27] = p[P_STRETCH]
    r[R_KITE_MASS] = p[P_MASS]
    r[R_TETHER_MASS] = tether_mass
    r[R_STIFFNESS_LENGTH] = p[P_BREAKING_LOAD] / p[P_BREAKING_STRAIN]
    r[R_KITE_DRAG] = p[P_DRAG]
    r[R_TETHER_DRAG] = tether_drag
    r[R_LIFT] = p[P_LIFT]
    r[R_LIFT_DEPOWERED] = p[P_LIFT_DEPOWERED]
    r[R_DRAG_DEPOWERED] = p[P_DRAG_DEPOWERED]
    for j in range(4):
        r[R_TH_MINUS + j] = p[P_TARGETS + j]
    r[R_TH_RETRACT] = p[P_RETRACTION_ELEVATION]
    r[R_SPAN_RETRACT] = p[P_RETRACTION_SPAN]


@njit(cache=True, error_model="numpy")
def crosswind_speed(a, elevation):
    """Loyd's ideal crosswind speed W cos(theta) C_L / C_D,eq at phi = 0 [m/s]."""
    return a[5] * math.cos(elevation) * a[3] / a[4]


@njit(cache=True, error_model="numpy")
def initial_state(p, a, x, ctrl, clock, e, ev, t0_ns):
    """The initial state: the kite at the initial angles seen from the exit point ``e``
    (moving at ``ev``), on the initial course at the initial speed (default: the ideal
    crosswind speed), the tether pre-stretched to carry the matching ideal crosswind
    force; the controller and planner at rest, the clock at ``t0_ns``. ``a``: the packed
    constants of :func:`set_up` (nominal length)."""
    th = p[P_ELEVATION0]
    ph = p[P_AZIMUTH0]
    course = p[P_COURSE0]
    speed = p[P_SPEED0]
    if speed < 0.0:  # None
        speed = crosswind_speed(a, th)
    force = a[2] * speed**2 * math.hypot(a[3], a[4])
    force = min(force, 0.8 * a[11])
    dist = a[9] + force / a[8]
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    e_r = (ct * cp, ct * sp, st)
    e_th = (-st * cp, -st * sp, ct)
    e_ph = (-sp, cp, 0.0)
    cc, sc = math.cos(course), math.sin(course)
    for j in range(3):
        x[j] = e[j] + dist * e_r[j]
        x[3 + j] = ev[j] + speed * (cc * e_th[j] + sc * e_ph[j])
    for j in range(N_CTRL):
        ctrl[j] = 0.0
    ctrl[C_TARGET] = 1.0 if sc >= 0.0 else -1.0
    ctrl[C_PHI_PREV] = math.nan
    ctrl[C_T_CROSS] = -1.0
    v_bar = p[P_MEAN_SPEED0]
    if v_bar < 0.0:  # None
        v_bar = crosswind_speed(a, p[P_TARGETS])
    ctrl[C_V_BAR] = v_bar
    for j in range(4):
        ctrl[C_TH_MINUS + j] = p[P_TARGETS + j]
    ctrl[C_SPAN] = p[P_TARGETS + 3] - p[P_TARGETS + 1]
    clock[K_TIME] = t0_ns
    clock[K_NEXT_SAMPLE] = t0_ns
