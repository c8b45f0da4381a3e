/* The interface between the FMI 2.0 glue (fmi2_glue.c) and one unit (kernel_unit.c over
 * a unit compiled from its numba kernels).
 *
 * The glue owns the FMI variables: every variable of the generated header awe_model.h
 * (built from the unit's ports and parameter records) has a slot in the instance's value
 * arrays, indexed by its value reference. The unit reads its parameters and inputs from
 * there and writes its outputs there; it keeps its own state behind `unit`.
 */
#ifndef AWE_UNIT_H
#define AWE_UNIT_H

#include <stddef.h>
#include <stdint.h>

#include "fmi2Functions.h"

/* Variable types and kinds (the generated table's `type` and `kind`). */
enum { AWE_REAL = 0, AWE_INTEGER = 1, AWE_BOOLEAN = 2, AWE_STRING = 3 };
enum { AWE_INPUT = 1, AWE_OUTPUT = 2, AWE_PARAM = 3 };
/* Flags of a variable. */
enum {
    AWE_HAS_MIN = 1,   /* value >= min (or > min with AWE_EXCL_MIN) */
    AWE_EXCL_MIN = 2,
    AWE_HAS_MAX = 4,   /* value <= max */
    AWE_OPTIONAL = 8,  /* null allowed: a negative real, an empty string */
    AWE_FIXED = 16     /* fixed when the FMU was built: must keep its start value */
};

typedef struct {
    const char *name;
    int type, kind, flags;
    double start;          /* Real, Integer, Boolean start */
    const char *start_str; /* String start */
    double min, max;
    int choice0, n_choices; /* String choices: AWE_CHOICES[choice0 .. choice0 + n - 1] */
    int str_slot;           /* String: its slot in the instance's string values */
} awe_var;

#define AWE_STR_LEN 512

typedef struct awe_instance awe_instance;

/* Implemented by the unit. */
void *unit_new(awe_instance *c);                 /* at instantiation (NULL: failed, logged) */
void unit_free(void *u);
int unit_setup(awe_instance *c);                 /* build from the parameters; 0 = ok */
void unit_refresh(awe_instance *c);              /* outputs for the current inputs */
fmi2Status unit_step(awe_instance *c, double t, double h);
size_t unit_state_size(awe_instance *c);
void unit_state_save(awe_instance *c, char *dst);
int unit_state_load(awe_instance *c, const char *src, size_t n); /* 0 = ok */

/* Provided by the glue. */
struct awe_instance {
    fmi2CallbackFunctions cb;
    char *instance_name;
    char *resource_dir;      /* file system path of the FMU's resources ("" if unknown) */
    int logging_on;
    int initialized;         /* initialization mode was left */
    int in_init;             /* in initialization mode */
    int params_changed;      /* a parameter was set since the last unit_setup */
    int stale;               /* an input was set: the outputs must be refreshed */
    int failed;              /* an error was reported: outputs NaN, steps discarded */
    double t0;
    double *r;               /* Real values (and Integer/Boolean values) by value reference */
    char (*s)[AWE_STR_LEN];  /* String values by string slot */
    void *unit;
};

void awe_log(awe_instance *c, fmi2Status status, const char *fmt, ...);
void awe_fail(awe_instance *c, const char *fmt, ...);
/* Check a parameter's value against its range and choices; 0 = ok (else logged). */
int awe_check_parameters(awe_instance *c);
/* The choice index of a String parameter (-1 if not one of its choices). */
int awe_choice(awe_instance *c, int vr);
/* Whether an optional parameter is null. */
int awe_is_null(awe_instance *c, int vr);

#endif
