/* FMI 2.0 co-simulation glue shared by the native FMUs (AWEKite, SparPlatform).
 *
 * Everything FMI-specific lives here: instantiation, the variable table of the
 * generated header awe_model.h (names, types, causalities, start values, ranges),
 * get/set of every type, the mode checks, logging through the host's logger, and the
 * FMU state (a copy of all values plus the unit's own state; serialized as plain bytes
 * with a magic word, a version and size checks). The physics lives in the unit file
 * (awe_unit.h). No allocation or logging in fmi2DoStep/GetReal/SetReal unless an error
 * is reported.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "awe_model.h"
#include "awe_unit.h"

#define STATE_MAGIC "AWENATV1"
#define STATE_VERSION 1u

typedef struct {
    char magic[8];
    uint32_t version, nv, nstr, reserved;
    uint64_t unit_size, total;
    int32_t flags[6];
    double t0;
} state_header;

/* ------------------------------------------------------------------ logging */
void awe_log(awe_instance *c, fmi2Status status, const char *fmt, ...) {
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    const char *cat = status == fmi2Error     ? "logStatusError"
                      : status == fmi2Warning ? "logStatusWarning"
                      : status == fmi2Fatal   ? "logStatusFatal"
                                              : "logAll";
    if (c && c->cb.logger)
        c->cb.logger(c->cb.componentEnvironment, c->instance_name, status, cat, "%s", msg);
}

void awe_fail(awe_instance *c, const char *fmt, ...) {
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (!c->failed) {
        c->failed = 1;
        awe_log(c, fmi2Error, "%s: %s", AWE_MODEL_NAME, msg);
    }
    for (int i = 0; i < AWE_NV; i++)
        if (AWE_VARS[i].kind == AWE_OUTPUT) c->r[i] = NAN;
}

/* ------------------------------------------------------------------ parameters */
int awe_choice(awe_instance *c, int vr) {
    const awe_var *v = &AWE_VARS[vr];
    for (int k = 0; k < v->n_choices; k++)
        if (strcmp(c->s[v->str_slot], AWE_CHOICES[v->choice0 + k]) == 0) return k;
    return -1;
}

int awe_is_null(awe_instance *c, int vr) {
    const awe_var *v = &AWE_VARS[vr];
    if (!(v->flags & AWE_OPTIONAL)) return 0;
    if (v->type == AWE_STRING) return c->s[v->str_slot][0] == '\0';
    return c->r[vr] < 0.0;
}

int awe_check_parameters(awe_instance *c) {
    for (int i = 0; i < AWE_NV; i++) {
        const awe_var *v = &AWE_VARS[i];
        if (v->kind != AWE_PARAM) continue;
        if (v->flags & AWE_FIXED) {
            int same = v->type == AWE_STRING ? strcmp(c->s[v->str_slot], v->start_str) == 0
                                             : c->r[i] == v->start;
            if (!same) {
                if (v->type == AWE_STRING)
                    awe_fail(c, "invalid parameters: %s = '%s': this native FMU was built for "
                             "'%s' (fixed when it was built: rebuild it with `awe-cosim build-fmus "
                             "--native --scenario <file>` for other values)", v->name,
                             c->s[v->str_slot], v->start_str);
                else
                    awe_fail(c, "invalid parameters: %s = %.17g: this native FMU was built for "
                             "%.17g (fixed when it was built: rebuild it with `awe-cosim build-fmus "
                             "--native --scenario <file>` for other values)", v->name, c->r[i],
                             v->start);
                return -1;
            }
            continue;
        }
        if (awe_is_null(c, i)) continue;
        if (v->type == AWE_STRING) {
            if (v->n_choices && awe_choice(c, i) < 0) {
                char list[512] = "";
                for (int k = 0; k < v->n_choices; k++) {
                    if (k) strncat(list, ", ", sizeof list - strlen(list) - 1);
                    strncat(list, AWE_CHOICES[v->choice0 + k], sizeof list - strlen(list) - 1);
                }
                awe_fail(c, "invalid parameters: %s = '%s': expected one of %s", v->name,
                         c->s[v->str_slot], list);
                return -1;
            }
            continue;
        }
        if (v->type == AWE_BOOLEAN) continue;
        double x = c->r[i];
        if (!isfinite(x)) {
            awe_fail(c, "invalid parameters: %s = %.17g: expected a finite number", v->name, x);
            return -1;
        }
        if (v->flags & AWE_HAS_MIN) {
            if ((v->flags & AWE_EXCL_MIN) && !(x > v->min)) {
                awe_fail(c, "invalid parameters: %s = %.17g: expected a value > %.17g", v->name, x,
                         v->min);
                return -1;
            }
            if (x < v->min) {
                awe_fail(c, "invalid parameters: %s = %.17g: expected a value >= %.17g", v->name,
                         x, v->min);
                return -1;
            }
        }
        if ((v->flags & AWE_HAS_MAX) && x > v->max) {
            awe_fail(c, "invalid parameters: %s = %.17g: expected a value <= %.17g", v->name, x,
                     v->max);
            return -1;
        }
    }
    return 0;
}

/* ------------------------------------------------------------------ helpers */
static int bad_vr(awe_instance *c, fmi2ValueReference vr, int type, const char *what) {
    if (vr >= (fmi2ValueReference)AWE_NV || AWE_VARS[vr].type != type) {
        awe_log(c, fmi2Error, "%s: %s of value reference %u: no such variable of that type",
                AWE_MODEL_NAME, what, (unsigned)vr);
        return 1;
    }
    return 0;
}

static int can_set(awe_instance *c, fmi2ValueReference vr) {
    const awe_var *v = &AWE_VARS[vr];
    if (v->kind == AWE_INPUT) return 1;
    if (v->kind == AWE_PARAM && !c->initialized) {
        c->params_changed = 1;
        return 1;
    }
    awe_log(c, fmi2Error, "%s: %s cannot be set now; ignored", AWE_MODEL_NAME, v->name);
    return 0;
}

static void refresh(awe_instance *c) {
    if (c->failed) return;
    if (!c->initialized && (c->params_changed || !c->unit)) {
        if (unit_setup(c) != 0) return;
        c->params_changed = 0;
    }
    unit_refresh(c);
    c->stale = 0;
}

static char *dup_str(const char *s) {
    size_t n = strlen(s ? s : "") + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s ? s : "", n);
    return d;
}

static char *uri_to_path(const char *uri) {
    if (!uri) return dup_str("");
    const char *p = uri;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    char *out = malloc(strlen(p) + 1);
    if (!out) return NULL;
    size_t j = 0;
    for (size_t i = 0; p[i]; i++) {
        if (p[i] == '%' && p[i + 1] && p[i + 2]) {
            char hex[3] = {p[i + 1], p[i + 2], 0};
            out[j++] = (char)strtol(hex, NULL, 16);
            i += 2;
        } else {
            out[j++] = p[i];
        }
    }
    while (j > 1 && out[j - 1] == '/') j--;
    out[j] = 0;
    return out;
}

/* ------------------------------------------------------------------ common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n;
    (void)cats;
    ((awe_instance *)comp)->logging_on = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging_on) {
    (void)visible;
    awe_instance tmp = {0};
    if (cb) tmp.cb = *cb;
    tmp.instance_name = (char *)(name ? name : AWE_MODEL_NAME);
    if (type != fmi2CoSimulation) {
        awe_log(&tmp, fmi2Error, "%s: only co-simulation is supported", AWE_MODEL_NAME);
        return NULL;
    }
    if (guid && strcmp(guid, AWE_GUID) != 0) {
        awe_log(&tmp, fmi2Error, "%s: GUID %s does not match this FMU's %s", AWE_MODEL_NAME, guid,
                AWE_GUID);
        return NULL;
    }
    awe_instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->cb = tmp.cb;
    c->logging_on = logging_on;
    c->instance_name = dup_str(name ? name : AWE_MODEL_NAME);
    c->resource_dir = uri_to_path(resources);
    c->r = calloc(AWE_NV, sizeof *c->r);
    c->s = calloc(AWE_NSTR > 0 ? AWE_NSTR : 1, sizeof *c->s);
    if (!c->instance_name || !c->resource_dir || !c->r || !c->s) {
        awe_log(&tmp, fmi2Error, "%s: out of memory", AWE_MODEL_NAME);
        return NULL;
    }
    for (int i = 0; i < AWE_NV; i++) {
        c->r[i] = AWE_VARS[i].start;
        if (AWE_VARS[i].type == AWE_STRING)
            snprintf(c->s[AWE_VARS[i].str_slot], AWE_STR_LEN, "%s", AWE_VARS[i].start_str);
    }
    c->params_changed = 1;
    c->stale = 1;
    c->unit = unit_new(c);
    if (!c->unit) {
        free(c->r);
        free(c->s);
        free(c->resource_dir);
        free(c->instance_name);
        free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    awe_instance *c = comp;
    if (!c) return;
    unit_free(c->unit);
    free(c->r);
    free(c->s);
    free(c->resource_dir);
    free(c->instance_name);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined;
    (void)tol;
    (void)stop_defined;
    (void)stop;
    awe_instance *c = comp;
    c->t0 = start;
    c->params_changed = 1;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    ((awe_instance *)comp)->in_init = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    awe_instance *c = comp;
    c->in_init = 0;
    c->params_changed = 1;
    refresh(c);
    c->initialized = 1;
    return c->failed ? fmi2Error : fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    (void)comp;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    awe_instance *c = comp;
    for (int i = 0; i < AWE_NV; i++) {
        c->r[i] = AWE_VARS[i].start;
        if (AWE_VARS[i].type == AWE_STRING)
            snprintf(c->s[AWE_VARS[i].str_slot], AWE_STR_LEN, "%s", AWE_VARS[i].start_str);
    }
    c->initialized = c->in_init = c->failed = 0;
    c->params_changed = c->stale = 1;
    c->t0 = 0.0;
    return fmi2OK;
}

/* ------------------------------------------------------------------ get/set */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    awe_instance *c = comp;
    if (c->stale || (!c->initialized && c->params_changed)) refresh(c);
    for (size_t i = 0; i < n; i++) {
        if (bad_vr(c, vr[i], AWE_REAL, "get")) return fmi2Error;
        v[i] = c->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    awe_instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (bad_vr(c, vr[i], AWE_INTEGER, "get")) return fmi2Error;
        v[i] = (fmi2Integer)c->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    awe_instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (bad_vr(c, vr[i], AWE_BOOLEAN, "get")) return fmi2Error;
        v[i] = c->r[vr[i]] != 0.0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    awe_instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (bad_vr(c, vr[i], AWE_STRING, "get")) return fmi2Error;
        v[i] = c->s[AWE_VARS[vr[i]].str_slot];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    awe_instance *c = comp;
    fmi2Status st = fmi2OK;
    for (size_t i = 0; i < n; i++) {
        if (bad_vr(c, vr[i], AWE_REAL, "set")) return fmi2Error;
        if (vr[i] < (fmi2ValueReference)AWE_N_INPUTS) {
            c->r[vr[i]] = v[i];
            c->stale = 1;
        } else if (can_set(c, vr[i])) {
            c->r[vr[i]] = v[i];
        } else {
            st = fmi2Error;
        }
    }
    return st;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    awe_instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (bad_vr(c, vr[i], AWE_INTEGER, "set")) return fmi2Error;
        if (!can_set(c, vr[i])) return fmi2Error;
        c->r[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    awe_instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (bad_vr(c, vr[i], AWE_BOOLEAN, "set")) return fmi2Error;
        if (!can_set(c, vr[i])) return fmi2Error;
        c->r[vr[i]] = v[i] ? 1.0 : 0.0;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    awe_instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (bad_vr(c, vr[i], AWE_STRING, "set")) return fmi2Error;
        if (!can_set(c, vr[i])) return fmi2Error;
        if (strlen(v[i] ? v[i] : "") >= AWE_STR_LEN) {
            awe_log(c, fmi2Error, "%s: %s: string longer than %d characters", AWE_MODEL_NAME,
                    AWE_VARS[vr[i]].name, AWE_STR_LEN - 1);
            return fmi2Error;
        }
        snprintf(c->s[AWE_VARS[vr[i]].str_slot], AWE_STR_LEN, "%s", v[i] ? v[i] : "");
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------ stepping */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    (void)no_prior;
    awe_instance *c = comp;
    if (c->failed) return fmi2Discard;
    if (!c->initialized) {
        awe_log(c, fmi2Error, "%s: fmi2DoStep before initialization", AWE_MODEL_NAME);
        return fmi2Error;
    }
    if (!(h > 0.0)) {
        awe_fail(c, "step from t = %.9g s failed: step size must be positive, got %g s", t, h);
        return fmi2Discard;
    }
    fmi2Status st = unit_step(c, t, h);
    c->stale = 0;
    return st;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    (void)comp;
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    awe_log(c, fmi2Error, "%s: input derivatives are not supported", AWE_MODEL_NAME);
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    awe_log(c, fmi2Error, "%s: output derivatives are not supported", AWE_MODEL_NAME);
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    awe_log(c, fmi2Error, "%s: directional derivatives are not supported", AWE_MODEL_NAME);
    return fmi2Error;
}

/* ------------------------------------------------------------------ FMU state */
static size_t state_bytes(awe_instance *c) {
    return sizeof(state_header) + AWE_NV * sizeof(double) + AWE_NSTR * AWE_STR_LEN +
           unit_state_size(c);
}

static void state_write(awe_instance *c, char *dst) {
    state_header h = {0};
    memcpy(h.magic, STATE_MAGIC, 8);
    h.version = STATE_VERSION;
    h.nv = AWE_NV;
    h.nstr = AWE_NSTR;
    h.unit_size = unit_state_size(c);
    h.total = state_bytes(c);
    h.flags[0] = c->initialized;
    h.flags[1] = c->in_init;
    h.flags[2] = c->params_changed;
    h.flags[3] = c->stale;
    h.flags[4] = c->failed;
    h.t0 = c->t0;
    memcpy(dst, &h, sizeof h);
    dst += sizeof h;
    memcpy(dst, c->r, AWE_NV * sizeof(double));
    dst += AWE_NV * sizeof(double);
    memcpy(dst, c->s, (size_t)AWE_NSTR * AWE_STR_LEN);
    dst += (size_t)AWE_NSTR * AWE_STR_LEN;
    unit_state_save(c, dst);
}

static fmi2Status state_read(awe_instance *c, const char *src, size_t n) {
    state_header h;
    if (n < sizeof h) {
        awe_log(c, fmi2Error, "%s: FMU state of %zu bytes: not a state of this FMU",
                AWE_MODEL_NAME, n);
        return fmi2Error;
    }
    memcpy(&h, src, sizeof h);
    if (memcmp(h.magic, STATE_MAGIC, 8) != 0) {
        awe_log(c, fmi2Error, "%s: not a serialized state of this FMU (wrong magic)",
                AWE_MODEL_NAME);
        return fmi2Error;
    }
    if (h.version != STATE_VERSION) {
        awe_log(c, fmi2Error, "%s: FMU state version %u, expected %u", AWE_MODEL_NAME,
                (unsigned)h.version, STATE_VERSION);
        return fmi2Error;
    }
    size_t fixed = sizeof h + AWE_NV * sizeof(double) + (size_t)AWE_NSTR * AWE_STR_LEN;
    if (h.nv != AWE_NV || h.nstr != AWE_NSTR || h.total != n || fixed + h.unit_size != n) {
        awe_log(c, fmi2Error,
                "%s: FMU state size %zu bytes does not match its header or this FMU's variables",
                AWE_MODEL_NAME, n);
        return fmi2Error;
    }
    const char *p = src + sizeof h;
    double *r = malloc(AWE_NV * sizeof(double));
    if (!r) return fmi2Error;
    memcpy(r, p, AWE_NV * sizeof(double));
    double *old = c->r;
    c->r = r;
    char (*olds)[AWE_STR_LEN] = NULL;
    if (AWE_NSTR > 0) {
        olds = malloc((size_t)AWE_NSTR * AWE_STR_LEN);
        if (!olds) {
            c->r = old;
            free(r);
            return fmi2Error;
        }
        memcpy(olds, c->s, (size_t)AWE_NSTR * AWE_STR_LEN);
        memcpy(c->s, p + AWE_NV * sizeof(double), (size_t)AWE_NSTR * AWE_STR_LEN);
    }
    if (unit_state_load(c, src + fixed, (size_t)h.unit_size) != 0) {
        c->r = old;
        free(r);
        if (olds) memcpy(c->s, olds, (size_t)AWE_NSTR * AWE_STR_LEN);
        free(olds);
        awe_log(c, fmi2Error, "%s: cannot restore the FMU state (it belongs to an instance with "
                "other parameters)", AWE_MODEL_NAME);
        return fmi2Error;
    }
    free(old);
    free(olds);
    c->initialized = h.flags[0];
    c->in_init = h.flags[1];
    c->params_changed = h.flags[2];
    c->stale = h.flags[3];
    c->failed = h.flags[4];
    c->t0 = h.t0;
    return fmi2OK;
}

typedef struct {
    size_t n;
    char data[];
} state_blob;

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    awe_instance *c = comp;
    size_t n = state_bytes(c);
    state_blob *b = *state ? (state_blob *)*state : NULL;
    if (b && b->n != n) {
        free(b);
        b = NULL;
    }
    if (!b) b = malloc(sizeof *b + n);
    if (!b) return fmi2Error;
    b->n = n;
    state_write(c, b->data);
    *state = b;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    state_blob *b = state;
    if (!b) return fmi2Error;
    return state_read(comp, b->data, b->n);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    (void)comp;
    if (state && *state) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    (void)comp;
    *size = ((state_blob *)state)->n;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    state_blob *b = state;
    if (size < b->n) {
        awe_log(comp, fmi2Error, "%s: buffer of %zu bytes for a state of %zu", AWE_MODEL_NAME,
                size, b->n);
        return fmi2Error;
    }
    memcpy(bytes, b->data, b->n);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    awe_instance *c = comp;
    state_header h;
    if (size < sizeof h) {
        awe_log(c, fmi2Error, "%s: FMU state of %zu bytes: not a state of this FMU",
                AWE_MODEL_NAME, size);
        return fmi2Error;
    }
    memcpy(&h, bytes, sizeof h);
    if (memcmp(h.magic, STATE_MAGIC, 8) != 0 || h.version != STATE_VERSION || h.total != size) {
        awe_log(c, fmi2Error, "%s: not a serialized state of this FMU (magic, version or size)",
                AWE_MODEL_NAME);
        return fmi2Error;
    }
    state_blob *b = malloc(sizeof *b + size);
    if (!b) return fmi2Error;
    b->n = size;
    memcpy(b->data, bytes, size);
    if (*state) free(*state);
    *state = b;
    return fmi2OK;
}
