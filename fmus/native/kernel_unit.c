/* The unit interface (awe_unit.h) over a unit's compiled kernels, for any unit.
 *
 * The kernels are the unit's own numba code compiled ahead of time into a native object
 * (orchestrator/interop/numba_native.py); their three entry points take the instance's
 * values by value reference and the unit's state, a block of AWE_STATE_SIZE doubles.
 * Nothing here knows a port or an equation: the sizes, the message texts and the entry
 * points' names come from the generated headers awe_model.h and awe_kernel.h. A String
 * parameter reaches the kernels as the index of its choice (in its value slot). The
 * kernels report what went wrong as message records in their state (code and four
 * numbers), logged here through the host's logger.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "awe_kernel.h"
#include "awe_model.h"
#include "awe_unit.h"

int32_t awe_unit_setup(double *r, double *s, double t0);
int32_t awe_unit_refresh(double *r, double *s, int32_t initialized);
int32_t awe_unit_step(double *r, double *s, double t, double h);

/* Log the messages of the last kernel call; 1 if one of them is an error. */
static int report(awe_instance *c) {
    double *s = c->unit;
    int n = (int)s[AWE_MSG_COUNT], failed = 0;
    for (int k = 0; k < n && k < AWE_MSG_MAX; k++) {
        const double *m = s + AWE_MSG0 + k * AWE_MSG_WIDTH;
        const awe_message *msg = NULL;
        for (size_t j = 0; j < sizeof AWE_MESSAGES / sizeof AWE_MESSAGES[0]; j++)
            if (AWE_MESSAGES[j].code == (int)m[0]) msg = &AWE_MESSAGES[j];
        if (!msg) {
            awe_fail(c, "kernel message %d (unknown)", (int)m[0]);
            failed = 1;
        } else if (msg->error) {
            awe_fail(c, msg->format, m[1], m[2], m[3], m[4]);
            failed = 1;
        } else {
            awe_log(c, fmi2Warning, msg->format, m[1], m[2], m[3], m[4]);
        }
    }
    s[AWE_MSG_COUNT] = 0.0;
    return failed;
}

void *unit_new(awe_instance *c) {
    (void)c;
    return calloc(AWE_STATE_SIZE, sizeof(double));
}

void unit_free(void *u) { free(u); }

int unit_setup(awe_instance *c) {
    if (awe_check_parameters(c) != 0) return -1;
    for (int i = 0; i < AWE_NV; i++)
        if (AWE_VARS[i].type == AWE_STRING) c->r[i] = awe_choice(c, i);
    int32_t st = awe_unit_setup(c->r, c->unit, c->t0);
    return report(c) || st == AWE_KERNEL_ERROR ? -1 : 0;
}

void unit_refresh(awe_instance *c) {
    awe_unit_refresh(c->r, c->unit, c->initialized);
    report(c);
}

fmi2Status unit_step(awe_instance *c, double t, double h) {
    int32_t st = awe_unit_step(c->r, c->unit, t, h);
    return report(c) || st == AWE_KERNEL_ERROR ? fmi2Discard : fmi2OK;
}

size_t unit_state_size(awe_instance *c) {
    (void)c;
    return AWE_STATE_SIZE * sizeof(double);
}

void unit_state_save(awe_instance *c, char *dst) {
    memcpy(dst, c->unit, AWE_STATE_SIZE * sizeof(double));
}

int unit_state_load(awe_instance *c, const char *src, size_t n) {
    if (n != AWE_STATE_SIZE * sizeof(double)) return -1;
    memcpy(c->unit, src, n);
    return 0;
}
