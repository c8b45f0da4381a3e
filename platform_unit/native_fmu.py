"""The platform unit as the compiled kernels of its native FMU (``SparPlatform``).

The native FMU's physics is this unit's numba code compiled ahead of time into a native
object (``orchestrator.interop.numba_native``); the unit-agnostic C glue
(``fmus/native/fmi2_glue.c``, ``fmus/native/kernel_unit.c``) owns the FMI variables,
loads the build's resource blob and calls four entry points, built by
:func:`fmu_entry_points` for the FMU's variables:

``awe_unit_size(double *r, double *res) -> int64``
    The slots (float64) of the unit's buffer for the parameters ``r`` and the resource
    blob ``res`` (-1 if the parameters give no record: the set-up then says why). The
    glue allocates the buffer (zeroed), copies the blob to :data:`S_RESOURCE` and writes
    the buffer's length to :data:`S_SIZE` before each set-up.
``awe_unit_setup(double *r, double *s, double t0) -> int32``
    Check what the records check beyond their ranges, realise the wave record
    (:mod:`platform_unit.waves`: the same kernels as the process) unless the parameters
    are those of the record already in the buffer, and start at rest at t = 0.
``awe_unit_refresh(double *r, double *s, int32 initialized) -> int32``
    Nothing: the platform has no direct feedthrough (its outputs are written by the
    set-up and the steps).
``awe_unit_step(double *r, double *s, double t, double h) -> int32``
    One caller step of ``h`` [s]: :func:`platform_unit.kernel.advance` over its internal
    steps, as :meth:`platform_unit.cummins.CumminsModel.step`.

Buffer layout (float64 slots; the integer ones through an int64 view): the fixed part
(``S_*``, :func:`layout`: header, messages, the kernel work vectors, the parameters of
the record in the buffer and the state x; the FMU state saves this part), then the
resource blob (``R_*``: the step matrix [Phi | G_0 | G_b | G_a] transposed, X(omega) at the wave
heading, the drag description, the kinematics' heights, the mooring rows: what the build
computes with scipy and the hydrodynamic database, :func:`resource_blob`), then the
record and the realisation's work arrays (:func:`_record_layout`).

Kernel coding rules (``docs/architecture.md``): no exceptions, no allocation, no other
cfunc called, ``error_model="numpy"``, math from libm only, no fastmath.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from platform_unit import fft as _fft
from platform_unit import kernel as _k
from platform_unit import waves as _w
from platform_unit._jit import njit
from platform_unit.parameters import BREAKING_STEEPNESS, GRAVITY_M_S2

#: Status codes of the entry points.
OK, WARNING, ERROR = 0, 1, 3

# Fixed part of the buffer (float64 slots; the integer ones through an int64 view).
S_SIZE = 0  # buffer length [slots] (int, written by the glue)
S_BUILT = 1  # a record is realised (int)
S_K = 2  # internal steps done (int)
S_WARNED_H_NS = 3  # the last caller step warned about as not a multiple [ns] (int)
S_N_REC = 4  # samples of the record (int)
S_NK = 5  # wave components K (int)
S_FOLLOWS = 6  # the exit point follows the platform's rotation (int)
S_MSG_COUNT = 7  # messages of the last call
S_MSG = 8  # MSG_MAX records of (code, 4 numbers)
MSG_MAX = 4
MSG_WIDTH = 5
S_WS = S_MSG + MSG_MAX * MSG_WIDTH  # kernel work vector (kernel.WS_SIZE)
S_U = S_WS + _k.WS_SIZE  # generalised tether force (6)
S_FD = S_U + 6  # held force of an internal step (6)
S_PARAMS = S_FD + 6  # the parameter values of the record in the buffer (n_values)

#: Resource blob header (float64 slots): its magic number and version, the sizes, dt, g.
R_MAGIC, R_VERSION, R_N, R_NW, R_NDRAG, R_NDEPTH, R_VISCOUS, R_KIN, R_DT, R_G = range(10)
R_DATA = 10
RESOURCE_MAGIC = 1095193676.0  # "AWEL" as a number
RESOURCE_VERSION = 4.0

#: Length of the record when ``waves.record_length_s`` is null (:data:`waves.DEFAULT_RECORD_S`).
DEFAULT_RECORD_S = _w.DEFAULT_RECORD_S

#: Message code -> (severity, C format of the four numbers of the record).
MESSAGES: dict[int, tuple[str, str]] = {
    1: ("error", "the platform unit starts at t = 0 (got start time %.17g)"),
    2: (
        "error",
        "invalid parameters: simulation.duration_s = %.17g: expected a value > 0 s",
    ),
    3: (
        "error",
        "invalid parameters: waves: significant_height_m = %.17g m at peak_period_s = "
        "%.17g s is a steepness Hs / lambda_p = %.3g, beyond the breaking limit %.3g of "
        "waves",
    ),
    4: ("error", "invalid parameters: wave record of %g s is too short for dt = %g s"),
    5: (
        "warning",
        "SparPlatform: the run (%g s) is longer than its wave record (%g s): the sea state "
        "repeats every %g s (set waves.record_length_s for a longer record)",
    ),
    6: (
        "warning",
        "SparPlatform: caller step %.6g s is not a multiple of the internal step %.6g s; "
        "using %.0f internal steps",
    ),
    7: ("error", "the resources are not those of this FMU (platform resource version %g)"),
    8: (
        "error",
        "the buffer of %.0f slots is smaller than the %.0f the wave record needs",
    ),
}

#: The C signatures of the entry points (numba type strings).
SIGNATURES: dict[str, str] = {
    "awe_unit_size": "int64(voidptr, voidptr)",
    "awe_unit_setup": "int32(voidptr, voidptr, float64)",
    "awe_unit_refresh": "int32(voidptr, voidptr, int32)",
    "awe_unit_step": "int32(voidptr, voidptr, float64, float64)",
}

#: The resource file the glue loads into the buffer.
RESOURCE_FILE = "platform.bin"


def layout(n_values: int, n_states: int) -> dict[str, int]:
    """The fixed part of the buffer: where the state x is, the size of the part the FMU
    state saves (``state_size``) and where the resource blob starts (the same)."""
    s_x = S_PARAMS + n_values
    size = s_x + n_states
    return {"x": s_x, "state_size": size, "resource": size}


def kernel_header(variables: Sequence[Any], n_values: int, n_states: int) -> dict[str, Any]:
    """What the glue needs to know (``awe_kernel.h``): the fixed part's size, the message
    slots, the size slot and the resource."""
    return {
        "state_size": layout(n_values, n_states)["state_size"],
        "msg_count": S_MSG_COUNT,
        "msg0": S_MSG,
        "size_slot": S_SIZE,
        "resource": RESOURCE_FILE,
    }


def resource_blob(
    step_matrix: np.ndarray,
    dt: float,
    omega_db: np.ndarray,
    excitation: np.ndarray,
    drag: np.ndarray | None,
    kinematics: tuple[np.ndarray, np.ndarray, float] | None,
    mooring_rows: np.ndarray,
) -> np.ndarray:
    """The resource blob (float64, little endian when written): the header ``R_*``, then
    the step matrix transposed (n + 18, n: as :func:`platform_unit.kernel.advance` takes
    it), omega of the database (nw), Re and Im X(omega) at the wave heading (nw x 6
    each), the drag description (or nothing), the heights and vertical flags of the
    kinematics points (n_depth each) and the mooring rows (3 x 12).

    ``drag`` None: the linear model; ``kinematics`` None: the drag in still water.
    """
    n = step_matrix.shape[0]
    drag_a = np.zeros(0) if drag is None else np.asarray(drag, dtype=float)
    depth, vertical, g = kinematics if kinematics is not None else (np.zeros(0), np.zeros(0), 0)
    head = np.zeros(R_DATA)
    head[R_MAGIC], head[R_VERSION] = RESOURCE_MAGIC, RESOURCE_VERSION
    head[R_N], head[R_NW], head[R_NDRAG], head[R_NDEPTH] = n, omega_db.size, drag_a.size, depth.size
    head[R_VISCOUS] = float(drag is not None)
    head[R_KIN] = float(kinematics is not None)
    head[R_DT], head[R_G] = dt, g
    parts = [
        head,
        np.ascontiguousarray(step_matrix.T).ravel(),  # as the kernel takes it
        omega_db,
        np.ascontiguousarray(excitation.real).ravel(),
        np.ascontiguousarray(excitation.imag).ravel(),
        drag_a,
        depth,
        vertical,
        np.asarray(mooring_rows, dtype=float).ravel(),
    ]
    return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])


@njit(error_model="numpy")
def _resource_offsets(res, r0):
    """Offsets (from the buffer's start, the blob at ``r0``) of the blob's arrays."""
    n = np.int64(res[r0 + R_N])
    nw = np.int64(res[r0 + R_NW])
    nd = np.int64(res[r0 + R_NDRAG])
    ndep = np.int64(res[r0 + R_NDEPTH])
    o_m = r0 + R_DATA
    o_w = o_m + n * (n + 18)
    o_xr = o_w + nw
    o_xi = o_xr + 6 * nw
    o_drag = o_xi + 6 * nw
    o_depth = o_drag + nd
    o_vert = o_depth + ndep
    o_moor = o_vert + ndep
    end = o_moor + 36
    return n, nw, nd, ndep, o_m, o_w, o_xr, o_xi, o_drag, o_depth, o_vert, o_moor, end


@njit(error_model="numpy")
def _record_layout(end, n, n_rec, nk, ncol):
    """Offsets of the record and the work arrays after the blob (ending at ``end``):
    the next state and a scratch state (n each), the elevation (n_rec), the excitation
    (n_rec x 6), the kinematics (n_rec x ncol, single precision: two to a slot), the
    components (omega, S, Re Z, Im Z: K each), the normals (2 K), three coefficient
    arrays (K each) and the transforms' work; then the total."""
    o_new = end
    o_work = o_new + n
    o_elev = o_work + n
    o_exc = o_elev + n_rec
    o_kin = o_exc + 6 * n_rec
    o_om = o_kin + (n_rec * ncol + 1) // 2
    o_sp = o_om + nk
    o_zr = o_sp + nk
    o_zi = o_zr + nk
    o_nrm = o_zi + nk
    o_c = o_nrm + 2 * nk
    o_fft = o_c + 3 * nk
    total = o_fft + _fft.synthesis_size(n_rec)
    return o_new, o_work, o_elev, o_exc, o_kin, o_om, o_sp, o_zr, o_zi, o_nrm, o_c, o_fft, total


def fmu_entry_points(
    variables: Sequence[tuple[str, Sequence[str]]], n_values: int, n_states: int
) -> dict[str, Callable[..., Any]]:
    """The Python functions of the entry points (to be compiled as cfuncs of
    :data:`SIGNATURES`) for the FMU variables ``variables`` (name and choices, in
    value-reference order; ``n_values`` of them) and ``n_states`` states (those of the
    resource blob the build writes).

    Every value reference is a constant of the compiled code.
    """
    from numba import carray

    from platform_unit.ports import FMU_OUTPUTS, INPUTS

    vr = {name: i for i, (name, _) in enumerate(variables)}
    out0 = vr[FMU_OUTPUTS[0].name]
    if tuple(vr[p.name] for p in FMU_OUTPUTS) != tuple(range(out0, out0 + len(FMU_OUTPUTS))):
        raise ValueError("the platform's outputs must have consecutive value references")
    f_vr = tuple(vr[p.name] for p in INPUTS[:3])
    f0, f1, f2 = f_vr
    v_exit, v_state = vr["exit_point.x"], vr["platform.surge"]
    v_moor, v_wave, v_exc = vr["mooring.force.x"], vr["wave.elevation"], vr["wave.excitation.surge"]
    v_p0, v_p1, v_p2 = (vr[f"platform.exit_point_m[{i}]"] for i in range(3))
    v_follows = vr["platform.exit_point_follows_rotation"]
    v_enabled, v_hs = vr["waves.enabled"], vr["waves.significant_height_m"]
    v_tp, v_gamma, v_seed = vr["waves.peak_period_s"], vr["waves.gamma"], vr["waves.seed"]
    v_rec, v_wmax = vr["waves.record_length_s"], vr["waves.max_frequency_rad_s"]
    v_duration = vr["simulation.duration_s"]
    p_first = out0 + len(FMU_OUTPUTS)  # the parameters follow the outputs
    if any(vr[p.name] >= p_first for p in INPUTS):
        raise ValueError("the platform's inputs must come before its outputs")
    lay = layout(n_values, n_states)
    s_x, r0 = lay["x"], lay["resource"]
    pi = np.pi
    default_record = DEFAULT_RECORD_S
    breaking, g_steep = BREAKING_STEEPNESS, GRAVITY_M_S2
    magic, version = RESOURCE_MAGIC, RESOURCE_VERSION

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
    def record_of(r, res, r_base):
        """(n_rec, K, ncol) of the parameters (n_rec -1: no record)."""
        t_rec = r[v_rec] if r[v_rec] >= 0.0 else default_record
        dt = res[r_base + R_DT]
        n_rec = _w.record_samples(t_rec, dt)
        if n_rec < 0:
            return n_rec, 0, 0
        ends = _resource_offsets(res, r_base)
        w_db = res[ends[5] + ends[1] - 1]  # the database's highest frequency
        nk, _, _ = _w.components(n_rec, dt, r[v_wmax], w_db)
        ncol = ends[3] if res[r_base + R_VISCOUS] != 0.0 and res[r_base + R_KIN] != 0.0 else 0
        return n_rec, nk, ncol

    @njit(error_model="numpy")
    def write_outputs(r, s, iv, n_rec, o_elev, o_exc, o_moor):
        x = s[s_x : s_x + n_states]
        ws = s[S_WS : S_WS + _k.WS_SIZE]
        for j in range(6):
            r[v_exit + j] = ws[_k.WS_EXIT + j]
        for j in range(12):
            r[v_state + j] = x[j]
        _k.mooring_force(x, s[o_moor : o_moor + 36], r[v_moor : v_moor + 3])
        row = iv[S_K] % n_rec
        r[v_wave] = s[o_elev + row]
        for j in range(6):
            r[v_exc + j] = s[o_exc + 6 * row + j]

    def size(r_ptr, res_ptr):
        res0 = carray(res_ptr, R_DATA, np.float64)
        if res0[R_MAGIC] != magic or res0[R_VERSION] != version:
            return -1  # (not read further: the set-up says what it is)
        n = np.int64(res0[R_N])
        nw = np.int64(res0[R_NW])
        total = R_DATA + n * (n + 18) + 13 * nw + np.int64(res0[R_NDRAG])
        total += 2 * np.int64(res0[R_NDEPTH]) + 36
        res = carray(res_ptr, total, np.float64)
        r = carray(r_ptr, n_values, np.float64)
        n_rec, nk, ncol = record_of(r, res, 0)
        if n_rec < 0:
            return -1
        return _record_layout(r0 + total, n_states, n_rec, nk, ncol)[-1]

    def setup(r_ptr, s_ptr, t0):
        r = carray(r_ptr, n_values, np.float64)
        length = carray(s_ptr, 1, np.int64)[S_SIZE]
        s = carray(s_ptr, length, np.float64)
        iv = carray(s_ptr, length, np.int64)
        fv = carray(s_ptr, 2 * length, np.float32)
        s[S_MSG_COUNT] = 0.0
        if t0 != 0.0:
            message(s, 1, t0, 0.0, 0.0, 0.0)
            return ERROR
        if not r[v_duration] > 0.0:
            message(s, 2, r[v_duration], 0.0, 0.0, 0.0)
            return ERROR
        tp, hs = r[v_tp], r[v_hs]
        steepness = hs / (g_steep * tp**2 / (2.0 * pi))
        enabled = r[v_enabled] != 0.0
        if enabled and steepness > breaking:
            message(s, 3, hs, tp, steepness, breaking)
            return ERROR
        if length < r0 + R_DATA or s[r0 + R_MAGIC] != magic or s[r0 + R_VERSION] != version:
            message(s, 7, s[r0 + R_VERSION] if length >= r0 + R_DATA else 0.0, 0.0, 0.0, 0.0)
            return ERROR
        ends = _resource_offsets(s, r0)
        nw, ndep = ends[1], ends[3]
        o_w, o_xr, o_xi = ends[5], ends[6], ends[7]
        o_depth, o_vert, o_moor, end = ends[9], ends[10], ends[11], ends[12]
        dt = s[r0 + R_DT]
        t_rec = r[v_rec] if r[v_rec] >= 0.0 else default_record
        n_rec, nk, ncol = record_of(r, s, r0)
        if n_rec < 0:
            message(s, 4, t_rec, dt, 0.0, 0.0)
            return ERROR
        lay_r = _record_layout(end, n_states, n_rec, nk, ncol)
        o_elev, o_exc, o_kin, o_om, o_sp, o_zr, o_zi, o_nrm, o_c, o_fft, total = lay_r[2:]
        if total > length:
            message(s, 8, float(length), float(total), 0.0, 0.0)
            return ERROR
        status = OK
        same = iv[S_BUILT] != 0
        for i in range(p_first, n_values):
            if r[i] != s[S_PARAMS + i]:
                same = False
        if not same:
            omega = s[o_om : o_om + nk]
            z_re = s[o_zr : o_zr + nk]
            z_im = s[o_zi : o_zi + nk]
            normals = s[o_nrm : o_nrm + 2 * nk]
            _w.normals_into(np.int64(r[v_seed]), normals)
            _, dw, w_max = _w.components(n_rec, dt, r[v_wmax], s[o_w + nw - 1])
            _w.amplitudes_into(
                normals,
                hs,
                tp,
                r[v_gamma],
                enabled,
                dw,
                w_max,
                omega,
                s[o_sp : o_sp + nk],
                z_re,
                z_im,
            )
            work = s[o_fft:total]
            _fft.synthesis_plan(n_rec, work)
            _w.synthesise_record(
                z_re,
                z_im,
                omega,
                s[o_w : o_w + nw],
                s[o_xr : o_xr + 6 * nw],
                s[o_xi : o_xi + 6 * nw],
                True,
                s[o_elev : o_elev + n_rec],
                s[o_exc : o_exc + 6 * n_rec],
                s[o_c : o_c + nk],
                s[o_c + nk : o_c + 2 * nk],
                s[o_c + 2 * nk : o_c + 3 * nk],
                work,
            )
            if ncol > 0:
                _w.velocity_columns_into(
                    z_re,
                    z_im,
                    omega,
                    s[r0 + R_G],
                    s[o_depth : o_depth + ndep],
                    s[o_vert : o_vert + ndep],
                    True,
                    fv[2 * o_kin : 2 * o_kin + n_rec * ncol],
                    s[o_c : o_c + nk],
                    s[o_c + nk : o_c + 2 * nk],
                    work,
                )
            for i in range(n_values):
                s[S_PARAMS + i] = r[i]
            iv[S_N_REC] = n_rec
            iv[S_NK] = nk
            iv[S_BUILT] = 1
            if enabled and r[v_duration] > t_rec:
                message(s, 5, r[v_duration], t_rec, t_rec, 0.0)
                status = WARNING
        # at rest at t = 0
        for j in range(n_states):
            s[s_x + j] = 0.0
        iv[S_K] = 0
        iv[S_WARNED_H_NS] = 0
        iv[S_FOLLOWS] = 1 if r[v_follows] != 0.0 else 0
        ws = s[S_WS : S_WS + _k.WS_SIZE]
        for j in range(_k.WS_SIZE):
            ws[j] = 0.0
        ws[_k.WS_P_OK] = r[v_p0]
        ws[_k.WS_P_OK + 1] = r[v_p1]
        ws[_k.WS_P_OK + 2] = r[v_p2]
        _k.write_exit_state(s[s_x : s_x + n_states], ws, iv[S_FOLLOWS] != 0)
        write_outputs(r, s, iv, n_rec, o_elev, o_exc, o_moor)
        return status

    def refresh(r_ptr, s_ptr, initialized):
        s = carray(s_ptr, S_MSG + MSG_MAX * MSG_WIDTH, np.float64)
        s[S_MSG_COUNT] = 0.0
        return OK

    def step(r_ptr, s_ptr, t, h):
        r = carray(r_ptr, n_values, np.float64)
        length = carray(s_ptr, 1, np.int64)[S_SIZE]
        s = carray(s_ptr, length, np.float64)
        iv = carray(s_ptr, length, np.int64)
        fv = carray(s_ptr, 2 * length, np.float32)
        s[S_MSG_COUNT] = 0.0
        ends = _resource_offsets(s, r0)
        ndep = ends[3]
        o_m, o_drag, o_moor, end = ends[4], ends[8], ends[11], ends[12]
        n_rec, nk = iv[S_N_REC], iv[S_NK]
        viscous = s[r0 + R_VISCOUS] != 0.0
        ncol = ndep if viscous and s[r0 + R_KIN] != 0.0 else 0
        o_new, o_work, o_elev, o_exc, o_kin = _record_layout(end, n_states, n_rec, nk, ncol)[:5]
        dt = s[r0 + R_DT]
        status = OK
        # CumminsModel.internal_steps
        ratio = h / dt
        n_int = np.int64(np.rint(ratio))
        if n_int < 1 or abs(ratio - n_int) > 1e-9 * max(1.0, ratio):
            n_int = max(np.int64(1), n_int)
            h_ns = np.int64(np.rint(h * 1e9))
            if h_ns != iv[S_WARNED_H_NS]:
                iv[S_WARNED_H_NS] = h_ns
                message(s, 6, h, dt, float(n_int), 0.0)
                status = WARNING
        ws = s[S_WS : S_WS + _k.WS_SIZE]
        ws[_k.WS_FORCE] = r[f0]
        ws[_k.WS_FORCE + 1] = r[f1]
        ws[_k.WS_FORCE + 2] = r[f2]
        x = s[s_x : s_x + n_states]
        new = s[o_new : o_new + n_states]
        kin_cols = ncol if ncol > 0 else 1
        _k.advance(
            s[o_m : o_m + n_states * (n_states + 18)],
            s[o_exc : o_exc + 6 * n_rec],
            fv[2 * o_kin : 2 * o_kin + n_rec * kin_cols],
            kin_cols,
            iv[S_K] % n_rec,
            n_int,
            x,
            new,
            s[o_work : o_work + n_states],
            ws,
            iv[S_FOLLOWS] != 0,
            s[S_U : S_U + 6],
            s[S_FD : S_FD + 6],
            s[o_drag : o_drag + max(ends[2], 1)],
            viscous,
            ncol > 0,
        )
        for j in range(n_states):
            x[j] = new[j]
        iv[S_K] += n_int
        write_outputs(r, s, iv, n_rec, o_elev, o_exc, o_moor)
        return status

    return {
        "awe_unit_size": size,
        "awe_unit_setup": setup,
        "awe_unit_refresh": refresh,
        "awe_unit_step": step,
    }


__all__ = [
    "MESSAGES",
    "SIGNATURES",
    "fmu_entry_points",
    "kernel_header",
    "layout",
    "resource_blob",
]
