/* AWEKite, native: point-mass kite, elastic tether, flight controller and path planners.
 *
 * A C transcription of the reference implementation, the numba kernel of the kite unit
 * (kite_unit/dynamics.py; set-up and initial state: kite_unit/unit.py). Each function
 * below names the kernel function it transcribes; a change to one is made in the other
 * (docs/native_fmus.md lists the pairs). Value references and parameter names come from
 * the generated header awe_model.h (VR_<port or parameter name>), never from numbers here.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "awe_model.h"
#include "awe_unit.h"

#define PI 3.141592653589793
#define STEERING_SIGN (-1.0)

/* controller state indices (dynamics.C_*) */
enum {
    C_DELTA, C_TARGET, C_GAMMA, C_GAMMA_REF, C_PHI_PREV, C_T_CROSS, C_SPEED_SUM, C_SPEED_COUNT,
    C_V_BAR, C_SPAN, C_N_EIGHTS, C_TH_MINUS, C_PH_MINUS, C_TH_PLUS, C_PH_PLUS, C_F_LAST,
    C_F_MAX, C_OVERLOAD, C_TURN, C_SPAN_CORR, N_CTRL
};
enum { STATUS_OK = 0, STATUS_NOT_FINITE = 1, STATUS_CRASH = 2, STATUS_TETHER_LENGTH = 3 };
/* reeling constants indices (dynamics.R_*, built as unit.KiteUnit.reeling_constants) */
enum {
    R_KITE_MASS, R_TETHER_MASS, R_STIFFNESS_LENGTH, R_KITE_DRAG, R_TETHER_DRAG, R_LIFT,
    R_LIFT_DEPOWERED, R_DRAG_DEPOWERED, R_TH_MINUS, R_PH_MINUS, R_TH_PLUS, R_PH_PLUS,
    R_TH_RETRACT, R_SPAN_RETRACT, N_REEL
};

/* dynamics.KiteConstants (those of the tether length and the depower follow them while
 * reeling: set_length below, as the kernel's packed constants) */
typedef struct {
    double mass, gravity, half_rho_area, lift_coefficient, drag_coefficient_eq;
    double wind_x, wind_y, wind_z, stiffness, length, steering_span, breaking_load;
    double gain, steering_limit, frequency_targeting, theta_minus, phi_minus, theta_plus;
    double phi_plus, target_frequency, turning_radius, span_min, span_max, up_loop_turns;
    double frequency_feedback_gain, turn_rate_law, turn_rate_gain, stretch_in_apparent_wind;
} consts;

#define UNIT_STATE_VERSION 2
typedef struct {
    int32_t version, built;
    int32_t overload_reported, overload_stop;
    double x[6], ctrl[N_CTRL];
    double reel[N_REEL];
    int64_t clock[2]; /* time, next controller sample [ns] */
    int64_t dt_ns, ts_ns, warned_h_ns;
    consts k;
} kite_state;

typedef struct { double x, y, z; } v3;

static inline double dot(v3 a, v3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline v3 cross(v3 a, v3 b) {
    v3 r = {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return r;
}
static inline v3 scale(double s, v3 a) { v3 r = {s * a.x, s * a.y, s * a.z}; return r; }
static inline v3 add(v3 a, v3 b) { v3 r = {a.x + b.x, a.y + b.y, a.z + b.z}; return r; }
static inline v3 sub(v3 a, v3 b) { v3 r = {a.x - b.x, a.y - b.y, a.z - b.z}; return r; }
static inline double norm(v3 a) { return sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
static inline double clip(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* dynamics.wrap_angle */
static double wrap_angle(double a) { return a - 2.0 * PI * ceil((a - PI) / (2.0 * PI)); }

/* dynamics.tether_force */
static double tether_force(v3 p, v3 e, const consts *c, v3 *u) {
    v3 d = sub(p, e);
    double dist = norm(d);
    *u = scale(1.0 / dist, d);
    double stretch = dist - c->length;
    return stretch > 0.0 ? c->stiffness * stretch : 0.0;
}

/* dynamics.turn_rate_roll_sine */
static double turn_rate_roll_sine(v3 v, v3 u, double we_norm, double delta, const consts *c) {
    double vr = dot(v, u);
    double vt = norm(sub(v, scale(vr, u)));
    return c->mass * c->turn_rate_gain * vt * delta / (c->half_rho_area * c->lift_coefficient * we_norm);
}

/* dynamics.aerodynamic_force */
static v3 aerodynamic_force(v3 v, v3 u, double delta, const consts *c) {
    v3 we = {c->wind_x - v.x, c->wind_y - v.y, c->wind_z - v.z};
    double we_norm = norm(we);
    if (we_norm < 1e-9) { v3 z = {0, 0, 0}; return z; }
    double a = dot(we, u);
    v3 wt = sub(we, scale(a, u));
    double wt_norm = norm(wt);
    if (wt_norm < 1e-9) return scale(c->half_rho_area * we_norm * c->drag_coefficient_eq, we);
    v3 e_w = scale(1.0 / wt_norm, wt);
    v3 e_o = cross(u, e_w);
    /* psi = asin(sp), eta = asin(se): sin, cos and tan of them algebraically (sin(asin(x))
     * = x, cos(asin(x)) = sqrt(1 - x^2)), where the kernel calls the functions: the same
     * values to rounding, without six transcendental calls per evaluation */
    double sp;
    if (c->turn_rate_law > 0.5)
        sp = clip(turn_rate_roll_sine(v, u, we_norm, delta, c), -1.0, 1.0);
    else
        sp = clip(delta / c->steering_span, -1.0, 1.0);
    double cp = sqrt(1.0 - sp * sp);
    double se = clip(a * (sp / cp) / wt_norm, -1.0, 1.0);
    double ce = sqrt(1.0 - se * se);
    v3 e_t = add(add(scale(-cp * se, e_w), scale(cp * ce, e_o)), scale(sp, u));
    v3 e_d = scale(1.0 / we_norm, we);
    v3 e_l = cross(e_d, e_t);
    double q = c->half_rho_area * we_norm * we_norm;
    return add(scale(q * c->lift_coefficient, e_l), scale(q * c->drag_coefficient_eq, e_d));
}

/* dynamics.acceleration */
static v3 acceleration(v3 p, v3 v, v3 e, v3 ev, double delta, const consts *c, double *ft_out) {
    v3 u;
    double ft = tether_force(p, e, c, &u);
    v3 fa;
    if (c->stretch_in_apparent_wind > 0.5) {
        fa = aerodynamic_force(v, u, delta, c);
    } else {
        double sr = (v.x - ev.x) * u.x + (v.y - ev.y) * u.y + (v.z - ev.z) * u.z;
        fa = aerodynamic_force(sub(v, scale(sr, u)), u, delta, c);
    }
    double inv_m = 1.0 / c->mass;
    v3 acc = {(fa.x - ft * u.x) * inv_m, (fa.y - ft * u.y) * inv_m,
              (fa.z - ft * u.z) * inv_m - c->gravity};
    *ft_out = ft;
    return acc;
}

/* dynamics.velocity_angle */
static double velocity_angle(v3 p, v3 v) {
    double r = norm(p);
    double theta = asin(clip(p.z / r, -1.0, 1.0));
    double phi = atan2(p.y, p.x);
    double st = sin(theta), ct = cos(theta), sp = sin(phi), cph = cos(phi);
    return atan2(-sp * v.x + cph * v.y, -st * cph * v.x - st * sp * v.y + ct * v.z);
}

/* dynamics.frequency_targeting_span */
static double frequency_targeting_span(double v_bar, double length, const consts *c, double corr) {
    double turn = asin(clip(2.0 * c->turning_radius / length + sin(c->theta_minus), -1.0, 1.0));
    double span = v_bar / (2.0 * c->target_frequency * length) - turn + c->theta_minus + corr;
    return clip(span, c->span_min, c->span_max);
}

/* dynamics.controller_sample */
static void controller_sample(const double *x, double *ctrl, double t, const consts *c) {
    v3 p = {x[0], x[1], x[2]}, v = {x[3], x[4], x[5]};
    double r = norm(p);
    double theta = asin(clip(p.z / r, -1.0, 1.0));
    double phi = atan2(p.y, p.x);
    double speed = norm(v);
    double phi_prev = ctrl[C_PHI_PREV];
    if (phi_prev == phi_prev && phi_prev < 0.0 && 0.0 <= phi) {
        if (ctrl[C_T_CROSS] >= 0.0 && ctrl[C_SPEED_COUNT] > 0.0) {
            ctrl[C_V_BAR] = ctrl[C_SPEED_SUM] / ctrl[C_SPEED_COUNT];
            ctrl[C_F_LAST] = 1.0 / (t - ctrl[C_T_CROSS]);
            ctrl[C_N_EIGHTS] += 1.0;
            if (c->frequency_targeting > 0.5 && c->frequency_feedback_gain > 0.0) {
                double path_error = ctrl[C_V_BAR] * (1.0 / c->target_frequency - 1.0 / ctrl[C_F_LAST]);
                ctrl[C_SPAN_CORR] += c->frequency_feedback_gain * path_error / (2.0 * c->length);
                ctrl[C_SPAN_CORR] = clip(ctrl[C_SPAN_CORR], -c->span_max, c->span_max);
            }
        }
        ctrl[C_T_CROSS] = t;
        ctrl[C_SPEED_SUM] = 0.0;
        ctrl[C_SPEED_COUNT] = 0.0;
    }
    ctrl[C_PHI_PREV] = phi;
    ctrl[C_SPEED_SUM] += speed;
    ctrl[C_SPEED_COUNT] += 1.0;

    if (c->frequency_targeting > 0.5) {
        double span = frequency_targeting_span(ctrl[C_V_BAR], c->length, c, ctrl[C_SPAN_CORR]);
        ctrl[C_SPAN] = span;
        ctrl[C_TH_MINUS] = c->theta_minus;
        ctrl[C_PH_MINUS] = -0.5 * span;
        ctrl[C_TH_PLUS] = c->theta_minus;
        ctrl[C_PH_PLUS] = 0.5 * span;
    }

    double previous = ctrl[C_TARGET];
    if (phi < ctrl[C_PH_MINUS])
        ctrl[C_TARGET] = 1.0;
    else if (phi > ctrl[C_PH_PLUS])
        ctrl[C_TARGET] = -1.0;
    double theta_a, phi_a;
    if (ctrl[C_TARGET] > 0.0) {
        theta_a = ctrl[C_TH_PLUS];
        phi_a = ctrl[C_PH_PLUS];
    } else {
        theta_a = ctrl[C_TH_MINUS];
        phi_a = ctrl[C_PH_MINUS];
    }
    if (ctrl[C_TARGET] != previous && theta > theta_a) ctrl[C_TURN] = ctrl[C_TARGET] < 0.0 ? -1.0 : 1.0;

    double gamma = velocity_angle(p, v);
    double gamma_ref = atan2((phi_a - phi) * cos(theta), theta_a - theta);
    double error = wrap_angle(gamma_ref - gamma);
    double turn = ctrl[C_TURN];
    if (turn != 0.0) {
        if (fabs(error) < 0.5 * PI)
            ctrl[C_TURN] = 0.0;
        else if (c->up_loop_turns > 0.5 && error * turn < 0.0)
            error += turn * 2.0 * PI;
    }
    ctrl[C_GAMMA] = gamma;
    ctrl[C_GAMMA_REF] = gamma_ref;
    ctrl[C_DELTA] = clip(STEERING_SIGN * c->gain * error, -c->steering_limit, c->steering_limit);
}

/* dynamics.rk4_step */
static double rk4_step(double *x, double dt, v3 e_start, v3 e_vel, double delta, const consts *c) {
    v3 p0 = {x[0], x[1], x[2]}, v0 = {x[3], x[4], x[5]};
    v3 e_mid = add(e_start, scale(0.5 * dt, e_vel));
    v3 e_end = add(e_start, scale(dt, e_vel));
    double ft, unused;
    v3 a1 = acceleration(p0, v0, e_start, e_vel, delta, c, &ft);
    v3 p2 = add(p0, scale(0.5 * dt, v0));
    v3 v2 = add(v0, scale(0.5 * dt, a1));
    v3 a2 = acceleration(p2, v2, e_mid, e_vel, delta, c, &unused);
    v3 p3 = add(p0, scale(0.5 * dt, v2));
    v3 v3_ = add(v0, scale(0.5 * dt, a2));
    v3 a3 = acceleration(p3, v3_, e_mid, e_vel, delta, c, &unused);
    v3 p4 = add(p0, scale(dt, v3_));
    v3 v4 = add(v0, scale(dt, a3));
    v3 a4 = acceleration(p4, v4, e_end, e_vel, delta, c, &unused);
    double w = dt / 6.0;
    x[0] = p0.x + w * (v0.x + 2.0 * v2.x + 2.0 * v3_.x + v4.x);
    x[1] = p0.y + w * (v0.y + 2.0 * v2.y + 2.0 * v3_.y + v4.y);
    x[2] = p0.z + w * (v0.z + 2.0 * v2.z + 2.0 * v3_.z + v4.z);
    x[3] = v0.x + w * (a1.x + 2.0 * a2.x + 2.0 * a3.x + a4.x);
    x[4] = v0.y + w * (a1.y + 2.0 * a2.y + 2.0 * a3.y + a4.y);
    x[5] = v0.z + w * (a1.z + 2.0 * a2.z + 2.0 * a3.z + a4.z);
    return ft;
}

/* dynamics.end_of_step_status: not finite, crashed (the kite below the exit point, which
 * moved from e0 at ev over tau seconds) or OK */
static int end_of_step_status(const double *x, v3 e0, v3 ev, double tau) {
    if (!isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5])) return STATUS_NOT_FINITE;
    if (x[2] < e0.z + ev.z * tau) return STATUS_CRASH;
    return STATUS_OK;
}

/* dynamics.advance */
static int advance(kite_state *s, int64_t h_ns, v3 e0, v3 ev) {
    const consts *c = &s->k;
    int64_t n = (h_ns + s->dt_ns - 1) / s->dt_ns;
    int64_t t_start = s->clock[0];
    for (int64_t i = 0; i < n; i++) {
        int64_t t_i = t_start + (i * h_ns) / n;
        int64_t t_next = t_start + ((i + 1) * h_ns) / n;
        while (t_i >= s->clock[1]) {
            controller_sample(s->x, s->ctrl, t_i * 1e-9, c);
            s->clock[1] += s->ts_ns;
        }
        double tau = (t_i - t_start) * 1e-9;
        v3 e_i = {e0.x + ev.x * tau, e0.y + ev.y * tau, e0.z + ev.z * tau};
        double ft = rk4_step(s->x, (t_next - t_i) * 1e-9, e_i, ev, s->ctrl[C_DELTA], c);
        if (ft > s->ctrl[C_F_MAX]) {
            s->ctrl[C_F_MAX] = ft;
            if (ft > c->breaking_load) s->ctrl[C_OVERLOAD] = 1.0;
        }
    }
    s->clock[0] = t_start + h_ns;
    return end_of_step_status(s->x, e0, ev, h_ns * 1e-9);
}

/* dynamics.set_length: L, m(L), k(L), C_D,eq(L) and the depowered C_L, C_D and planner
 * targets into the constants */
static void set_length(consts *k, const double *r, double length, double depower) {
    k->length = length;
    k->mass = r[R_KITE_MASS] + r[R_TETHER_MASS] * length;
    k->stiffness = r[R_STIFFNESS_LENGTH] / length;
    double cd = r[R_KITE_DRAG] + depower * (r[R_DRAG_DEPOWERED] - r[R_KITE_DRAG]);
    k->drag_coefficient_eq = cd + r[R_TETHER_DRAG] * length;
    k->lift_coefficient = r[R_LIFT] + depower * (r[R_LIFT_DEPOWERED] - r[R_LIFT]);
    double span = 1.0 - depower * (1.0 - r[R_SPAN_RETRACT]);
    k->theta_minus = r[R_TH_MINUS] + depower * (r[R_TH_RETRACT] - r[R_TH_MINUS]);
    k->phi_minus = r[R_PH_MINUS] * span;
    k->theta_plus = r[R_TH_PLUS] + depower * (r[R_TH_RETRACT] - r[R_TH_PLUS]);
    k->phi_plus = r[R_PH_PLUS] * span;
}

/* dynamics.set_baseline_targets */
static void set_baseline_targets(double *ctrl, const consts *k) {
    if (k->frequency_targeting < 0.5) {
        ctrl[C_TH_MINUS] = k->theta_minus;
        ctrl[C_PH_MINUS] = k->phi_minus;
        ctrl[C_TH_PLUS] = k->theta_plus;
        ctrl[C_PH_PLUS] = k->phi_plus;
    }
}

/* dynamics.needs_reeling */
static int needs_reeling(const kite_state *s, double reel_speed, double depower) {
    return reel_speed != 0.0 || depower != 0.0 || s->k.lift_coefficient != s->reel[R_LIFT];
}

/* dynamics.advance_reeling */
static int advance_reeling(kite_state *s, int64_t h_ns, v3 e0, v3 ev, double reel_speed,
                           double depower) {
    consts *c = &s->k;
    const double *r = s->reel;
    int64_t n = (h_ns + s->dt_ns - 1) / s->dt_ns;
    int64_t t_start = s->clock[0];
    double length = c->length;
    for (int64_t i = 0; i < n; i++) {
        int64_t t_i = t_start + (i * h_ns) / n;
        int64_t t_next = t_start + ((i + 1) * h_ns) / n;
        double dt = (t_next - t_i) * 1e-9;
        set_length(c, r, length, depower);
        while (t_i >= s->clock[1]) {
            set_baseline_targets(s->ctrl, c);
            controller_sample(s->x, s->ctrl, t_i * 1e-9, c);
            s->clock[1] += s->ts_ns;
        }
        set_length(c, r, length + 0.5 * dt * reel_speed, depower);
        double tau = (t_i - t_start) * 1e-9;
        v3 e_i = {e0.x + ev.x * tau, e0.y + ev.y * tau, e0.z + ev.z * tau};
        double ft = rk4_step(s->x, dt, e_i, ev, s->ctrl[C_DELTA], c);
        if (ft > s->ctrl[C_F_MAX]) {
            s->ctrl[C_F_MAX] = ft;
            if (ft > c->breaking_load) s->ctrl[C_OVERLOAD] = 1.0;
        }
        length += dt * reel_speed;
        if (!(length > 1.0)) {
            set_length(c, r, 1.0, depower);
            s->clock[0] = t_next;
            return STATUS_TETHER_LENGTH;
        }
    }
    set_length(c, r, length, depower);
    s->clock[0] = t_start + h_ns;
    return end_of_step_status(s->x, e0, ev, h_ns * 1e-9);
}

/* dynamics.write_outputs, with the value references of the ports */
static void write_outputs(const kite_state *s, v3 e, double *r) {
    const double *x = s->x, *ctrl = s->ctrl;
    const consts *c = &s->k;
    v3 p = {x[0], x[1], x[2]}, v = {x[3], x[4], x[5]};
    /* dynamics.spherical_state */
    double rr = norm(p);
    double theta = asin(clip(p.z / rr, -1.0, 1.0));
    double phi = atan2(p.y, p.x);
    double st = sin(theta), ct = cos(theta), sp = sin(phi), cph = cos(phi);
    v3 e_theta = {-st * cph, -st * sp, ct}, e_phi = {-sp, cph, 0.0};
    double r_dot = dot(v, p) / rr;
    double theta_dot = dot(v, e_theta) / rr;
    double ct_safe = ct > 1e-9 ? ct : 1e-9;
    double phi_dot = dot(v, e_phi) / (rr * ct_safe);
    v3 u;
    double ft = tether_force(p, e, c, &u);
    v3 we = {c->wind_x - v.x, c->wind_y - v.y, c->wind_z - v.z};
    double theta_a = ctrl[C_TARGET] > 0.0 ? ctrl[C_TH_PLUS] : ctrl[C_TH_MINUS];
    double phi_a = ctrl[C_TARGET] > 0.0 ? ctrl[C_PH_PLUS] : ctrl[C_PH_MINUS];
    r[VR_kite_time] = s->clock[0] * 1e-9;
    r[VR_kite_x] = p.x;
    r[VR_kite_y] = p.y;
    r[VR_kite_z] = p.z;
    r[VR_kite_vx] = v.x;
    r[VR_kite_vy] = v.y;
    r[VR_kite_vz] = v.z;
    r[VR_kite_r] = rr;
    r[VR_kite_theta] = theta;
    r[VR_kite_phi] = phi;
    r[VR_kite_r_dot] = r_dot;
    r[VR_kite_theta_dot] = theta_dot;
    r[VR_kite_phi_dot] = phi_dot;
    r[VR_kite_speed] = norm(v);
    r[VR_kite_gamma] = ctrl[C_GAMMA];
    r[VR_kite_gamma_ref] = ctrl[C_GAMMA_REF];
    r[VR_kite_delta] = ctrl[C_DELTA];
    r[VR_kite_active_target] = ctrl[C_TARGET];
    r[VR_kite_target_theta] = theta_a;
    r[VR_kite_target_phi] = phi_a;
    r[VR_kite_span] = ctrl[C_SPAN];
    r[VR_tether_force_magnitude] = ft;
    r[VR_tether_force_x] = ft * u.x;
    r[VR_tether_force_y] = ft * u.y;
    r[VR_tether_force_z] = ft * u.z;
    r[VR_kite_apparent_wind] = norm(we);
    r[VR_kite_figure_eights] = ctrl[C_N_EIGHTS];
    r[VR_kite_mean_speed] = ctrl[C_V_BAR];
}

static v3 exit_point(const double *r) {
    v3 e = {r[VR_exit_point_x], r[VR_exit_point_y], r[VR_exit_point_z]};
    return e;
}
static v3 exit_velocity(const double *r) {
    v3 e = {r[VR_exit_point_vx], r[VR_exit_point_vy], r[VR_exit_point_vz]};
    return e;
}

/* unit.seconds_to_ns: round half to even, like Python's round */
static int64_t seconds_to_ns(double s) { return (int64_t)llrint(s * 1e9); }

/* ------------------------------------------------------------------ unit interface */
void *unit_new(awe_instance *c) {
    (void)c;
    return calloc(1, sizeof(kite_state));
}

void unit_free(void *u) { free(u); }

/* Loyd's ideal crosswind speed (unit.KiteUnit.crosswind_speed_estimate) */
static double crosswind(double wind, double elevation, double cl, double cd_eq) {
    return wind * cos(elevation) * cl / cd_eq;
}

/* unit.KiteUnit.__init__/_pack_constants/reset and the parameter records' own checks */
int unit_setup(awe_instance *c) {
    kite_state *s = c->unit;
    double *r = c->r;
    if (awe_check_parameters(c) != 0) return -1;
    /* parameters.PlannerParameters.__post_init__ */
    const char *keys[2] = {"target_minus", "target_plus"};
    double th[2] = {r[VR_planner_target_minus_0], r[VR_planner_target_plus_0]};
    double ph[2] = {r[VR_planner_target_minus_1], r[VR_planner_target_plus_1]};
    for (int i = 0; i < 2; i++) {
        if (!(0.0 < th[i] && th[i] < PI / 2)) {
            awe_fail(c, "invalid parameters: planner: %s[0] = %.17g rad: the elevation theta must "
                     "lie in (0, pi/2) (above the horizon, below the zenith)", keys[i], th[i]);
            return -1;
        }
        if (!(-PI / 2 < ph[i] && ph[i] < PI / 2)) {
            awe_fail(c, "invalid parameters: planner: %s[1] = %.17g rad: the azimuth phi must lie "
                     "in (-pi/2, pi/2) (downwind of the exit point)", keys[i], ph[i]);
            return -1;
        }
    }
    if (!(ph[0] < ph[1])) {
        awe_fail(c, "invalid parameters: planner: target_minus azimuth %.17g must be below "
                 "target_plus azimuth %.17g (Algorithm 1 assumes phi- < phi+)", ph[0], ph[1]);
        return -1;
    }
    if (r[VR_planner_span_min_rad] > r[VR_planner_span_max_rad]) {
        awe_fail(c, "invalid parameters: planner: span_min_rad must not exceed span_max_rad");
        return -1;
    }
    int64_t dt_ns = seconds_to_ns(r[VR_kite_internal_step_s]);
    int64_t ts_ns = seconds_to_ns(r[VR_controller_sample_time_s]);
    if (dt_ns <= 0 || ts_ns % dt_ns) {
        awe_fail(c, "invalid parameters: controller sample time %.17g s is not a multiple of the "
                 "internal step %.17g s", r[VR_controller_sample_time_s], r[VR_kite_internal_step_s]);
        return -1;
    }
    memset(s, 0, sizeof *s);
    s->version = UNIT_STATE_VERSION;
    s->dt_ns = dt_ns;
    s->ts_ns = ts_ns;
    s->overload_stop = awe_choice(c, VR_kite_overload_action) == AWE_CHOICE_kite_overload_action_stop;
    /* parameters.KiteParameters properties */
    double L = r[VR_kite_tether_length_m];
    double stiffness = r[VR_kite_tether_breaking_load_n] / (r[VR_kite_tether_breaking_strain] * L);
    double mass = r[VR_kite_mass_kg] + r[VR_kite_tether_density_kg_m3] * PI *
                  pow(r[VR_kite_tether_diameter_m], 2) * L / 8.0;
    double cd_eq = r[VR_kite_drag_coefficient] +
                   r[VR_kite_tether_drag_coefficient] * r[VR_kite_tether_diameter_m] *
                       (L / (4.0 * r[VR_kite_area_m2]));
    consts *k = &s->k;
    k->mass = mass;
    k->gravity = r[VR_kite_gravity_m_s2];
    k->half_rho_area = 0.5 * r[VR_kite_air_density_kg_m3] * r[VR_kite_area_m2];
    k->lift_coefficient = r[VR_kite_lift_coefficient];
    k->drag_coefficient_eq = cd_eq;
    k->wind_x = r[VR_kite_wind_speed_m_s];
    k->wind_y = 0.0;
    k->wind_z = 0.0;
    k->stiffness = stiffness;
    k->length = L;
    k->steering_span = r[VR_kite_steering_span_m];
    k->breaking_load = r[VR_kite_tether_breaking_load_n];
    k->gain = r[VR_controller_gain_m_per_rad];
    k->steering_limit = r[VR_controller_steering_limit_m];
    k->frequency_targeting = awe_choice(c, VR_planner_name) == AWE_CHOICE_planner_name_frequency_targeting ? 1.0 : 0.0;
    k->theta_minus = r[VR_planner_target_minus_0];
    k->phi_minus = r[VR_planner_target_minus_1];
    k->theta_plus = r[VR_planner_target_plus_0];
    k->phi_plus = r[VR_planner_target_plus_1];
    k->target_frequency = r[VR_planner_target_frequency_hz];
    k->turning_radius = r[VR_planner_turning_radius_m];
    k->span_min = r[VR_planner_span_min_rad];
    k->span_max = r[VR_planner_span_max_rad];
    k->up_loop_turns = awe_choice(c, VR_controller_turn_direction) == AWE_CHOICE_controller_turn_direction_up_loop
                           ? 1.0
                           : 0.0;
    k->frequency_feedback_gain = r[VR_planner_frequency_feedback_gain];
    k->turn_rate_law = awe_choice(c, VR_kite_turn_law) == AWE_CHOICE_kite_turn_law_turn_rate ? 1.0 : 0.0;
    k->turn_rate_gain = r[VR_kite_turn_rate_gain_rad_m2];
    k->stretch_in_apparent_wind = r[VR_kite_apparent_wind_includes_stretch] != 0.0 ? 1.0 : 0.0;
    /* unit.KiteUnit.reeling_constants */
    double *rc = s->reel;
    rc[R_KITE_MASS] = r[VR_kite_mass_kg];
    rc[R_TETHER_MASS] = r[VR_kite_tether_density_kg_m3] * PI * pow(r[VR_kite_tether_diameter_m], 2) / 8.0;
    rc[R_STIFFNESS_LENGTH] = r[VR_kite_tether_breaking_load_n] / r[VR_kite_tether_breaking_strain];
    rc[R_KITE_DRAG] = r[VR_kite_drag_coefficient];
    rc[R_TETHER_DRAG] = r[VR_kite_tether_drag_coefficient] * r[VR_kite_tether_diameter_m] /
                        (4.0 * r[VR_kite_area_m2]);
    rc[R_LIFT] = r[VR_kite_lift_coefficient];
    rc[R_LIFT_DEPOWERED] = r[VR_kite_depowered_lift_coefficient];
    rc[R_DRAG_DEPOWERED] = r[VR_kite_depowered_drag_coefficient];
    rc[R_TH_MINUS] = r[VR_planner_target_minus_0];
    rc[R_PH_MINUS] = r[VR_planner_target_minus_1];
    rc[R_TH_PLUS] = r[VR_planner_target_plus_0];
    rc[R_PH_PLUS] = r[VR_planner_target_plus_1];
    rc[R_TH_RETRACT] = r[VR_planner_retraction_elevation_rad];
    rc[R_SPAN_RETRACT] = r[VR_planner_retraction_span_factor];

    /* unit.KiteUnit.reset */
    v3 e = exit_point(r), ev = exit_velocity(r);
    double th0 = r[VR_kite_initial_elevation_rad], ph0 = r[VR_kite_initial_azimuth_rad];
    double course = r[VR_kite_initial_course_rad];
    double speed = awe_is_null(c, VR_kite_initial_speed_m_s)
                       ? crosswind(k->wind_x, th0, k->lift_coefficient, cd_eq)
                       : r[VR_kite_initial_speed_m_s];
    double force = 0.5 * r[VR_kite_air_density_kg_m3] * r[VR_kite_area_m2] * pow(speed, 2) *
                   hypot(k->lift_coefficient, cd_eq);
    double fmax = 0.8 * r[VR_kite_tether_breaking_load_n];
    force = force < fmax ? force : fmax;
    double dist = L + force / stiffness;
    v3 e_r = {cos(th0) * cos(ph0), cos(th0) * sin(ph0), sin(th0)};
    v3 e_th = {-sin(th0) * cos(ph0), -sin(th0) * sin(ph0), cos(th0)};
    v3 e_ph = {-sin(ph0), cos(ph0), 0.0};
    s->x[0] = e.x + dist * e_r.x;
    s->x[1] = e.y + dist * e_r.y;
    s->x[2] = e.z + dist * e_r.z;
    double cc = cos(course), sc = sin(course);
    s->x[3] = ev.x + speed * (cc * e_th.x + sc * e_ph.x);
    s->x[4] = ev.y + speed * (cc * e_th.y + sc * e_ph.y);
    s->x[5] = ev.z + speed * (cc * e_th.z + sc * e_ph.z);
    s->ctrl[C_TARGET] = sin(course) >= 0.0 ? 1.0 : -1.0;
    s->ctrl[C_PHI_PREV] = NAN;
    s->ctrl[C_T_CROSS] = -1.0;
    s->ctrl[C_V_BAR] = awe_is_null(c, VR_planner_initial_mean_speed_m_s)
                           ? crosswind(k->wind_x, k->theta_minus, k->lift_coefficient, cd_eq)
                           : r[VR_planner_initial_mean_speed_m_s];
    s->ctrl[C_TH_MINUS] = k->theta_minus;
    s->ctrl[C_PH_MINUS] = k->phi_minus;
    s->ctrl[C_TH_PLUS] = k->theta_plus;
    s->ctrl[C_PH_PLUS] = k->phi_plus;
    s->ctrl[C_SPAN] = k->phi_plus - k->phi_minus;
    int64_t t0 = seconds_to_ns(c->t0);
    s->clock[0] = t0;
    s->clock[1] = t0;
    s->built = 1;
    return 0;
}

void unit_refresh(awe_instance *c) {
    kite_state *s = c->unit;
    if (!s->built) return;
    v3 e = exit_point(c->r);
    if (c->initialized) { /* direct feedthrough: only the tether force follows the exit point */
        v3 u;
        v3 p = {s->x[0], s->x[1], s->x[2]};
        double ft = tether_force(p, e, &s->k, &u);
        c->r[VR_tether_force_magnitude] = ft;
        c->r[VR_tether_force_x] = ft * u.x;
        c->r[VR_tether_force_y] = ft * u.y;
        c->r[VR_tether_force_z] = ft * u.z;
        return;
    }
    write_outputs(s, e, c->r);
}

fmi2Status unit_step(awe_instance *c, double t, double h) {
    kite_state *s = c->unit;
    double *r = c->r;
    int64_t h_ns = seconds_to_ns(h);
    if (h_ns <= 0) {
        awe_fail(c, "step from t = %.9g s failed: step size must be positive, got %g s", t, h);
        return fmi2Discard;
    }
    if (h_ns % s->dt_ns && h_ns != s->warned_h_ns) {
        s->warned_h_ns = h_ns;
        awe_log(c, fmi2Warning, "kite unit: step %.9g s is not a multiple of the internal step "
                "%.9g s; using %lld equal internal steps", h, s->dt_ns * 1e-9,
                (long long)((h_ns + s->dt_ns - 1) / s->dt_ns));
    }
    v3 e0 = exit_point(r), ev = exit_velocity(r);
    /* unit.KiteUnit.step: the fixed-length kernel unless reeling or depowered */
    double reel_speed = r[VR_tether_reel_speed], depower = r[VR_control_depower];
    int status = needs_reeling(s, reel_speed, depower)
                     ? advance_reeling(s, h_ns, e0, ev, reel_speed, depower)
                     : advance(s, h_ns, e0, ev);
    double tau = h_ns * 1e-9;
    v3 e_end = {e0.x + ev.x * tau, e0.y + ev.y * tau, e0.z + ev.z * tau};
    write_outputs(s, e_end, r);
    double time_s = s->clock[0] * 1e-9;
    /* unit.KiteUnit._check_health, in its order */
    if ((status != STATUS_OK || (s->ctrl[C_OVERLOAD] != 0.0 && !s->overload_reported)) &&
        s->k.length <= 1.0) {
        awe_fail(c, "step from t = %.9g s failed: tether reeled in to %.2f m at t = %.3f s", t,
                 s->k.length, time_s);
        return fmi2Discard;
    }
    if (status == STATUS_NOT_FINITE) {
        awe_fail(c, "step from t = %.9g s failed: kite state is not finite at t = %.3f s", t, time_s);
        return fmi2Discard;
    }
    if (status == STATUS_CRASH) {
        awe_fail(c, "step from t = %.9g s failed: the kite came down below the tether exit point "
                 "(crash)", t);
        return fmi2Discard;
    }
    if (s->ctrl[C_OVERLOAD] != 0.0 && !s->overload_reported) {
        s->overload_reported = 1;
        double fmax = s->ctrl[C_F_MAX];
        if (s->overload_stop) {
            awe_fail(c, "step from t = %.9g s failed: tether force %.1f kN exceeded the breaking "
                     "load %.1f kN", t, fmax / 1e3, s->k.breaking_load / 1e3);
            return fmi2Discard;
        }
        awe_log(c, fmi2Warning, "t = %.2f s: tether force %.1f kN exceeded the breaking load %.1f kN",
                time_s, fmax / 1e3, s->k.breaking_load / 1e3);
    }
    return fmi2OK;
}

size_t unit_state_size(awe_instance *c) {
    (void)c;
    return sizeof(kite_state);
}

void unit_state_save(awe_instance *c, char *dst) { memcpy(dst, c->unit, sizeof(kite_state)); }

int unit_state_load(awe_instance *c, const char *src, size_t n) {
    kite_state tmp;
    if (n != sizeof tmp) return -1;
    memcpy(&tmp, src, n);
    if (tmp.version != UNIT_STATE_VERSION) return -1;
    memcpy(c->unit, &tmp, n);
    return 0;
}
