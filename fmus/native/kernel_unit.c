/* The unit interface (awe_unit.h) over a unit's compiled kernels, for any unit.
 *
 * The kernels are the unit's own numba code compiled ahead of time into a native object
 * (orchestrator/interop/numba_native.py); their entry points take the instance's values
 * by value reference and the unit's buffer of doubles. Nothing here knows a port or an
 * equation: the sizes, the message texts and the entry points' names come from the
 * generated headers awe_model.h and awe_kernel.h. A String parameter reaches the kernels
 * as the index of its choice (in its value slot). The kernels report what went wrong as
 * message records in their buffer (code and four numbers), logged here through the
 * host's logger.
 *
 * The buffer starts with a fixed part of AWE_STATE_SIZE doubles (what the FMU state
 * saves). A unit whose buffer depends on its parameters (AWE_HAS_SIZE) publishes a size
 * kernel, awe_unit_size(values, resource) -> slots (-1: the parameters give none, the
 * set-up says why); the glue then loads the resource file AWE_RESOURCE (float64, the
 * build's blob) once, and before every set-up (re)allocates the buffer zeroed at the
 * size asked for, writes its length to slot AWE_SIZE_SLOT and copies the blob right
 * after the fixed part.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "awe_kernel.h"
#include "awe_model.h"
#include "awe_unit.h"

#ifndef AWE_HAS_SIZE
#define AWE_HAS_SIZE 0
#endif

int32_t awe_unit_setup(double *r, double *s, double t0);
int32_t awe_unit_refresh(double *r, double *s, int32_t initialized);
int32_t awe_unit_step(double *r, double *s, double t, double h);
#if AWE_HAS_SIZE
int64_t awe_unit_size(double *r, double *res);
#endif

typedef struct {
    double *s;     /* the buffer */
    size_t size;   /* its length [doubles] */
    double *res;   /* the resource blob (AWE_HAS_SIZE) */
    size_t n_res;  /* its length [doubles] */
} kernel_unit;

/* Log the messages of the last kernel call; 1 if one of them is an error. */
static int report(awe_instance *c) {
    double *s = ((kernel_unit *)c->unit)->s;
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

#if AWE_HAS_SIZE
/* The resource blob: the whole file as doubles; 0 = ok (else logged). */
static int load_resource(awe_instance *c, kernel_unit *u) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", c->resource_dir, AWE_RESOURCE);
    FILE *f = fopen(path, "rb");
    if (!f) {
        awe_log(c, fmi2Error, "%s: cannot open %s (the FMU's resources)", AWE_MODEL_NAME, path);
        return -1;
    }
    size_t cap = 1 << 16, n = 0;
    double *buf = malloc(cap * sizeof(double));
    while (buf) {
        n += fread(buf + n, sizeof(double), cap - n, f);
        if (n < cap) break;
        double *more = realloc(buf, 2 * cap * sizeof(double));
        if (!more) {
            free(buf);
            buf = NULL;
            break;
        }
        buf = more;
        cap *= 2;
    }
    int bad = !buf || ferror(f) || n == 0;
    char extra;
    if (!bad) bad = fread(&extra, 1, 1, f) != 0; /* a partial double at the end */
    fclose(f);
    /* zeros after the end (the buffer holds at least 2^16 doubles): a kernel reading the
     * header of a short blob sees zeros, not another allocation's memory */
    if (!bad) memset(buf + n, 0, (cap - n) * sizeof(double));
    if (bad) {
        free(buf);
        awe_log(c, fmi2Error, "%s: cannot read %s (not a resource blob of doubles)",
                AWE_MODEL_NAME, path);
        return -1;
    }
    u->res = buf;
    u->n_res = n;
    return 0;
}
#endif

void *unit_new(awe_instance *c) {
    kernel_unit *u = calloc(1, sizeof *u);
    if (!u) return NULL;
#if AWE_HAS_SIZE
    if (load_resource(c, u) != 0) {
        free(u);
        return NULL;
    }
    u->size = AWE_STATE_SIZE + u->n_res; /* until the first set-up */
#else
    (void)c;
    u->size = AWE_STATE_SIZE;
#endif
    u->s = calloc(u->size, sizeof(double));
    if (!u->s) {
        free(u->res);
        free(u);
        return NULL;
    }
    return u;
}

void unit_free(void *p) {
    kernel_unit *u = p;
    if (!u) return;
    free(u->s);
    free(u->res);
    free(u);
}

/* The buffer for the current parameters (AWE_HAS_SIZE); 0 = ok (else logged). */
static int size_buffer(awe_instance *c) {
#if AWE_HAS_SIZE
    kernel_unit *u = c->unit;
    int64_t want = awe_unit_size(c->r, u->res);
    size_t size = AWE_STATE_SIZE + u->n_res;
    if (want > 0 && (size_t)want > size) size = (size_t)want;
    if (size != u->size) { /* a new buffer, the fixed part kept (the kernels' memory) */
        double *s = calloc(size, sizeof(double));
        if (!s) {
            awe_fail(c, "out of memory allocating a buffer of %zu doubles", size);
            return -1;
        }
        memcpy(s, u->s, AWE_STATE_SIZE * sizeof(double));
        free(u->s);
        u->s = s;
        u->size = size;
    }
    int64_t length = (int64_t)size;
    memcpy(&u->s[AWE_SIZE_SLOT], &length, sizeof length); /* an integer slot */
    memcpy(u->s + AWE_STATE_SIZE, u->res, u->n_res * sizeof(double));
#else
    (void)c;
#endif
    return 0;
}

int unit_setup(awe_instance *c) {
    if (awe_check_parameters(c) != 0) return -1;
    for (int i = 0; i < AWE_NV; i++)
        if (AWE_VARS[i].type == AWE_STRING) c->r[i] = awe_choice(c, i);
    if (size_buffer(c) != 0) return -1;
    int32_t st = awe_unit_setup(c->r, ((kernel_unit *)c->unit)->s, c->t0);
    return report(c) || st == AWE_KERNEL_ERROR ? -1 : 0;
}

void unit_refresh(awe_instance *c) {
    awe_unit_refresh(c->r, ((kernel_unit *)c->unit)->s, c->initialized);
    report(c);
}

fmi2Status unit_step(awe_instance *c, double t, double h) {
    int32_t st = awe_unit_step(c->r, ((kernel_unit *)c->unit)->s, t, h);
    return report(c) || st == AWE_KERNEL_ERROR ? fmi2Discard : fmi2OK;
}

size_t unit_state_size(awe_instance *c) {
    (void)c;
    return AWE_STATE_SIZE * sizeof(double);
}

void unit_state_save(awe_instance *c, char *dst) {
    memcpy(dst, ((kernel_unit *)c->unit)->s, AWE_STATE_SIZE * sizeof(double));
}

int unit_state_load(awe_instance *c, const char *src, size_t n) {
    if (n != AWE_STATE_SIZE * sizeof(double)) return -1;
#if AWE_HAS_SIZE
    /* the glue has restored the parameter values: bring the rest of the buffer (the
     * record the saved part refers to) to them first; a set-up that does not realise
     * anything new when the buffer already holds that record */
    if (unit_setup(c) != 0) return -1;
    kernel_unit *u = c->unit;
    int64_t length;
    memcpy(&length, &u->s[AWE_SIZE_SLOT], sizeof length);
    memcpy(u->s, src, n);
    memcpy(&u->s[AWE_SIZE_SLOT], &length, sizeof length);
#else
    memcpy(((kernel_unit *)c->unit)->s, src, n);
#endif
    return 0;
}
