/* A co-simulation FMU that does nothing: the FMI 2.0 calls of a host, answered from
 * arrays of values, fmi2DoStep returns at once. Compiled by bench_host_ceiling.py with
 * the model identifier of the FMU it stands in for (-DMODEL_ID) and the number of value
 * references of each type (-DN_REAL, -DN_INTEGER, -DN_BOOLEAN, -DN_STRING), so a host
 * sees the same interface as the real FMU and its cost per step is the host's own. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2Real r[N_REAL];
    fmi2Integer i[N_INTEGER];
    fmi2Boolean b[N_BOOLEAN];
    fmi2String s[N_STRING];
} noop;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *f, fmi2Boolean vis, fmi2Boolean log) {
    (void)name; (void)guid; (void)res; (void)f; (void)vis; (void)log;
    if (type != fmi2CoSimulation) return NULL;
    noop *c = calloc(1, sizeof(noop));
    for (int k = 0; k < N_STRING; k++) c->s[k] = "";
    return c;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stop_on, fmi2Real stop) {
    (void)c; (void)tol_on; (void)tol; (void)t0; (void)stop_on; (void)stop;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

#define ACCESS(NAME, TYPE, FIELD, COUNT)                                                    \
    fmi2Status fmi2Get##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n,       \
                             TYPE v[]) {                                                    \
        noop *u = c;                                                                        \
        for (size_t k = 0; k < n; k++) {                                                    \
            if (vr[k] >= COUNT) return fmi2Error;                                           \
            v[k] = u->FIELD[vr[k]];                                                         \
        }                                                                                   \
        return fmi2OK;                                                                      \
    }                                                                                       \
    fmi2Status fmi2Set##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n,       \
                             const TYPE v[]) {                                              \
        noop *u = c;                                                                        \
        for (size_t k = 0; k < n; k++) {                                                    \
            if (vr[k] >= COUNT) return fmi2Error;                                           \
            u->FIELD[vr[k]] = v[k];                                                         \
        }                                                                                   \
        return fmi2OK;                                                                      \
    }
ACCESS(Real, fmi2Real, r, N_REAL)
ACCESS(Integer, fmi2Integer, i, N_INTEGER)
ACCESS(Boolean, fmi2Boolean, b, N_BOOLEAN)
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    noop *u = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_STRING) return fmi2Error;
        v[k] = u->s[vr[k]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    (void)c; (void)v;
    for (size_t k = 0; k < n; k++)
        if (vr[k] >= N_STRING) return fmi2Error;
    return fmi2OK; /* the strings are not kept: nothing reads them back in a benchmark */
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    noop *copy = malloc(sizeof(noop));
    memcpy(copy, c, sizeof(noop));
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    memcpy(c, s, sizeof(noop));
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    free(*s);
    *s = NULL;
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c; (void)s;
    *size = sizeof(noop);
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    (void)c;
    if (size < sizeof(noop)) return fmi2Error;
    memcpy(b, s, sizeof(noop));
    return fmi2OK;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size,
                                   fmi2FMUstate *s) {
    (void)c;
    if (size < sizeof(noop)) return fmi2Error;
    *s = malloc(sizeof(noop));
    memcpy(*s, b, sizeof(noop));
    return fmi2OK;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi2Error;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    (void)c; (void)t; (void)h; (void)no_prior;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
