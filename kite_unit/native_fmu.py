"""The kite unit as the compiled kernels of its native FMU (``AWEKite``, no Python at run time).

The native FMU's physics is this unit's numba code compiled ahead of time into a native
object (``orchestrator.interop.numba_native``); a unit-agnostic C glue
(``fmus/native/fmi2_glue.c``, ``fmus/native/kernel_unit.c``) owns the FMI variables and
calls three entry points, built by :func:`fmu_entry_points` for the FMU's variables:

``awe_unit_setup(double *r, double *s, double t0) -> int32``
    Check the parameters the records check beyond their ranges, pack the constants and
    set the initial state (:func:`kite_unit.dynamics.set_up`,
    :func:`kite_unit.dynamics.initial_state`) at the exit point of the inputs, the clock
    at ``t0`` [s].
``awe_unit_refresh(double *r, double *s, int32 initialized) -> int32``
    The outputs for the current inputs: all of them before the initialization ends, then
    only the tether force (direct feedthrough from the exit point).
``awe_unit_step(double *r, double *s, double t, double h) -> int32``
    One caller step of ``h`` [s] (:func:`kite_unit.dynamics.step_reeling_packed`) and the
    health checks of :meth:`kite_unit.unit.KiteUnit._check_health`, in their order.

``r`` holds the FMU's values by value reference (a String parameter as the index of its
choice, set by the glue); ``s`` is the unit's state (:data:`STATE_SIZE` float64 slots,
integer slots read through an int64 view). Return value: 0 OK, 1 warning, 3 error. An
entry point reports what went wrong as messages in ``s`` (code and four numbers,
:data:`MESSAGES` holds the texts as C formats); the glue logs them and fails the call
on an error.

Kernel coding rules (``docs/architecture.md``): no exceptions, no allocation, no other
cfunc called, ``error_model="numpy"``, math from libm only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from kite_unit import dynamics as dyn
from kite_unit.ports import EXIT_POINT_PORTS, FORCE_COLUMNS, OUTPUT_COLUMNS, OUTPUTS, REELING_PORTS

#: Status codes of the entry points.
OK, WARNING, ERROR = 0, 1, 3

# Unit state layout (float64 slots; the integer ones through an int64 view).
S_BUILT = 0  # set-up done (int)
S_DT_NS = 1  # internal step [ns] (int)
S_TS_NS = 2  # controller sample time [ns] (int)
S_WARNED_H_NS = 3  # the last caller step warned about as not a multiple [ns] (int)
S_OVERLOAD_REPORTED = 4  # the overload has been reported (int)
S_OVERLOAD_STOP = 5  # overload_action is stop (int)
S_CLOCK = 6  # the unit's clock: time, next controller sample [ns] (2 int)
S_X = 8  # kite state [p, v] (6)
S_CTRL = S_X + 6  # controller state (dyn.N_CTRL)
S_PACKED = S_CTRL + dyn.N_CTRL  # packed constants
S_REEL = S_PACKED + len(dyn.KiteConstants._fields)  # reeling constants (dyn.N_REEL)
S_NOMINAL = S_REEL + dyn.N_REEL  # packed constants at the nominal length
S_P = S_NOMINAL + len(dyn.KiteConstants._fields)  # parameter vector (dyn.N_PARAMETERS)
S_MSG_COUNT = S_P + dyn.N_PARAMETERS  # messages of the last call
S_MSG = S_MSG_COUNT + 1  # MSG_MAX records of (code, 4 numbers)
MSG_MAX = 4
MSG_WIDTH = 5
STATE_SIZE = S_MSG + MSG_MAX * MSG_WIDTH

#: Message code -> (severity, C format of the four numbers of the record). Severity
#: "error" fails the call (the glue prefixes the model name), "warning" is logged. A
#: parameter value is printed with 16 digits (0.4, not the 17-digit 0.40000000000000002).
MESSAGES: dict[int, tuple[str, str]] = {
    1: (
        "error",
        "invalid parameters: planner: target_minus[0] = %.16g rad: the elevation theta "
        "must lie in (0, pi/2) (above the horizon, below the zenith)",
    ),
    2: (
        "error",
        "invalid parameters: planner: target_plus[0] = %.16g rad: the elevation theta "
        "must lie in (0, pi/2) (above the horizon, below the zenith)",
    ),
    3: (
        "error",
        "invalid parameters: planner: target_minus[1] = %.16g rad: the azimuth phi must "
        "lie in (-pi/2, pi/2) (downwind of the exit point)",
    ),
    4: (
        "error",
        "invalid parameters: planner: target_plus[1] = %.16g rad: the azimuth phi must "
        "lie in (-pi/2, pi/2) (downwind of the exit point)",
    ),
    5: (
        "error",
        "invalid parameters: planner: target_minus azimuth %.16g must be below "
        "target_plus azimuth %.16g (Algorithm 1 assumes phi- < phi+)",
    ),
    6: ("error", "invalid parameters: planner: span_min_rad must not exceed span_max_rad"),
    7: (
        "error",
        "invalid parameters: controller sample time %.16g s is not a multiple of the "
        "internal step %.16g s",
    ),
    8: ("error", "step from t = %.9g s failed: step size must be positive, got %g s"),
    9: (
        "warning",
        "kite unit: step %.9g s is not a multiple of the internal step %.9g s; using %.0f "
        "equal internal steps",
    ),
    10: ("error", "step from t = %.9g s failed: tether reeled in to %.2f m at t = %.3f s"),
    11: ("error", "step from t = %.9g s failed: kite state is not finite at t = %.3f s"),
    12: (
        "error",
        "step from t = %.9g s failed: the kite came down below the tether exit point (crash)",
    ),
    13: (
        "error",
        "step from t = %.9g s failed: tether force %.1f kN exceeded the breaking load %.1f kN",
    ),
    14: ("warning", "t = %.2f s: tether force %.1f kN exceeded the breaking load %.1f kN"),
}

#: The C signatures of the entry points (numba type strings).
SIGNATURES: dict[str, str] = {
    "awe_unit_setup": "int32(voidptr, voidptr, float64)",
    "awe_unit_refresh": "int32(voidptr, voidptr, int32)",
    "awe_unit_step": "int32(voidptr, voidptr, float64, float64)",
}

_N_CONST = len(dyn.KiteConstants._fields)


def fmu_entry_points(
    variables: Sequence[tuple[str, Sequence[str]]], n_values: int
) -> dict[str, Callable[..., Any]]:
    """The Python functions of the entry points (to be compiled as cfuncs of
    :data:`SIGNATURES`) for the FMU variables ``variables`` (name and choices, in
    value-reference order; ``n_values`` of them).

    Every value reference and choice index is a constant of the compiled code.
    """
    from numba import carray, njit

    vr = {name: i for i, (name, _) in enumerate(variables)}
    choices = {name: tuple(c) for name, c in variables}
    pv = tuple(vr[n] for n in dyn.PARAMETER_VECTOR)
    flag = tuple(
        choices[n].index(dyn.PARAMETER_FLAGS[n]) if n in dyn.PARAMETER_FLAGS else -1
        for n in dyn.PARAMETER_VECTOR
    )
    e_vr = tuple(vr[n] for n in EXIT_POINT_PORTS)
    out0 = vr[OUTPUTS[0].name]
    if tuple(vr[p.name] for p in OUTPUTS) != tuple(range(out0, out0 + dyn.N_OUT)):
        raise ValueError("the kite's outputs must have consecutive value references")
    reel_vr, depower_vr = (vr[n] for n in REELING_PORTS)
    stop = choices["kite.overload_action"].index("stop")
    overload_vr = vr["kite.overload_action"]
    dt_vr, ts_vr = vr["kite.internal_step_s"], vr["controller.sample_time_s"]
    e0, e1, e2, v0, v1, v2 = e_vr
    f0 = out0 + OUTPUT_COLUMNS.index(FORCE_COLUMNS[0])  # magnitude, x, y, z
    n_p = dyn.N_PARAMETERS
    length_slot = S_PACKED + dyn.KiteConstants._fields.index("length")
    breaking_slot = S_PACKED + dyn.KiteConstants._fields.index("breaking_load")
    size = STATE_SIZE
    pi = np.pi

    @njit(error_model="numpy")
    def message(s, code, a0, a1, a2, a3):
        k = np.int64(s[S_MSG_COUNT])
        if k < MSG_MAX:
            m = S_MSG + k * MSG_WIDTH
            s[m] = code
            s[m + 1] = a0
            s[m + 2] = a1
            s[m + 3] = a2
            s[m + 4] = a3
            s[S_MSG_COUNT] = k + 1

    @njit(error_model="numpy")
    def to_ns(seconds):
        return np.int64(np.rint(seconds * 1e9))  # half to even, like Python's round

    def setup(r_ptr, s_ptr, t0):
        r = carray(r_ptr, n_values, np.float64)
        s = carray(s_ptr, size, np.float64)
        iv = carray(s_ptr, size, np.int64)
        s[S_MSG_COUNT] = 0.0
        iv[S_BUILT] = 0
        p = s[S_P : S_P + n_p]
        for i in range(n_p):
            value = r[pv[i]]
            if flag[i] >= 0:
                value = 1.0 if value == flag[i] else 0.0
            p[i] = value
        # the planner record's own checks (PlannerParameters.__post_init__)
        for j in range(2):
            theta = p[dyn.P_TARGETS + 2 * j]
            if not (0.0 < theta < pi / 2):
                message(s, 1 + j, theta, 0.0, 0.0, 0.0)
                return ERROR
        for j in range(2):
            phi = p[dyn.P_TARGETS + 2 * j + 1]
            if not (-pi / 2 < phi < pi / 2):
                message(s, 3 + j, phi, 0.0, 0.0, 0.0)
                return ERROR
        if not p[dyn.P_TARGETS + 1] < p[dyn.P_TARGETS + 3]:
            message(s, 5, p[dyn.P_TARGETS + 1], p[dyn.P_TARGETS + 3], 0.0, 0.0)
            return ERROR
        if p[dyn.P_SPAN_MIN] > p[dyn.P_SPAN_MAX]:
            message(s, 6, 0.0, 0.0, 0.0, 0.0)
            return ERROR
        dt_ns = to_ns(r[dt_vr])
        ts_ns = to_ns(r[ts_vr])
        if dt_ns <= 0 or ts_ns % dt_ns != 0:
            message(s, 7, r[ts_vr], r[dt_vr], 0.0, 0.0)
            return ERROR
        iv[S_DT_NS] = dt_ns
        iv[S_TS_NS] = ts_ns
        iv[S_WARNED_H_NS] = 0
        iv[S_OVERLOAD_REPORTED] = 0
        iv[S_OVERLOAD_STOP] = 1 if r[overload_vr] == stop else 0
        nominal = s[S_NOMINAL : S_NOMINAL + _N_CONST]
        dyn.set_up(p, nominal, s[S_REEL : S_REEL + dyn.N_REEL])
        a = s[S_PACKED : S_PACKED + _N_CONST]
        for j in range(_N_CONST):
            a[j] = nominal[j]
        dyn.initial_state(
            p,
            a,
            s[S_X : S_X + 6],
            s[S_CTRL : S_CTRL + dyn.N_CTRL],
            iv[S_CLOCK : S_CLOCK + 2],
            (r[e0], r[e1], r[e2]),
            (r[v0], r[v1], r[v2]),
            to_ns(t0),
        )
        iv[S_BUILT] = 1
        return OK

    def refresh(r_ptr, s_ptr, initialized):
        r = carray(r_ptr, n_values, np.float64)
        s = carray(s_ptr, size, np.float64)
        iv = carray(s_ptr, size, np.int64)
        s[S_MSG_COUNT] = 0.0
        if iv[S_BUILT] == 0:
            return OK
        e = (r[e0], r[e1], r[e2])
        x = s[S_X : S_X + 6]
        a = s[S_PACKED : S_PACKED + _N_CONST]
        if initialized != 0:  # direct feedthrough: only the tether force follows the exit point
            ft, fx, fy, fz = dyn.tether_force_packed(x, a, e)
            r[f0] = ft
            r[f0 + 1] = fx
            r[f0 + 2] = fy
            r[f0 + 3] = fz
            return OK
        dyn.write_outputs_packed(
            x,
            s[S_CTRL : S_CTRL + dyn.N_CTRL],
            iv[S_CLOCK : S_CLOCK + 2],
            a,
            e,
            r[out0 : out0 + dyn.N_OUT],
        )
        return OK

    def step(r_ptr, s_ptr, t, h):
        r = carray(r_ptr, n_values, np.float64)
        s = carray(s_ptr, size, np.float64)
        iv = carray(s_ptr, size, np.int64)
        s[S_MSG_COUNT] = 0.0
        h_ns = to_ns(h)
        if h_ns <= 0:
            message(s, 8, t, h, 0.0, 0.0)
            return ERROR
        dt_ns = iv[S_DT_NS]
        status = OK
        if h_ns % dt_ns != 0 and h_ns != iv[S_WARNED_H_NS]:
            iv[S_WARNED_H_NS] = h_ns
            message(s, 9, h, dt_ns * 1e-9, float((h_ns + dt_ns - 1) // dt_ns), 0.0)
            status = WARNING
        ctrl = s[S_CTRL : S_CTRL + dyn.N_CTRL]
        clock = iv[S_CLOCK : S_CLOCK + 2]
        kernel_status = dyn.step_reeling_packed(
            s[S_X : S_X + 6],
            ctrl,
            clock,
            s[S_PACKED : S_PACKED + _N_CONST],
            s[S_REEL : S_REEL + dyn.N_REEL],
            h_ns,
            dt_ns,
            iv[S_TS_NS],
            (r[e0], r[e1], r[e2]),
            (r[v0], r[v1], r[v2]),
            r[reel_vr],
            r[depower_vr],
            r[out0 : out0 + dyn.N_OUT],
        )
        time_s = clock[dyn.K_TIME] * 1e-9
        overload = ctrl[dyn.C_OVERLOAD] != 0.0 and iv[S_OVERLOAD_REPORTED] == 0
        # KiteUnit._check_health, in its order
        if (kernel_status != dyn.STATUS_OK or overload) and s[length_slot] <= 1.0:
            message(s, 10, t, s[length_slot], time_s, 0.0)
            return ERROR
        if kernel_status == dyn.STATUS_NOT_FINITE:
            message(s, 11, t, time_s, 0.0, 0.0)
            return ERROR
        if kernel_status == dyn.STATUS_CRASH:
            message(s, 12, t, 0.0, 0.0, 0.0)
            return ERROR
        if overload:
            iv[S_OVERLOAD_REPORTED] = 1
            f_max = ctrl[dyn.C_F_MAX]
            if iv[S_OVERLOAD_STOP] != 0:
                message(s, 13, t, f_max / 1e3, s[breaking_slot] / 1e3, 0.0)
                return ERROR
            message(s, 14, time_s, f_max / 1e3, s[breaking_slot] / 1e3, 0.0)
            status = WARNING
        return status

    return {"awe_unit_setup": setup, "awe_unit_refresh": refresh, "awe_unit_step": step}


__all__ = [
    "MESSAGES",
    "SIGNATURES",
    "STATE_SIZE",
    "fmu_entry_points",
]
